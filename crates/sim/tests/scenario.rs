//! Scenario files: the reference file loads and reproduces the Rust-built loop; every kind of
//! mistake gives its own message naming the field, what was given and what is allowed; several
//! mistakes give several messages.

mod common;

use std::path::{Path, PathBuf};

use adaptarm_sim::{load_scenario, run_in_engine, Mistake, Scenario, SimError};

fn kco89_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")
}

const VALID: &str = r#"
duration = 1.0
[robot]
kind = "kco89"
[controller]
kind = "kco89"
kv = [40, 60]
kp = [400, 900]
lambda = 30
[adaptation]
kind = "gradient"
gamma = 0.2
[trajectory]
kind = "kco89"
"#;

fn mistakes(text: &str) -> Vec<Mistake> {
    match Scenario::from_toml_str(text, Path::new(".")) {
        Err(SimError::Invalid { mistakes }) => mistakes,
        Err(e) => panic!("expected Invalid, got {e}"),
        Ok(_) => panic!("expected mistakes in:\n{text}"),
    }
}

/// The one mistake of `text`, which must be at `path`.
fn one_mistake(text: &str, path: &str) -> Mistake {
    let m = mistakes(text);
    assert_eq!(m.len(), 1, "expected one mistake at {path}, got {m:#?}");
    assert_eq!(m[0].path, path, "{m:#?}");
    m[0].clone()
}

fn with(extra: &str) -> String {
    format!("{VALID}\n{extra}")
}

#[test]
fn the_reference_scenario_loads_and_equals_the_loop_built_in_rust() {
    let s = load_scenario(kco89_path()).unwrap();
    assert_eq!(s.name, "kco89");
    assert_eq!(s.duration, 2.0);
    // the engine's run (run_scenario takes the lane code, whose sin/cos are not the libm's)
    let from_file = run_in_engine(&s).unwrap();
    let built = common::kco89_loop().run().unwrap();
    assert_eq!(from_file.log.get("q"), built.log.get("q"));
    assert_eq!(from_file.log.get("theta_hat"), built.log.get("theta_hat"));
    assert_eq!(from_file.log.get("lyapunov"), built.log.get("lyapunov"));
    assert!(from_file.certificate.unwrap().lyapunov_nonincreasing.unwrap().held);
}

#[test]
fn a_scenario_writes_back_to_toml_that_reads_back_equal() {
    let s = load_scenario(kco89_path()).unwrap();
    let again = Scenario::from_toml_str(&s.to_toml_string(), &s.base_dir).unwrap();
    assert_eq!(s, again);
    let swept = adaptarm_sim::sweep(&s, "controller.kp", &[toml::Value::Array(vec![100.into(), 200.into()]), 500.0.into()]).unwrap();
    assert_eq!(swept.len(), 2);
    assert_ne!(swept[0].controller, swept[1].controller);
}

#[test]
fn syntax_errors_are_reported_with_their_place() {
    let e = Scenario::from_toml_str("duration = \n", Path::new(".")).unwrap_err();
    assert!(matches!(e, SimError::Parse { .. }), "{e}");
    assert!(e.to_string().contains("line 1"), "{e}");
    let e = load_scenario("/nonexistent/x.toml").unwrap_err();
    assert!(matches!(e, SimError::Io { .. }), "{e}");
}

#[test]
fn an_unknown_field_is_a_mistake_naming_the_allowed_ones() {
    let m = one_mistake(&VALID.replace("lambda = 30", "lambda = 30\nlamda = 3"), "controller.lamda");
    assert!(m.given.contains("unknown field"), "{m}");
    assert!(m.allowed.contains("lambda") && m.allowed.contains("kv"), "{m}");
    one_mistake(&with("colour = \"red\""), "trajectory.colour");
    one_mistake(&format!("speed = 3\n{VALID}"), "speed");
}

#[test]
fn a_value_of_the_wrong_type_or_range_is_a_mistake() {
    let m = one_mistake(&VALID.replace("duration = 1.0", "duration = \"long\""), "duration");
    assert_eq!(m.given, "\"long\"");
    assert!(m.allowed.contains("> 0"), "{m}");
    let m = one_mistake(&VALID.replace("kv = [40, 60]", "kv = [40, -60]"), "controller.kv[1]");
    assert_eq!(m.given, "-60");
    one_mistake(&VALID.replace("lambda = 30", "lambda = 0"), "controller.lambda");
    one_mistake(&with("[sampling]\nsubsteps = 0"), "sampling.substeps");
    one_mistake(&with("[output]\nmonitors = 1"), "output.monitors");
    one_mistake(&with("[sampling]\nperiod = -1e-3"), "sampling.period");
}

