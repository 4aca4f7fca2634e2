//! Cooperative scenario files: the ZA91-coop file validates and runs with the arrays the issue
//! names; broken files report every mistake at once, naming the field and what is allowed.

use std::path::Path;

use adaptarm_sim::CooperativeScenario;

fn za91_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/adaptarm/data/za91_coop.toml")).unwrap()
}

#[test]
fn the_za91_file_runs_with_the_cooperative_arrays() {
    let text = za91_text().replace("duration = 20.0", "duration = 0.2").replace("decimation = 10", "decimation = 1");
    let s = CooperativeScenario::from_toml_str(&text, Path::new(".")).unwrap();
    let run = s.run().unwrap();
    let width = |name: &str| run.log.get(name).map(|a| a.shape()[1..].iter().product::<usize>()).unwrap_or_else(|| panic!("no array {name}"));
    for (name, w) in [
        ("q", 6),
        ("qd", 6),
        ("tau", 6),
        ("theta_hat", 64),
        ("object_pose", 3),
        ("object_pose_ref", 3),
        ("object_twist", 3),
        ("contact_wrench", 6),
        ("internal_wrench", 6),
        ("grasp_residual", 2),
        ("energy", 1),
    ] {
        assert_eq!(width(name), w, "{name}");
    }
    assert_eq!(run.info.joint_names[0], "arm1/joint1");
    assert_eq!(run.info.joint_names[5], "arm2/joint3");
    assert_eq!(run.info.parameter_names[0], "arm1/link1.m");
    assert_eq!(run.info.parameter_names[63], "object/I_zz");
    assert_eq!(run.info.controller, "za91");
    // the bar starts on its desired pose and the grasps hold
    let pose = run.log.get("object_pose").unwrap().row(0).to_vec();
    assert!((pose[0] - 0.6).abs() < 1e-12 && (pose[1] - 0.45).abs() < 1e-12 && pose[2].abs() < 1e-12, "{pose:?}");
    let res = run.log.get("grasp_residual").unwrap();
    assert!((0..res.rows()).all(|k| res.row(k).iter().all(|v| *v < 1e-9)));
}

#[test]
fn zero_torque_is_the_controller_kind_none() {
    let text = za91_text().replace("kind = \"za91\"", "kind = \"none\"").replace("duration = 20.0", "duration = 0.1");
    let run = CooperativeScenario::from_toml_str(&text, Path::new(".")).unwrap().run().unwrap();
    assert_eq!(run.info.controller, "none");
    let tau = run.log.get("tau").unwrap();
    assert!((0..tau.rows()).all(|k| tau.row(k).iter().all(|v| *v == 0.0)));
    // the bar falls
    let pose = run.log.get("object_pose").unwrap();
    assert!(pose.row(pose.rows() - 1)[1] < 0.45 - 1e-3);
}

#[test]
fn every_mistake_is_reported_at_once() {
    let text = za91_text()
        .replace("space = \"planar\"", "space = \"planar\"\nspeed = 3")
        .replace("masses = [2.2, 1.3, 0.6]", "masses = [2.2, 1.3]")
        .replace("grasp = [-0.2, 0.0, 0.0]", "grasp = [-0.2, 0.0]")
        .replace("reference = \"consistent\"", "reference = \"inverse\"")
        .replace("kind = \"circle_tilt\"", "kind = \"spiral\"")
        .replace("shares = [1.0, 1.0]", "shares = [1.0, -1.0]")
        .replace("kind = \"gradient\"", "kind = \"gradient\"\nrobust = \"switching_sigma\"");
    let err = CooperativeScenario::from_toml_str(&text, Path::new(".")).unwrap_err();
    let mistakes = err.mistakes().to_vec();
    let paths: Vec<&str> = mistakes.iter().map(|m| m.path.as_str()).collect();
    println!("{}", mistakes.iter().map(|m| m.to_string()).collect::<Vec<_>>().join("\n"));
    for want in ["speed", "arms[1].masses", "arms[0].grasp", "controller.reference", "object.trajectory.kind", "load.shares[1]", "adaptation.sigma0", "adaptation.m0"] {
        assert!(paths.contains(&want), "no mistake at {want}: {paths:?}");
    }
    let reference = mistakes.iter().find(|m| m.path == "controller.reference").unwrap();
    assert!(reference.allowed.contains("\"consistent\"") && reference.allowed.contains("\"joint\""), "{}", reference.allowed);
}

