//! Advice before a run: gains the sampled loop cannot hold are flagged, naming the joint and the
//! numbers with the fix; one adaptation gain over parameters of very different sizes is flagged
//! with `gain_scale = "relative"` as the fix, which then runs; the papers' cases get no warning.

use std::path::{Path, PathBuf};

use adaptarm_sim::advice::scenario_warnings;
use adaptarm_sim::{run_scenario, Scenario};

fn robot(rel: &str) -> Option<PathBuf> {
    let p = adaptarm_testkit::example_robot_data_dir()?.join(rel);
    p.exists().then_some(p)
}

fn arm(urdf: &Path, kd: &str, law: &str, duration: f64) -> Scenario {
    let text = format!(
        r#"
duration = {duration}
[robot]
kind = "urdf"
urdf = "{}"
[model]
parameterisation = "base"
parameter_scale = 1.3
[controller]
kind = "slotine_li"
lambda = 10.0
kd = {kd}
[adaptation]
{law}
[trajectory]
kind = "sinusoid"
amplitude = 0.2
frequency = 0.5
[sampling]
mode = "sampled"
period = 0.001
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, Path::new(".")).unwrap()
}

#[test]
fn a_damping_gain_past_the_wrists_limit_is_flagged_with_the_joint_and_the_fix() {
    let Some(xarm) = robot("xarm_description/urdf/xarm7.urdf") else {
        eprintln!("example-robot-data not found: skipping");
        return;
    };
    let s = arm(&xarm, "1.0", "kind = \"none\"", 0.05);
    let w = scenario_warnings(&s).unwrap();
    let kd = w.iter().find(|w| w.path == "controller.kd").unwrap_or_else(|| panic!("{w:#?}"));
    assert!(kd.message.contains("joint 6 ('joint7')") && kd.message.contains("likely unstable"), "{kd}");
    assert!(kd.fix.contains("kd[6] <=") && kd.fix.contains("H_66"), "{kd}");
    assert!(w.iter().any(|w| w.path == "sampling.period"), "the linearised loop grows too: {w:#?}");
    // and indeed the run diverges within a few steps
    assert!(run_scenario(&s).is_err());
    // with the joint's damping inside the limit there is no warning about it
    let s = arm(&xarm, "[1.0, 1.0, 0.5, 0.5, 0.1, 0.1, 0.05]", "kind = \"none\"", 0.05);
    let w = scenario_warnings(&s).unwrap();
    assert!(w.iter().all(|w| w.path != "controller.kd"), "{w:#?}");
}

#[test]
fn one_gain_over_parameters_of_every_size_is_flagged_and_the_relative_scale_runs() {
    let Some(ur10) = robot("ur_description/urdf/ur10_robot.urdf") else {
        eprintln!("example-robot-data not found: skipping");
        return;
    };
    let kd = "[20.0, 20.0, 10.0, 1.0, 0.3, 0.2]";
    let s = arm(&ur10, kd, "kind = \"gradient\"\ngamma = 0.3", 1.0);
    let w = scenario_warnings(&s).unwrap();
    let g = w.iter().find(|w| w.path == "adaptation.gamma").unwrap_or_else(|| panic!("{w:#?}"));
    assert!(g.message.contains("orders of magnitude") && g.fix.contains("gain_scale = \"relative\""), "{g}");
    assert!(run_scenario(&s).is_err(), "the absolute gain diverges the UR10");
    let s = arm(&ur10, kd, "kind = \"gradient\"\ngamma = 2.0\ngain_scale = \"relative\"", 1.0);
    assert!(scenario_warnings(&s).unwrap().is_empty());
    let run = run_scenario(&s).unwrap();
    let m = run.metrics.unwrap();
    assert!(m.peak_error_after.iter().all(|e| *e < 0.01), "{:?}", m.peak_error_after);
    assert!(m.parameter_error_relative.unwrap() < 0.3);
}

#[test]
fn the_papers_cases_get_no_warning() {
    for f in ["kco89.toml", "pt01.toml", "pt01_passivity.toml"] {
        let s = Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(f)).unwrap();
        let w = scenario_warnings(&s).unwrap();
        assert!(w.is_empty(), "{f}: {w:#?}");
        let s = s.with_value("sampling.mode", toml::Value::from("sampled")).unwrap();
        assert!(scenario_warnings(&s).unwrap().is_empty(), "{f} sampled");
    }
}
