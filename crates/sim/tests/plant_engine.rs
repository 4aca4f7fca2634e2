//! `plant.engine`: the kind is validated with the scenario (what MuJoCo cannot express is a
//! mistake), the sim crate refuses to run an outside engine's scenario by itself, and
//! `build_loop_with` puts an outside plant into the scenario's loop, whose step errors stop the run
//! with `SimError::PlantFailed` and the partial run.

use std::path::Path;

use adaptarm_sim::{build_loop, build_loop_with, run_scenario, ArmPlant, Plant, Scenario, SimError, StepError};

const SAMPLED: &str = r#"
duration = 1.0
[robot]
kind = "kco89"
[plant]
engine = "mujoco"
[controller]
kind = "slotine_li"
lambda = 10.0
kd = [2.0, 1.0]
[adaptation]
kind = "gradient"
gamma = 0.2
[trajectory]
kind = "kco89"
[sampling]
mode = "sampled"
period = 0.001
"#;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, Path::new(".")).unwrap()
}

fn paths(text: &str) -> Vec<(String, String)> {
    match Scenario::from_toml_str(text, Path::new(".")) {
        Err(SimError::Invalid { mistakes }) => mistakes.into_iter().map(|m| (m.path, m.allowed)).collect(),
        other => panic!("expected mistakes, got {other:?}"),
    }
}

#[test]
fn the_engine_is_a_kind_with_mujocos_integrator_defaulting_to_rk4() {
    let s = scenario(SAMPLED);
    assert_eq!(s.plant.engine.to_string(), "mujoco");
    assert_eq!(s.plant.mujoco_integrator.map(|k| k.to_string()).as_deref(), Some("rk4"));
    let text = s.to_toml_string();
    assert!(text.contains("engine = \"mujoco\"") && text.contains("mujoco_integrator = \"rk4\""), "{text}");
    assert_eq!(scenario(&text), s);
    let adaptarm = scenario(&SAMPLED.replace("engine = \"mujoco\"", "engine = \"adaptarm\""));
    assert_eq!(adaptarm.plant.mujoco_integrator, None);
    assert!(adaptarm_sim::registry().iter().any(|c| c.field == "plant.engine" && c.kinds.iter().any(|k| k.name == "mujoco")));
}

#[test]
fn what_mujoco_cannot_express_is_a_mistake() {
    let continuous = SAMPLED.replace("mode = \"sampled\"", "mode = \"continuous\"");
    assert!(paths(&continuous).iter().any(|(p, a)| p == "sampling.mode" && a.contains("\"sampled\"")));
    let dop = SAMPLED.replace("period = 0.001", "period = 0.001\nintegrator = \"dop853\"");
    assert!(paths(&dop).iter().any(|(p, a)| p == "sampling.integrator" && a.contains("\"rk4\"")));
    let coulomb = SAMPLED.replace("engine = \"mujoco\"", "engine = \"mujoco\"\ncoulomb = 0.1");
    assert!(paths(&coulomb).iter().any(|(p, a)| p == "plant.coulomb" && a.contains("frictionloss")));
    let unknown = SAMPLED.replace("engine = \"mujoco\"", "engine = \"bullet\"");
    assert!(paths(&unknown).iter().any(|(p, a)| p == "plant.engine" && a.contains("\"adaptarm\", \"mujoco\"")));
    let integ = SAMPLED.replace("engine = \"mujoco\"", "mujoco_integrator = \"euler\"");
    assert!(paths(&integ).iter().any(|(p, a)| p == "plant.mujoco_integrator" && a.contains("engine = \"adaptarm\"")));
    // viscous friction, a payload and a disturbance are carried over: no mistake
    let carried = SAMPLED.replace("engine = \"mujoco\"", "engine = \"mujoco\"\nviscous = 0.1\n[plant.disturbance]\namplitude = 0.1\n[plant.payload]\ntime = 0.5\nparameters = [0.2, 0.05, 0.03, 0.025]");
    scenario(&carried);
}

