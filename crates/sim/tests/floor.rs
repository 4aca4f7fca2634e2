//! The hand-fused KCO89 loop of the benchmarks (`benches/floor/kco89.rs`) computes the engine's
//! run: without this check its time would not be the floor of the same computation.

use std::sync::Arc;

use adaptarm_control::{kco89_reference, Gradient, Kco89Controller};
use adaptarm_dynamics::{Dynamics, Kco89Arm};
use adaptarm_sim::{ArmPlant, ClosedLoop};

#[path = "../benches/floor/kco89.rs"]
mod floor;

#[test]
fn the_floor_loop_computes_the_engines_kco89_run() {
    let arm: Arc<dyn Dynamics> = Arc::new(Kco89Arm::paper());
    let mut cl = ClosedLoop::new(ArmPlant::new(arm.clone()), arm, Arc::new(Kco89Controller::paper()), Arc::new(kco89_reference()))
        .with_adaptation(Box::new(Gradient::diagonal(&[0.2; 4]).unwrap()));
    cl.initial.theta_hat = Some(vec![0.0; 4]);
    cl.monitors.enabled = true;
    let run = cl.run().unwrap();
    let mut log = Vec::new();
    let x = floor::run(&floor::Gains::paper(), &mut log);
    assert_eq!(log.len(), 2001 * floor::ROW);
    let last = |name: &str| run.log.get(name).unwrap().last().unwrap().to_vec();
    let engine: Vec<f64> = [last("q"), last("qd"), last("controller_state"), last("theta_hat"), last("h2_supply"), last("v_norm2")].concat();
    for (i, (a, b)) in engine.iter().zip(&x).enumerate() {
        assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "state {i}: engine {a}, floor {b}");
    }
    // and every logged row of q agrees, not only the last
    let q = &run.log.get("q").unwrap().data;
    for k in 0..2001 {
        for i in 0..2 {
            let (a, b) = (q[k * 2 + i], log[k * floor::ROW + 1 + i]);
            assert!((a - b).abs() <= 1e-12, "row {k}, q{i}: engine {a}, floor {b}");
        }
    }
}
