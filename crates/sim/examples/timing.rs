//! Quick timings of the closed loop, the fastest of several repetitions (less sensitive to a
//! shared machine than a mean): the KCO89 2-s case, the Panda Slotine-Li loop per control step
//! (continuous and sampled) and a batch of KCO89 runs over all cores.
//!
//! `cargo run --release -p adaptarm-sim --example timing [batch_runs]`

use std::sync::Arc;
use std::time::Instant;

use adaptarm_control::{kco89_reference, Gradient, Kco89Controller, SlotineLi, Sinusoid};
use adaptarm_dynamics::base_parameters::BaseParameterArm;
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use adaptarm_sim::{run_many, ClosedLoop, Integrator, Mode, ArmPlant, Settings};

fn kco89(k1: f64, k2: f64, monitors: bool) -> ClosedLoop {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let ctrl = Kco89Controller::new(&[2.0 * k1, 2.0 * k2], &[k1 * k1, k2 * k2], 30.0).expect("valid gains");
    let mut cl = ClosedLoop::new(ArmPlant::new(arm.clone()), arm, Arc::new(ctrl), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::diagonal(&[0.2; 4]).expect("valid gain")));
    cl.initial.theta_hat = Some(vec![0.0; 4]);
    cl.monitors.enabled = monitors;
    cl
}

fn fastest(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let batch: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let t = fastest(300, || {
        kco89(20.0, 30.0, true).run().expect("completes");
    });
    println!("kco89 2 s RK4 1 kHz, monitors on:  {:.3} ms per run", t * 1e3);
    let t = fastest(300, || {
        let mut cl = kco89(20.0, 30.0, false);
        cl.settings.decimation = 100;
        cl.run().expect("completes");
    });
    println!("kco89 2 s RK4 1 kHz, monitors off, log every 100th: {:.3} ms per run ({:.1} ns per RK4 step)", t * 1e3, t / 2000.0 * 1e9);

    let path = adaptarm_testkit::panda_urdf().unwrap_or_else(|| "panda.urdf".into());
    if let Ok(model) = adaptarm_dynamics::urdf::model_from_urdf_file(&path).and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)])) {
        let plant: Arc<dyn Dynamics> = Arc::new(model);
        let base: Arc<dyn Dynamics> = Arc::new(BaseParameterArm::new(plant.clone()).expect("base parameters"));
        for (name, model, mode) in [("base, continuous", base.clone(), Mode::Continuous), ("base, sampled", base.clone(), Mode::Sampled), ("standard, sampled", plant.clone(), Mode::Sampled)] {
            let p = model.num_parameters();
            let t = fastest(20, || {
                let traj = Sinusoid::new(&[0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8], &[0.3; 7], &[0.5; 7], &[std::f64::consts::FRAC_PI_2; 7]).expect("valid");
                let ctrl = SlotineLi::new(&[10.0; 7], &[20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]).expect("valid");
                let mut cl = ClosedLoop::new(ArmPlant::new(plant.clone()), model.clone(), Arc::new(ctrl), Arc::new(traj))
                    .with_adaptation(Box::new(Gradient::diagonal(&vec![0.5; p]).expect("valid")));
                cl.monitors.enabled = false;
                cl.settings = Settings { duration: 1.0, mode, period: 1e-3, integrator: Integrator::Rk4 { substeps: 1 }, decimation: 10, ..Settings::default() };
                cl.run().expect("completes");
            });
            println!("panda slotine-li 1 kHz ({name}, p = {p}): {:.2} us per control step", t / 1000.0 * 1e6);
        }
    } else {
        println!("panda.urdf not found at {}; set ADAPTARM_PANDA_URDF", path.display());
    }

    let t = fastest(3, || {
        run_many(batch, |i| {
            let mut cl = kco89(15.0 + 10.0 * (i % 100) as f64 / 100.0, 25.0 + 10.0 * (i / 100 % 100) as f64 / 100.0, false);
            cl.settings.decimation = 100;
            cl.run().expect("completes").log.len()
        });
    });
    let steps = batch as f64 * 2000.0;
    println!("batch of {batch} kco89 runs over {} threads: {:.3} s, {:.3e} plant steps per second", rayon::current_num_threads(), t, steps / t);
}