#[test]
fn an_unreachable_grasp_a_missing_frame_and_a_planar_arm_in_space_are_named() {
    // the bar's start moved out of reach of both arms
    let far = za91_text().replace("start = [0.6, 0.45, 0.0]", "start = [0.6, 1.45, 0.0]");
    let err = CooperativeScenario::from_toml_str(&far, Path::new(".")).unwrap_err();
    let paths: Vec<String> = err.mistakes().iter().map(|m| m.path.clone()).collect();
    assert_eq!(paths, ["arms[0].grasp", "arms[1].grasp"], "{err}");
    assert!(err.mistakes()[0].given.contains("out of reach"));
    // a URDF arm whose grasp frame does not exist
    let dir = std::env::temp_dir().join(format!("adaptarm-coop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/adaptarm/data/demo_arm.urdf"), dir.join("demo.urdf")).unwrap();
    let urdf = za91_text().replacen(
        "kind = \"planar_rods\"\nlengths = [0.45, 0.40, 0.15]\nmasses = [2.0, 1.5, 0.5]",
        "kind = \"urdf\"\nurdf = \"demo.urdf\"\nframe = \"no_such_frame\"",
        1,
    );
    let err = CooperativeScenario::from_toml_str(&urdf, &dir).unwrap_err();
    let m = err.mistakes().iter().find(|m| m.path == "arms[0].frame").unwrap_or_else(|| panic!("{err}"));
    assert!(m.given.contains("no_such_frame") && m.allowed.contains("one of the URDF's frames"), "{m}");
    // planar arms in a spatial task
    let spatial = za91_text().replace("space = \"planar\"", "space = \"spatial\"").replace("gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, 0.0, -9.81]");
    let err = CooperativeScenario::from_toml_str(&spatial, Path::new(".")).unwrap_err();
    assert!(err.mistakes().iter().any(|m| m.path == "arms[0].kind" && m.allowed.contains("planar and spatial arms do not mix")), "{err}");
}

// ---- overrides, the registry's kinds and defaults, sensors -----------------------------------

use adaptarm_sim::registry::{CoopReferenceKind, Kind, ObjectTrajectoryKind};

fn za91() -> CooperativeScenario {
    CooperativeScenario::from_toml_str(&za91_text().replace("duration = 20.0", "duration = 0.05").replace("decimation = 10", "decimation = 1"), Path::new(".")).unwrap()
}

fn value(text: &str) -> Option<toml::Value> {
    Some(format!("v = {text}").parse::<toml::Table>().unwrap()["v"].clone())
}

fn changes(items: &[(&str, &str)]) -> Vec<(String, Option<toml::Value>)> {
    items.iter().map(|(p, v)| (p.to_string(), value(v))).collect()
}

#[test]
fn overrides_reach_arms_by_name_index_and_the_readers_path() {
    let s = za91();
    let t = s.with_values(&changes(&[("arms.arm1.kd", "12.0"), ("arms.1.gamma", "3.0"), ("arms[1].lambda", "[4.0, 5.0, 6.0]"), ("load.squeeze", "10.0")])).unwrap();
    assert_eq!(t.arms[0].kd, vec![12.0; 3]);
    assert_eq!(t.arms[1].kd, vec![8.0; 3], "the other arm keeps its gain");
    assert_eq!(t.arms[1].gamma, 3.0);
    assert_eq!(t.arms[1].lambda, vec![4.0, 5.0, 6.0]);
    assert_eq!(t.squeeze, 10.0);
    assert_eq!(s.squeeze, 5.0, "the original is unchanged");
    // None removes a field: its default applies
    let d = s.with_values(&[("load.squeeze".to_string(), None)]).unwrap();
    assert_eq!(d.squeeze, 0.0);
}

