//! A URDF robot built again (a sweep, a batch) reuses its parsed model and base-parameter map,
//! and gives exactly what a fresh build gives; an edited file is read again.

use std::path::Path;
use std::sync::Arc;

use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::urdf::model_from_urdf_file;
use adaptarm_dynamics::Dynamics;
use adaptarm_sim::robot::build_robot;
use adaptarm_sim::{run_scenario, Scenario};

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../python/adaptarm/data/demo_arm.urdf");

fn scenario(urdf: &Path, scale: f64) -> Scenario {
    let text = format!(
        r#"
duration = 0.2
[robot]
kind = "urdf"
urdf = "{}"
[model]
parameterisation = "base"
parameter_scale = {scale}
[controller]
kind = "slotine_li"
lambda = 5.0
kd = 0.5
[sampling]
substeps = 10
[adaptation]
kind = "gradient"
gamma = 0.1
[trajectory]
kind = "sinusoid"
offset = 0.1
amplitude = 0.05
frequency = 0.5
[output]
metrics_after = 0.0
"#,
        urdf.display()
    );
    Scenario::from_toml_str(&text, Path::new(".")).unwrap()
}

#[test]
fn a_robot_built_again_equals_a_fresh_build_bit_for_bit() {
    let demo = Path::new(DEMO);
    for scale in [1.0, 1.3, 1.3, 0.7] {
        let built = build_robot(&scenario(demo, scale)).unwrap();
        // fresh, without the cache: parse, scale, reduce
        let plant = model_from_urdf_file(demo).unwrap();
        let model = plant.with_parameters(&plant.parameters().iter().map(|x| x * scale).collect::<Vec<_>>()).unwrap();
        let fresh = BaseParameterArm::new(Arc::new(model)).unwrap();
        assert_eq!(built.plant.parameters(), plant.parameters());
        assert_eq!(built.model.parameters(), fresh.parameters(), "scale {scale}");
        assert_eq!(built.model.parameter_names(), fresh.parameter_names());
        assert_eq!(built.theta_true.as_deref(), Some(fresh.base.project(&plant.parameters()).unwrap().as_slice()));
    }
    // and so are the runs
    let (a, b) = (run_scenario(&scenario(demo, 1.3)).unwrap(), run_scenario(&scenario(demo, 1.3)).unwrap());
    assert_eq!(a.log.get("q").unwrap().data, b.log.get("q").unwrap().data);
    assert_eq!(a.log.get("theta_hat").unwrap().data, b.log.get("theta_hat").unwrap().data);
}

#[test]
fn an_edited_urdf_file_is_read_again() {
    let dir = std::env::temp_dir().join(format!("adaptarm_robot_cache_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("arm.urdf");
    let text = std::fs::read_to_string(DEMO).unwrap();
    std::fs::write(&path, &text).unwrap();
    let before = build_robot(&scenario(&path, 1.0)).unwrap().plant.parameters();
    // the forearm's mass doubles (its <mass value="..."/> is the fourth)
    let masses: Vec<usize> = text.match_indices("<mass value=\"").map(|(i, _)| i).collect();
    let at = masses[3] + "<mass value=\"".len();
    let end = at + text[at..].find('"').unwrap();
    let mass: f64 = text[at..end].parse().unwrap();
    std::fs::write(&path, format!("{}{}{}", &text[..at], 2.0 * mass, &text[end..])).unwrap();
    let after = build_robot(&scenario(&path, 1.0)).unwrap().plant.parameters();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_ne!(before, after);
    assert_eq!(model_from_urdf_file(DEMO).unwrap().parameters(), before);
    // that body's mass doubled (and with it its first moments, m c)
    let changed: Vec<usize> = (0..before.len()).filter(|&k| before[k] != after[k]).collect();
    assert!(changed.iter().any(|&k| before[k] == mass && after[k] == 2.0 * mass), "{changed:?}");
}
