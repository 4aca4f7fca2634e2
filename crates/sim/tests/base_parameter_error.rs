//! The parameter error in base parameters: a run of a URDF arm in standard parameters carries the
//! arm's base-parameter set (`RunInfo::identifiable`) and its metrics give
//! `|B (theta^ - theta)|`, the error in the identifiable combinations, beside the standard one
//! (which the unidentifiable directions dominate); a run in base parameters or of a closed-form
//! arm gives the same number for both.

use std::path::{Path, PathBuf};

use adaptarm_dynamics::base_parameters::{base_parameters, DEFAULT_TOL};
use adaptarm_dynamics::urdf::model_from_urdf_file;
use adaptarm_sim::{run_scenario, Scenario};

fn ur5_urdf() -> Option<PathBuf> {
    let p = adaptarm_testkit::example_robot_data_dir()?.join("ur_description/urdf/ur5_robot.urdf");
    p.exists().then_some(p)
}

fn ur5(urdf: &Path, parameterisation: &str) -> Scenario {
    let text = format!(
        r#"
duration = 1.0
[robot]
kind = "urdf"
urdf = "{}"
[model]
parameterisation = "{parameterisation}"
parameter_scale = 1.3
[controller]
kind = "slotine_li"
lambda = 5.0
kd = 20.0
[adaptation]
kind = "gradient"
gamma = 0.5
[trajectory]
kind = "sinusoid"
offset = [0.0, -1.2, 1.0, -1.0, -1.5, 0.0]
amplitude = 0.3
frequency = 0.5
[sampling]
period = 0.001
[output]
decimation = 10
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, Path::new(".")).unwrap()
}

#[test]
fn a_standard_parameter_run_reports_its_error_in_the_identifiable_combinations() {
    let Some(urdf) = ur5_urdf() else {
        eprintln!("example-robot-data's UR5 not found; skipping");
        return;
    };
    let run = run_scenario(&ur5(&urdf, "standard")).unwrap();
    let m = run.metrics.as_ref().unwrap();
    let ident = run.info.identifiable.as_ref().expect("a standard-parameter URDF run carries the arm's base set");
    assert!(run.info.base_parameters.is_none());
    // the set is the arm's, computed here on its own from the file
    let arm = model_from_urdf_file(&urdf).unwrap();
    let b = base_parameters(&arm, DEFAULT_TOL).unwrap();
    assert_eq!(*ident.independent, *b.independent);
    assert_eq!(*ident.names, *b.names);
    // |B (theta^ - theta)| by hand
    let theta = run.info.theta_true_final.as_ref().unwrap();
    let last = run.log.get("theta_hat").unwrap().last().unwrap();
    let diff: Vec<f64> = last.iter().zip(theta).map(|(a, t)| a - t).collect();
    let bd = &*b.map * nalgebra::DVector::from_column_slice(&diff);
    let bt = &*b.map * nalgebra::DVector::from_column_slice(theta);
    let base = m.parameter_error_base.unwrap();
    assert!((base - bd.norm()).abs() <= 1e-12 * bd.norm(), "{base} against {}", bd.norm());
    assert!((m.parameter_error_base_relative.unwrap() - bd.norm() / bt.norm()).abs() <= 1e-12);
    // no unidentifiable direction enters: the standard error is larger
    assert!(base < m.parameter_error.unwrap(), "base {base}, standard {}", m.parameter_error.unwrap());
    // an unidentifiable change of the estimate's start (a direction n with B n = 0, so Y n = 0 at
    // every state and the torques do not see it) moves the standard error, not the base one
    let ones: Vec<f64> = (0..theta.len()).map(|j| if b.independent.contains(&j) { 0.0 } else { 1.0 }).collect();
    let ones = nalgebra::DVector::from_column_slice(&ones);
    let gram = &*b.map * b.map.transpose();
    let n = &ones - b.map.transpose() * gram.cholesky().unwrap().solve(&(&*b.map * &ones));
    assert!((&*b.map * &n).norm() <= 1e-9 * n.norm() && n.norm() > 1.0);
    let start = run.log.get("theta_hat").unwrap().row(0).to_vec();
    let moved: Vec<toml::Value> = start.iter().zip(n.iter()).map(|(a, x)| toml::Value::from(a + x)).collect();
    let s2 = ur5(&urdf, "standard").with_value("initial.theta_hat", toml::Value::Array(moved)).unwrap();
    let m2 = run_scenario(&s2).unwrap().metrics.unwrap();
    assert!((m2.parameter_error_base.unwrap() - base).abs() <= 1e-8 * base, "{} against {base}", m2.parameter_error_base.unwrap());
    assert!((m2.parameter_error.unwrap() - m.parameter_error.unwrap()).abs() > 0.1, "the standard error moves with n");
}

#[test]
fn a_base_parameter_run_and_a_closed_form_arm_give_one_number() {
    if let Some(urdf) = ur5_urdf() {
        let run = run_scenario(&ur5(&urdf, "base")).unwrap();
        let m = run.metrics.as_ref().unwrap();
        assert!(run.info.base_parameters.is_some() && run.info.identifiable.is_none());
        assert_eq!(m.parameter_error_base, m.parameter_error);
        assert_eq!(m.parameter_error_base_relative, m.parameter_error_relative);
    }
    let s = Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap();
    let run = run_scenario(&s.with_value("duration", toml::Value::from(0.5)).unwrap()).unwrap();
    let m = run.metrics.as_ref().unwrap();
    assert!(run.info.identifiable.is_none());
    assert!(m.parameter_error.is_some());
    assert_eq!(m.parameter_error_base, m.parameter_error);
}
