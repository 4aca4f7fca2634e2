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