#[test]
fn a_wrong_override_names_the_arms_or_the_fields_that_exist() {
    let s = za91();
    let err = s.with_values(&changes(&[("arms.arm3.kd", "1.0"), ("arms.7.kd", "1.0")])).unwrap_err();
    let m = err.mistakes();
    assert_eq!(m.len(), 2, "{err}");
    assert_eq!(m[0].path, "arms.arm3");
    assert!(m[0].given.contains("no such arm") && m[0].allowed.contains("\"arm1\", \"arm2\"") && m[0].allowed.contains("0 to 1"), "{}", m[0]);
    let err = s.with_values(&changes(&[("arms.arm2.kdd", "1.0"), ("load.sqeeze", "1.0")])).unwrap_err();
    let paths: Vec<&str> = err.mistakes().iter().map(|m| m.path.as_str()).collect();
    assert_eq!(paths, ["arms[1].kdd", "load.sqeeze"], "{err}");
    assert!(err.mistakes()[0].allowed.contains("the fields name, kind, base") && err.mistakes()[0].allowed.contains("lengths"), "{err}");
    assert!(err.mistakes()[1].allowed.contains("squeeze"), "{err}");
    let err = s.with_values(&changes(&[("duration.x", "1.0")])).unwrap_err();
    assert!(err.mistakes()[0].allowed.contains("a table"), "{err}");
}

#[test]
fn field_path_is_the_one_spelling_of_the_readers_paths() {
    use adaptarm_sim::cooperative_scenario::{field_path, get_field};
    let s = za91();
    for given in ["arms.arm2.kd", "arms.1.kd", "arms[1].kd"] {
        assert_eq!(field_path(&s.table, given).unwrap(), "arms.arm2.kd", "{given}");
        assert_eq!(get_field(&s.table, given), s.table["arms"][1].get("kd"), "{given}");
    }
    assert_eq!(field_path(&s.table, "load.squeeze").unwrap(), "load.squeeze");
    let m = field_path(&s.table, "arms[4].kd").unwrap_err();
    assert_eq!(m.path, "arms.4");
    assert!(m.allowed.contains("\"arm1\", \"arm2\"") && m.allowed.contains("0 to 1"), "{m}");
    assert!(field_path(&s.table, "load..squeeze").is_err());
}

#[test]
fn the_reader_takes_its_kinds_and_fields_from_the_registry() {
    let s = za91();
    // a wrong reference names every kind of the registry
    let err = s.with_values(&changes(&[("controller.reference", "\"inverse\"")])).unwrap_err();
    let m = &err.mistakes()[0];
    for name in CoopReferenceKind::names() {
        assert!(m.allowed.contains(&format!("\"{name}\"")), "{m}");
    }
    // a field of another trajectory kind is refused, naming the kind's own
    let err = s.with_values(&changes(&[("object.trajectory.kind", "\"hold\"")])).unwrap_err();
    let m = err.mistakes().iter().find(|m| m.path == "object.trajectory.tilt").unwrap_or_else(|| panic!("{err}"));
    assert!(m.allowed.contains("kind, start"), "{m}");
    // every trajectory kind validates with the fields the registry requires
    for k in ObjectTrajectoryKind::ALL {
        let mut tr = toml::Table::new();
        tr.insert("kind".into(), toml::Value::String(k.name().into()));
        for f in k.required() {
            let v = match *f {
                "start" => "[0.6, 0.45, 0.0]",
                "times" => "[1.0]",
                "poses" => "[[0.6, 0.46, 0.0]]",
                other => panic!("no example for {other}"),
            };
            tr.insert((*f).into(), value(v).unwrap());
        }
        let t = s.with_values(&[("object.trajectory".to_string(), Some(toml::Value::Table(tr)))]).unwrap_or_else(|e| panic!("{}: {e}", k.name()));
        // the registry's defaults are filled in
        for (field, _) in k.defaults() {
            assert!(t.table["object"]["trajectory"].get(*field).is_some(), "{} default {field}", k.name());
        }
    }
    // the reader's own defaults are filled in too
    assert_eq!(s.table["load"]["moment_scale"].as_float(), Some(0.2));
    assert_eq!(s.table["arms"][0]["null_space_gain"].as_float(), Some(0.0));
    assert_eq!(s.table["controller"]["damping"].as_float(), Some(0.0));
}

