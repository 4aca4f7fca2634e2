//! Every controller tracks a Panda (URDF, fingers fixed) trajectory with its model's parameters
//! 30 % off, adapting on the base parameters where the controller is adaptive.

mod common;

use adaptarm_sim::{run_scenario, Scenario};

fn scenario(urdf: &std::path::Path, controller: &str, adaptation: &str) -> Scenario {
    let text = format!(
        r#"
duration = 2.0
[robot]
kind = "urdf"
urdf = "{}"
fixed_joints = ["panda_finger_joint1", "panda_finger_joint2"]
[model]
parameterisation = "base"
parameter_scale = 1.3
{controller}
{adaptation}
[trajectory]
kind = "sinusoid"
offset = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]
amplitude = [0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]
frequency = 0.5
phase = 1.5707963267948966
[sampling]
period = 0.001
[output]
decimation = 10
metrics_after = 1.0
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, std::path::Path::new(".")).unwrap()
}

#[test]
fn every_controller_tracks_the_panda_with_30_percent_parameter_error() {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); skipping");
        return;
    };
    let adaptive = "[adaptation]\nkind = \"gradient\"\ngamma = 0.5";
    let none = "[adaptation]\nkind = \"none\"";
    // per-joint gains follow the joints' inertias (the wrist has H_77 ~ 0.007 kg m^2 and no rotor
    // inertia in the URDF: damping 20 there would be a pole at -3000 1/s, beyond RK4 at 1 kHz)
    let kd = "[20, 20, 10, 10, 2, 2, 0.5]";
    let kp = "[400, 400, 200, 200, 20, 20, 5]";
    let cases = [
        (format!("[controller]\nkind = \"slotine_li\"\nlambda = 10\nkd = {kd}"), adaptive, 0.02),
        (format!("[controller]\nkind = \"sadegh_horowitz\"\nkv = 20\nkp = 100\nki = 10\nkd = {kd}"), adaptive, 0.02),
        ("[controller]\nkind = \"kco89\"\nkv = 40\nkp = 400\nlambda = 30".to_string(), adaptive, 0.02),
        (format!("[controller]\nkind = \"passivity_based\"\nlambda = 10\nkd = {kd}"), none, 0.1),
        ("[controller]\nkind = \"computed_torque\"\nkv = 40\nkp = 400".to_string(), none, 0.1),
        (format!("[controller]\nkind = \"pd_gravity\"\nkp = {kp}\nkd = {kd}"), none, 0.3),
    ];
    let mut peaks = std::collections::BTreeMap::new();
    for (controller, adaptation, bound) in cases {
        let s = scenario(&urdf, &controller, adaptation);
        let run = run_scenario(&s).unwrap_or_else(|e| panic!("{controller}: {e}"));
        assert_eq!(run.info.joint_names.len(), 7);
        let m = run.metrics.unwrap();
        let peak = m.peak_error_after.iter().copied().fold(0.0, f64::max);
        println!("{}: peak error after 1 s {peak:.2e}, rms {:?}", run.info.controller, m.rms_error_after);
        assert!(peak < bound, "{}: peak error after 1 s {peak} >= {bound}; {m:?}", run.info.controller);
        peaks.insert(run.info.controller.clone(), peak);
    }
    // what adaptation buys: Slotine-Li adapting beats the same law with the wrong parameters
    assert!(peaks["slotine_li"] < 0.5 * peaks["passivity_based"], "{peaks:?}");
}