#[test]
fn a_choice_not_on_the_list_is_a_mistake_listing_the_choices() {
    let m = one_mistake(&VALID.replace("kind = \"gradient\"", "kind = \"gradiant\""), "adaptation.kind");
    assert!(m.allowed.contains("\"gradient\"") && m.allowed.contains("\"composite\""), "{m}");
    one_mistake(&with("[sampling]\nintegrator = \"euler\""), "sampling.integrator");
    one_mistake(&with("[sampling]\nmode = \"discrete\""), "sampling.mode");
    one_mistake(&with("[observer]\nkind = \"kalman\""), "observer.kind");
}

#[test]
fn a_missing_required_field_or_section_is_a_mistake() {
    let m = one_mistake(&VALID.replace("duration = 1.0", ""), "duration");
    assert_eq!(m.given, "nothing");
    one_mistake(&VALID.replace("kp = [400, 900]", ""), "controller.kp");
    one_mistake(&VALID.replace("gamma = 0.2", ""), "adaptation.gamma");
    let no_robot = VALID.replace("[robot]\nkind = \"kco89\"", "");
    one_mistake(&no_robot, "robot");
}

#[test]
fn a_field_the_kind_does_not_use_is_a_mistake() {
    let m = one_mistake(&VALID.replace("lambda = 30", "lambda = 30\nki = 5"), "controller.ki");
    assert!(m.allowed.contains("kco89"), "{m}");
    one_mistake(&VALID.replace("gamma = 0.2", "gamma = 0.2\nomega = 10"), "adaptation.omega");
    one_mistake(&VALID.replace("[trajectory]\nkind = \"kco89\"", "[trajectory]\nkind = \"kco89\"\ngoal = [1, 2]"), "trajectory.goal");
    one_mistake(&with("[sampling]\nrtol = 1e-9"), "sampling.rtol");
}

#[test]
fn a_length_that_does_not_fit_the_robot_is_a_mistake() {
    let m = one_mistake(&VALID.replace("kv = [40, 60]", "kv = [40, 60, 80]"), "controller.kv");
    assert_eq!(m.given, "3 numbers");
    assert!(m.allowed.contains("2 numbers"), "{m}");
    let m = one_mistake(&VALID.replace("gamma = 0.2", "gamma = [0.2, 0.2]"), "adaptation.gamma");
    assert!(m.allowed.contains("4 numbers"), "{m}");
    one_mistake(&with("[initial]\ntheta_hat = [0, 0]"), "initial.theta_hat");
    one_mistake(&with("[initial]\nq = [0, 0, 0]"), "initial.q");
    one_mistake(&VALID.replace("gamma = 0.2", "gamma = [[1, 2], [2, 1]]"), "adaptation.gamma");
    one_mistake(&with("[plant]\nviscous = [0.1]"), "plant.viscous");
}

#[test]
fn a_combination_the_mode_or_the_controller_does_not_allow_is_a_mistake() {
    one_mistake(&with("[observer]\nkind = \"finite_difference\""), "observer.kind");
    one_mistake(&with("[sensor]\nnoise_std = 1e-4"), "sensor.noise_std");
    one_mistake(&with("[actuator]\nrate_limit = 100"), "actuator.rate_limit");
    let ct = VALID.replace("kind = \"kco89\"\nkv", "kind = \"computed_torque\"\nkv").replace("lambda = 30\n", "");
    let m = one_mistake(&ct, "adaptation.kind");
    assert!(m.allowed.contains("non-adaptive"), "{m}");
    one_mistake(&with("[plant.payload]\ntime = 5.0\nparameters = [0.2, 0.05, 0.03, 0.025]"), "plant.payload.time");
    one_mistake(&with("[plant.payload]\ntime = 0.5\nmass = 1.0"), "plant.payload.mass");
    // the PT01 observer is accepted (issue 4); its initial estimate belongs to it alone
    assert!(Scenario::from_toml_str(&with("[observer]\nkind = \"pt01\"\nl1 = 150\nl2 = 5625\n[sampling]\nmode = \"sampled\""), Path::new(".")).is_ok());
    one_mistake(&with("[observer]\nkind = \"dirty_derivative\"\nbandwidth = 100\ninitial_velocity = 1.0"), "observer.initial_velocity");
}

