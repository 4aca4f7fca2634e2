//! How fast this machine is now, by the method `examples/c/track.c --time` uses (the best of 500
//! repetitions of a short loop), on the calls whose idle criterion figures the README's speed
//! table gives (Panda, fingers locked: RNEA 0.36 us, forward dynamics 0.63 us, Slotine-Li
//! regressor 0.91 us): the factor by which a timing taken on a busy machine is to be read.
//!
//! `cargo run --release -p adaptarm-capi --example machine_speed`

use std::hint::black_box;
use std::time::Instant;

use adaptarm_dynamics::Dynamics;

/// The best over `reps` repetitions of the mean time of `inner` calls of `f`, in us.
fn best_of(reps: usize, inner: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let start = Instant::now();
        for _ in 0..inner {
            f();
        }
        best = best.min(start.elapsed().as_secs_f64() / inner as f64);
    }
    best * 1e6
}

fn main() {
    let Some(path) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF)");
        std::process::exit(2);
    };
    let model = adaptarm_dynamics::urdf::model_from_urdf_file(&path)
        .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]))
        .expect("the Panda loads");
    let n = model.dof();
    let mut ws = model.workspace();
    // the states of crates/dynamics/benches/dynamics.rs
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| -0.5 + 0.2 * i as f64).collect();
    let qdd: Vec<f64> = (0..n).map(|i| 0.7 - 0.15 * i as f64).collect();
    let qd_r: Vec<f64> = (0..n).map(|i| 0.2 - 0.1 * i as f64).collect();
    let mut tau = vec![0.0; n];
    let mut y = nalgebra::DMatrix::zeros(n, model.num_parameters());
    let rnea = best_of(500, 300, || model.rnea(&mut ws, black_box(&q), black_box(&qd), black_box(&qdd), &mut tau).expect("rnea"));
    let fd = best_of(500, 300, || model.forward_dynamics(&mut ws, black_box(&q), black_box(&qd), black_box(&qdd), &mut tau).expect("forward dynamics"));
    let reg = best_of(500, 300, || model.regressor(&mut ws, black_box(&q), black_box(&qd), black_box(&qd_r), black_box(&qdd), &mut y).expect("regressor"));
    println!("rnea {rnea:.3} us ({:.2} x 0.36), forward dynamics {fd:.3} us ({:.2} x 0.63), regressor {reg:.3} us ({:.2} x 0.91)", rnea / 0.36, fd / 0.63, reg / 0.91);
}