fn sampled(extra: &str) -> CooperativeScenario {
    let text = za91_text()
        .replace("duration = 20.0", "duration = 0.03")
        .replace("decimation = 10", "decimation = 1")
        .replace("mode = \"continuous\"", "mode = \"sampled\"")
        .replace("squeeze = 5.0", "squeeze = 5.0\nforce_gain = 0.5");
    CooperativeScenario::from_toml_str(&format!("{text}\n{extra}"), Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn joint_and_wrench_sensors_change_the_measurements_reproducibly_by_seed() {
    let ideal = sampled("").run().unwrap();
    let get = |r: &adaptarm_sim::Run, name: &str| r.log.get(name).unwrap_or_else(|| panic!("no {name}")).clone();
    // ideal sensors: the controller sees the plant's q
    assert_eq!(get(&ideal, "q_meas").data, get(&ideal, "q").data);
    let noisy_text = "seed = 4\n[sensor]\nnoise_std = 1e-4\nquantisation = 1e-5\nwrench_noise_std = [0.5, 0.5, 0.05]\nwrench_bias = 0.2\nwrench_bandwidth = 300.0";
    // `seed` is a top-level field: put it before any table
    let s = |seed: u64| {
        let text = za91_text()
            .replace("duration = 20.0", &format!("duration = 0.03\nseed = {seed}"))
            .replace("decimation = 10", "decimation = 1")
            .replace("mode = \"continuous\"", "mode = \"sampled\"")
            .replace("squeeze = 5.0", "squeeze = 5.0\nforce_gain = 0.5");
        let body = noisy_text.replace("seed = 4\n", "");
        CooperativeScenario::from_toml_str(&format!("{text}\n{body}"), Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
    };
    let (a, b, c) = (s(4).run().unwrap(), s(4).run().unwrap(), s(5).run().unwrap());
    let (q, qm) = (get(&a, "q"), get(&a, "q_meas"));
    assert_ne!(q.data, qm.data, "the noise reaches the controller");
    let worst = q.data.iter().zip(&qm.data).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst > 1e-6 && worst < 1e-3, "{worst}");
    // quantised: every measurement a multiple of the resolution
    assert!(qm.data.iter().all(|v| ((v / 1e-5) - (v / 1e-5).round()).abs() < 1e-6));
    for name in ["q", "q_meas", "tau", "contact_wrench", "contact_wrench_measured", "theta_hat"] {
        assert!(get(&a, name).data == get(&b, name).data, "{name}: the same seed, the same run");
    }
    assert_ne!(get(&a, "q_meas").data, get(&c, "q_meas").data, "another seed, other noise");
    assert_ne!(get(&a, "contact_wrench_measured").data, get(&c, "contact_wrench_measured").data);
    // the measured wrenches differ from the exact ones by about the bias
    let (f, fm) = (get(&a, "contact_wrench"), get(&a, "contact_wrench_measured"));
    let rows = f.rows();
    let mean_offset: f64 = (rows / 2..rows).map(|k| (0..6).map(|j| fm.row(k)[j] - f.row(k)[j]).sum::<f64>() / 6.0).sum::<f64>() / (rows - rows / 2) as f64;
    assert!((mean_offset - 0.2).abs() < 0.15, "{mean_offset}");
    // the internal-force loop feeds back the measurement: the torques change with the sensors
    assert_ne!(get(&a, "tau").data, get(&ideal, "tau").data);
}

#[test]
fn the_measured_wrench_is_the_exact_one_with_ideal_sensors_and_sensors_need_a_sampled_loop() {
    let run = CooperativeScenario::from_toml_str(&za91_text().replace("duration = 20.0", "duration = 0.02").replace("decimation = 10", "decimation = 1"), Path::new(".")).unwrap().run().unwrap();
    assert_eq!(run.log.get("contact_wrench_measured").unwrap().data, run.log.get("contact_wrench").unwrap().data);
    let err = CooperativeScenario::from_toml_str(&format!("{}\n[sensor]\nnoise_std = 1e-4\nwrench_bias = [1.0, 2.0]", za91_text()), Path::new(".")).unwrap_err();
    let paths: Vec<&str> = err.mistakes().iter().map(|m| m.path.as_str()).collect();
    assert!(paths.contains(&"sensor.noise_std") && paths.contains(&"sensor.wrench_bias"), "{err}");
    let bias = err.mistakes().iter().find(|m| m.path == "sensor.wrench_bias" && m.given.contains("2 numbers")).unwrap_or_else(|| panic!("{err}"));
    assert!(bias.allowed.contains("one number, 3") && bias.allowed.contains("6 (arm after arm)"), "{bias}");
}
