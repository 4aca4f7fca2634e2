//! The engine runs the controller stack: replaying a sampled run's logged measurements through a
//! fresh stack built from the same scenario gives the run's commanded and sent torques and its
//! estimates bit for bit, for every controller x law x velocity source of the registry on the
//! KCO89 arm, for the shipped PT01 scenarios, and on the Panda. A continuous run's torque comes
//! from the stack's continuous-time calls: the same torque function.

use std::path::{Path, PathBuf};

use adaptarm_sim::registry::{ControllerKind, Kind, LawKind, VelocityKind};
use adaptarm_sim::{build_stack, run_scenario, Run, Scenario};

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn value(text: &str) -> toml::Value {
    format!("x = {text}").parse::<toml::Table>().unwrap()["x"].clone()
}

fn with(s: &Scenario, changes: &[(&str, &str)]) -> Scenario {
    let changes: Vec<(&str, toml::Value)> = changes.iter().map(|(k, v)| (*k, value(v))).collect();
    s.with_values(&changes).unwrap_or_else(|e| panic!("{changes:?}: {e}"))
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Replays `run`'s logged measurements through a fresh stack of `s` and checks every row.
fn replay(s: &Scenario, run: &Run, what: &str) {
    let mut stack = build_stack(s).unwrap();
    let n = stack.dof();
    let t = run.log.t();
    let get = |name: &str| run.log.get(name).unwrap_or_else(|| panic!("{what}: no {name}"));
    let (q_meas, qd_hat, tau_cmd, tau, theta_hat) = (get("q_meas"), get("qd_hat"), get("tau_cmd"), get("tau"), get("theta_hat"));
    assert!(t.len() > 10, "{what}: {} rows", t.len());
    let mut out = vec![0.0; n];
    for (k, &tk) in t.iter().enumerate() {
        let qd = stack.needs_measured_velocity().then(|| qd_hat.row(k));
        stack.step(tk, q_meas.row(k), qd, &mut out).unwrap_or_else(|e| panic!("{what}: step {k}: {e}"));
        assert_eq!(bits(stack.torque_command()), bits(tau_cmd.row(k)), "{what}: tau_cmd at row {k} (t = {tk})");
        assert_eq!(bits(&out), bits(tau.row(k)), "{what}: tau at row {k}");
        assert_eq!(bits(stack.theta_hat()), bits(theta_hat.row(k)), "{what}: theta_hat at row {k}");
        assert_eq!(bits(stack.velocity_estimate()), bits(qd_hat.row(k)), "{what}: qd_hat at row {k}");
    }
}

/// Gains for each controller kind on a 2-joint arm.
fn controller_table(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::SlotineLi => r#"{kind = "slotine_li", lambda = [10.0, 10.0], kd = [2.0, 1.0]}"#,
        ControllerKind::SadeghHorowitz => r#"{kind = "sadegh_horowitz", kv = [20.0, 20.0], kp = [100.0, 100.0], ki = [50.0, 50.0], kd = [2.0, 1.0]}"#,
        ControllerKind::Kco89 => r#"{kind = "kco89", kv = [40.0, 60.0], kp = [400.0, 900.0], lambda = 30.0}"#,
        ControllerKind::ComputedTorque => r#"{kind = "computed_torque", kv = [40.0, 60.0], kp = [400.0, 900.0]}"#,
        ControllerKind::PdGravity => r#"{kind = "pd_gravity", kp = [40.0, 60.0], kd = [4.0, 3.0]}"#,
        ControllerKind::PassivityBased => r#"{kind = "passivity_based", lambda = [10.0, 10.0], kd = [2.0, 1.0]}"#,
        ControllerKind::Pt01 => r#"{kind = "pt01", kv = [2.0, 1.0], kp = [10.0, 10.0], a = 20.0}"#,
    }
}

fn law_table(kind: LawKind) -> &'static str {
    match kind {
        LawKind::None => r#"{kind = "none"}"#,
        LawKind::Gradient => r#"{kind = "gradient", gamma = 0.2, robust = {leakage = "switching_sigma", sigma0 = 0.5, m0 = 0.05}}"#,
        LawKind::Pi => r#"{kind = "pi", k_i = 0.2, k = 0.05, robust = {leakage = "e_modification", nu = 0.1, lower = -1.0, upper = 1.0}}"#,
        LawKind::Composite => r#"{kind = "composite", p0 = 0.5, omega = 20.0, forgetting = 0.5, p_min = 0.01, p_max = 2.0}"#,
    }
}

