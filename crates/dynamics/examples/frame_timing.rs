//! Fastest-of-N timings of the frame calls on the Panda's `panda_hand` (fingers locked), each
//! beside RNEA in alternating runs, so that on a busy machine the ratio to RNEA still carries over
//! (criterion's figures swing by 2x there).
//!
//!     cargo run --release -p adaptarm-dynamics --example frame_timing [runs] [calls per run]
//!
//! Needs the Panda URDF (`ADAPTARM_PANDA_URDF`, or example-robot-data found through `python3`).

use std::hint::black_box;
use std::time::Instant;

use adaptarm_dynamics::{Dynamics, Reference};
use nalgebra::DMatrix;

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().expect("runs and calls are whole numbers"));
    let (runs, calls) = (args.next().unwrap_or(12), args.next().unwrap_or(300_000));
    let Some(path) = adaptarm_testkit::panda_urdf() else {
        eprintln!("no Panda URDF: set ADAPTARM_PANDA_URDF or install example-robot-data");
        std::process::exit(2);
    };
    let model = adaptarm_dynamics::urdf::model_from_urdf_file(&path)
        .and_then(|m| m.locked(&[("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]))
        .expect("the Panda loads and its fingers lock");
    let hand = model.frame_id("panda_hand").expect("the Panda has panda_hand");
    let n = model.dof();
    let mut ws = model.workspace();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| -0.5 + 0.2 * i as f64).collect();
    let (mut j, mut bias, mut tau) = (DMatrix::zeros(6, n), [0.0; 6], vec![0.0; n]);
    let names = ["rnea", "jacobian world", "jacobian local_world_aligned", "placement", "bias local_world_aligned", "frame_kinematics"];
    let mut best = [f64::INFINITY; 6];
    for _ in 0..runs {
        for (k, slot) in best.iter_mut().enumerate() {
            let t = Instant::now();
            for _ in 0..calls {
                let (q, qd) = (black_box(&q[..]), black_box(&qd[..]));
                let ok = match k {
                    0 => model.rnea(&mut ws, q, qd, qd, &mut tau).is_ok(),
                    1 => model.frame_jacobian(&mut ws, q, hand, Reference::World, &mut j).is_ok(),
                    2 => model.frame_jacobian(&mut ws, q, hand, Reference::LocalWorldAligned, &mut j).is_ok(),
                    3 => black_box(model.frame_placement(&mut ws, q, hand)).is_ok(),
                    4 => model.frame_bias_acceleration(&mut ws, q, qd, hand, Reference::LocalWorldAligned, &mut bias).is_ok(),
                    _ => black_box(model.frame_kinematics(&mut ws, q, qd, hand, Reference::LocalWorldAligned, &mut j, &mut bias)).is_ok(),
                };
                assert!(ok);
                black_box((&j, &bias, &tau));
            }
            *slot = slot.min(t.elapsed().as_secs_f64() / calls as f64);
        }
    }
    println!("Panda ({n} joints, fingers locked), frame panda_hand: fastest of {runs} runs of {calls} calls");
    for (name, t) in names.iter().zip(best) {
        println!("  {name:<30} {:8.1} ns   {:.2} x RNEA", t * 1e9, t / best[0]);
    }
}