#[test]
fn a_urdf_that_cannot_be_read_is_one_mistake_naming_the_file() {
    let text = VALID.replace("[robot]\nkind = \"kco89\"", "[robot]\nkind = \"urdf\"\nurdf = \"no_such_arm.urdf\"");
    let m = mistakes(&text);
    assert_eq!(m[0].path, "robot.urdf", "{m:#?}");
    assert!(m[0].given.contains("no_such_arm.urdf"));
    let m = one_mistake(&VALID.replace("[robot]\nkind = \"kco89\"", "[robot]\nkind = \"kco89\"\nurdf = \"x.urdf\""), "robot.urdf");
    assert!(m.allowed.contains("closed-form"), "{m}");
}

#[test]
fn the_inertia_check_of_a_urdf_robot_is_one_of_two_names() {
    let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/adaptarm/data/demo_arm.urdf");
    // the demo arm has 4 joints: one gain for all; a sinusoid, since the KCO89 motion is 2-joint
    let urdf = |check: &str| {
        VALID
            .replace("[robot]\nkind = \"kco89\"", &format!("[robot]\nkind = \"urdf\"\nurdf = \"{demo}\"\ninertia_check = {check}"))
            .replace("kv = [40, 60]\nkp = [400, 900]", "kv = 40\nkp = 400")
            .replace("[trajectory]\nkind = \"kco89\"", "[trajectory]\nkind = \"sinusoid\"\noffset = 0.1\namplitude = 0.1\nfrequency = 0.5")
    };
    for check in ["\"physical\"", "\"semidefinite\""] {
        let s = Scenario::from_toml_str(&urdf(check), Path::new(".")).unwrap();
        assert_eq!(s.robot.inertia_check.as_deref(), Some(check.trim_matches('"')));
    }
    // a copy of the demo arm whose column link breaks the triangle inequality (0.016 + 0.015 < 0.04)
    let text = std::fs::read_to_string(demo).unwrap().replace("iyy=\"0.015\" iyz=\"0.0003\" izz=\"0.004\"", "iyy=\"0.015\" iyz=\"0.0003\" izz=\"0.04\"");
    let dir = std::env::temp_dir().join(format!("adaptarm_inertia_check_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, text).unwrap();
    let with_bad = |check: &str| urdf(check).replace(demo, bad.to_str().unwrap());
    let m = one_mistake(&with_bad("\"physical\""), "robot.urdf");
    assert!(m.allowed.contains("triangle") && m.allowed.contains("column"), "{m}");
    let s = Scenario::from_toml_str(&with_bad("\"semidefinite\""), Path::new(".")).unwrap();
    assert!(adaptarm_sim::run_scenario(&s).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
    let m = one_mistake(&urdf("\"loose\""), "robot.inertia_check");
    assert!(m.given.contains("loose") && m.allowed.contains("\"physical\"") && m.allowed.contains("\"semidefinite\""), "{m}");
    // a closed-form arm has no URDF inertias to check
    let m = one_mistake(&VALID.replace("[robot]\nkind = \"kco89\"", "[robot]\nkind = \"kco89\"\ninertia_check = \"semidefinite\""), "robot.inertia_check");
    assert!(m.allowed.contains("closed-form"), "{m}");
}

#[test]
fn several_mistakes_give_several_messages_each_naming_its_field() {
    let text = r#"
duration = -2
seed = 1.5
[robot]
kind = "kco9"
[controller]
kind = "kco89"
kv = [1, -2]
ki = 3
typo = 1
[adaptation]
kind = "gradient"
[trajectory]
kind = "quintic"
goal = [1, 2]
t1 = 0.5
[sampling]
integrator = "rk5"
"#;
    let m = mistakes(text);
    let paths: Vec<&str> = m.iter().map(|m| m.path.as_str()).collect();
    for p in ["duration", "seed", "robot.kind", "controller.kv[1]", "controller.ki", "controller.typo", "controller.kp", "controller.lambda", "adaptation.gamma", "trajectory.start", "sampling.integrator"] {
        assert!(paths.contains(&p), "no mistake at {p}: {paths:?}");
    }
    assert_eq!(paths.len(), 11, "{m:#?}");
    let e = Scenario::from_toml_str(text, Path::new(".")).unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with("the scenario has 11 mistakes:"), "{text}");
    assert_eq!(text.lines().count(), 12, "one line per mistake:\n{text}");
}