fn velocity_table(kind: VelocityKind) -> &'static str {
    match kind {
        VelocityKind::Measured => r#"{kind = "none"}"#,
        VelocityKind::FiniteDifference => r#"{kind = "finite_difference"}"#,
        VelocityKind::DirtyDerivative => r#"{kind = "dirty_derivative", bandwidth = 200.0}"#,
        VelocityKind::Pt01 => r#"{kind = "pt01", l1 = 150.0, l2 = 5625.0}"#,
    }
}

#[test]
fn every_controller_law_and_velocity_source_replays_bit_for_bit_on_the_kco89_arm() {
    let base = Scenario::from_file(scenarios_dir().join("kco89.toml")).unwrap();
    let base = with(
        &base,
        &[
            ("duration", "0.3"),
            ("output.metrics_after", "0.1"),
            ("initial.theta_hat", "[0.1, 0.02, 0.02, 0.02]"),
            ("sampling", r#"{mode = "sampled", period = 0.002, substeps = 2, integrator = "rk4"}"#),
            ("actuator", "{saturation = [4.0, 3.0], rate_limit = [2000.0, 1000.0]}"),
            ("sensor", "{quantisation = 1e-5, noise_std = 1e-5}"),
        ],
    );
    let mut cases = 0;
    for &c in ControllerKind::ALL {
        for &l in LawKind::ALL {
            if c.is_adaptive() != (l != LawKind::None) && l != LawKind::None {
                continue;
            }
            for &v in VelocityKind::ALL {
                let s = with(&base, &[("controller", controller_table(c)), ("adaptation", law_table(l)), ("observer", velocity_table(v))]);
                let run = match run_scenario(&s) {
                    Ok(run) => run,
                    Err(e) => e.into_partial_run().expect("a run that stopped keeps its log"),
                };
                replay(&s, &run, &format!("{c} / {l} / {v}"));
                cases += 1;
            }
        }
    }
    assert_eq!(cases, 4 * 4 * 4 + 3 * 4, "4 adaptive controllers x 4 laws and 3 fixed ones, x 4 velocity sources");
}

#[test]
fn the_shipped_sampled_scenarios_replay_bit_for_bit() {
    for file in ["pt01.toml", "pt01_passivity.toml"] {
        let s = Scenario::from_file(scenarios_dir().join(file)).unwrap();
        let s = with(&s, &[("duration", "2.5"), ("sensor.noise_std", "1e-4"), ("sensor.delay", "1")]);
        let run = run_scenario(&s).unwrap();
        replay(&s, &run, file);
    }
    // the KCO89 case, sampled
    let s = Scenario::from_file(scenarios_dir().join("kco89.toml")).unwrap();
    let s = with(&s, &[("sampling.mode", "\"sampled\"")]);
    replay(&s, &run_scenario(&s).unwrap(), "kco89.toml sampled");
}

#[test]
fn the_panda_replays_bit_for_bit() {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("example-robot-data not found: skipping");
        return;
    };
    let text = format!(
        r#"
duration = 0.2
[robot]
kind = "urdf"
urdf = "{}"
fixed_joints = ["panda_finger_joint1", "panda_finger_joint2"]
[model]
parameterisation = "base"
parameter_scale = 0.7
[controller]
kind = "slotine_li"
lambda = 10.0
kd = [10.0, 10.0, 10.0, 10.0, 2.0, 2.0, 1.0]
[adaptation]
kind = "gradient"
gamma = 0.05
[trajectory]
kind = "sinusoid"
offset = [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5]
amplitude = 0.3
frequency = 0.5
[sampling]
mode = "sampled"
period = 0.001
[output]
metrics_after = 0.1
"#,
        urdf.display()
    );
    let s = Scenario::from_toml_str(&text, Path::new(".")).unwrap();
    replay(&s, &run_scenario(&s).unwrap(), "panda slotine_li gradient base");
    let s = with(&s, &[("adaptation", r#"{kind = "composite", p0 = 0.05, omega = 10.0}"#), ("observer", r#"{kind = "dirty_derivative", bandwidth = 300.0}"#)]);
    replay(&s, &run_scenario(&s).unwrap(), "panda slotine_li composite dirty derivative");
}