#[test]
fn the_sim_crate_does_not_run_an_outside_engine_by_itself() {
    let s = scenario(SAMPLED);
    for e in [run_scenario(&s).unwrap_err(), build_loop(&s).unwrap_err()] {
        assert!(matches!(&e, SimError::BadOption { name, .. } if name == "plant.engine"), "{e}");
        assert!(e.to_string().contains("build_loop_with"), "{e}");
    }
}

/// An outside engine's stand-in: RK4 on the true arm with 4 sub-steps, failing from `fail_at` on.
#[derive(Debug)]
struct Outside {
    arm: ArmPlant,
    fail_at: f64,
}

impl Plant for Outside {
    fn name(&self) -> &str {
        "outside"
    }
    fn nq(&self) -> usize {
        self.arm.nq()
    }
    fn nv(&self) -> usize {
        self.arm.nv()
    }
    fn nu(&self) -> usize {
        self.arm.nu()
    }
    fn joint_names(&self) -> Vec<String> {
        self.arm.joint_names()
    }
    fn check(&self) -> Result<(), SimError> {
        self.arm.check()
    }
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), StepError> {
        self.arm.derivative(t, x, u, dx)
    }
    fn steps_itself(&self) -> bool {
        true
    }
    fn step(&mut self, t0: f64, t1: f64, u: &[f64], x: &mut [f64]) -> Result<(), StepError> {
        if t0 >= self.fail_at {
            return Err(StepError::Plant { message: format!("the outside engine gave up at {t0}") });
        }
        let mut rk4 = adaptarm_sim::Rk4::new(4);
        let h = (t1 - t0) / 4.0;
        let mut failed = None;
        let arm = &mut self.arm;
        let mut sys = adaptarm_sim::FnSystem::new(4, |t: f64, x: &[f64], dx: &mut [f64]| {
            if let Err(e) = arm.derivative(t, x, u, dx) {
                failed = Some(e);
            }
        });
        for j in 0..4 {
            let tb = if j == 3 { t1 } else { t0 + (j + 1) as f64 * h };
            rk4.step(&mut sys, t0 + j as f64 * h, tb - (t0 + j as f64 * h), x)?;
        }
        drop(sys);
        failed.map_or(Ok(()), Err)
    }
    fn unmodelled_effects(&self) -> Vec<String> {
        self.arm.unmodelled_effects()
    }
    fn true_parameters(&self, segment: usize, p: usize) -> Option<Vec<f64>> {
        self.arm.true_parameters(segment, p)
    }
    fn mass_matrix(&mut self, x: &[f64], h: &mut nalgebra::DMatrix<f64>) -> Result<bool, StepError> {
        self.arm.mass_matrix(x, h)
    }
}

#[test]
fn build_loop_with_runs_an_outside_plant_like_adaptarms_own() {
    let s = scenario(SAMPLED);
    let own = {
        let mut cl = build_loop(&scenario(&SAMPLED.replace("engine = \"mujoco\"", "engine = \"adaptarm\"\n").replace("period = 0.001", "period = 0.001\nsubsteps = 4"))).unwrap();
        cl.name = s.name.clone();
        cl.run().unwrap()
    };
    let outside = build_loop_with(&s, |_, arm| Ok(Box::new(Outside { arm, fail_at: f64::INFINITY }))).unwrap().run().unwrap();
    assert_eq!(outside.info.plant, "outside");
    assert_eq!(own.info.plant, "arm");
    let (a, b) = (&own.log.get("q").unwrap().data, &outside.log.get("q").unwrap().data);
    let d = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(d < 1e-12, "{d:e}");
    assert!(outside.certificate.is_some() && outside.metrics.is_some());
}

#[test]
fn an_outside_plants_failed_step_stops_the_run_with_its_partial_run() {
    let s = scenario(SAMPLED);
    let e = build_loop_with(&s, |_, arm| Ok(Box::new(Outside { arm, fail_at: 0.25 }))).unwrap().run().unwrap_err();
    assert!(e.to_string().contains("the plant failed at t = 0.25") && e.to_string().contains("gave up"), "{e}");
    match e {
        SimError::PlantFailed { t, run, .. } => {
            assert_eq!(t, 0.25);
            assert_eq!(run.log.len(), 251);
            assert!(run.metrics.is_some());
        }
        other => panic!("expected PlantFailed, got {other}"),
    }
}
