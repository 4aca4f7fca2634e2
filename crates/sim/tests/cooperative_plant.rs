//! The cooperative plant (two planar arms holding a bar, ZA91-coop): with zero torque the energy
//! is kept and its drift falls as `dt^4` under RK4, the grasp residual stays below `1e-9`, and the
//! object's Newton-Euler equation holds with the logged contact wrenches.

use adaptarm_control::cooperative::grasp::grasp_apply;
use adaptarm_control::cooperative::{Pose, RigidObject, TaskSpace, ZeroTorque};
use adaptarm_sim::cooperative::{holding_configuration, za91_coop};
use adaptarm_sim::{CooperativePlant, CooperativePlantParts, Integrator, Mode, MonitorConfig, Run, Settings, Simulation};
use nalgebra::Vector3;

fn plant() -> (CooperativePlant, Vec<f64>, Vec<f64>, Vec<f64>) {
    let (arms, bar, start, seeds) = za91_coop().unwrap();
    let nu = [0.15, -0.1, 0.6];
    let (q, qd) = holding_configuration(TaskSpace::Planar, &arms, &start, &nu, &seeds).unwrap();
    let parts = CooperativePlantParts {
        space: TaskSpace::Planar,
        arms,
        object_parameters: bar.clone(),
        gravity: Vector3::new(0.0, -9.81, 0.0),
        baumgarte: 20.0,
        load_shares: vec![1.0, 1.0],
        moment_scale: 0.2,
        disturbance: None,
    };
    (CooperativePlant::new(parts).unwrap(), q, qd, bar)
}

fn run(period: f64, duration: f64) -> Run {
    let (plant, q, qd, _) = plant();
    let sim = Simulation {
        name: "za91 zero torque".into(),
        plant: Box::new(plant),
        controller: Box::new(ZeroTorque::new(q.clone())),
        position_sensor: Default::default(),
        velocity_sensor: Default::default(),
        monitors: MonitorConfig { enabled: false, ..Default::default() },
        settings: Settings { duration, mode: Mode::Continuous, period, integrator: Integrator::Rk4 { substeps: 1 }, ..Default::default() },
        initial_q: Some(q),
        initial_qd: Some(qd),
        theta_true: None,
        progress: None,
    };
    sim.run().unwrap()
}

fn column_max(run: &Run, name: &str) -> f64 {
    let s = run.log.get(name).unwrap();
    (0..s.rows()).flat_map(|k| s.row(k).to_vec()).fold(0.0f64, |m, v| m.max(v.abs()))
}

#[test]
fn zero_torque_keeps_the_energy_with_a_drift_falling_as_dt4_and_the_grasps_closed() {
    let mut drifts = Vec::new();
    // 0.4 s of the chain falling from a moving start (joint speeds up to 8 rad/s; later the
    // free fall becomes violent near singular poses, which says nothing of the integrator's order)
    for period in [4e-3, 2e-3, 1e-3] {
        let r = run(period, 0.4);
        let e = r.log.get("energy").unwrap().column(0);
        let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
        let residual = column_max(&r, "grasp_residual");
        println!("dt = {period}: energy {:.6} J, drift {drift:.3e} J, grasp residual {residual:.3e}", e[0]);
        if period <= 1e-3 {
            assert!(residual < 1e-9, "grasp residual {residual:e} at dt = {period}");
        }
        // the arms and the bar really move (the energy moves between its kinds)
        let qd = column_max(&r, "qd");
        assert!(qd > 1.0, "max |q'| {qd}");
        drifts.push(drift);
    }
    for w in drifts.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 11.0 && ratio < 24.0, "halving dt divides the drift by {ratio} (RK4: 16); drifts {drifts:?}");
    }
    assert!(drifts[2] < 1e-8, "{drifts:?}");
}

#[test]
fn the_object_obeys_newton_euler_with_the_logged_contact_wrenches() {
    let (_, _, _, bar) = plant();
    let dt = 1e-3;
    let r = run(dt, 0.4);
    let object = RigidObject::new(TaskSpace::Planar, Vector3::new(0.0, -9.81, 0.0));
    let pose = r.log.get("object_pose").unwrap();
    let twist = r.log.get("object_twist").unwrap();
    let wrench = r.log.get("contact_wrench").unwrap();
    let grasps = [Pose::planar(-0.2, 0.0, 0.0), Pose::planar(0.2, 0.0, std::f64::consts::PI)];
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..pose.rows() - 1 {
        let p = pose.row(k);
        let o = Pose::planar(p[0], p[1], p[2]);
        let nu = twist.row(k);
        let acc: Vec<f64> = (0..3).map(|i| (twist.row(k + 1)[i] - twist.row(k - 1)[i]) / (2.0 * dt)).collect();
        let mut lhs = [0.0; 3];
        object.wrench(&o.rot, &bar, nu, nu, &acc, &mut lhs);
        let mut rhs = [0.0; 3];
        let f = wrench.row(k);
        for (i, g) in grasps.iter().enumerate() {
            let mut gf = [0.0; 3];
            grasp_apply(TaskSpace::Planar, &(o.rot * g.pos), &f[3 * i..3 * i + 3], &mut gf);
            for c in 0..3 {
                rhs[c] += gf[c];
            }
        }
        for c in 0..3 {
            worst = worst.max((lhs[c] - rhs[c]).abs());
            scale = scale.max(rhs[c].abs());
        }
    }
    println!("Newton-Euler residual {worst:.3e} N (N m) against wrenches up to {scale:.3}");
    assert!(scale > 1.0);
    // central differences of the logged twist at 1 ms: O(dt^2) error
    assert!(worst < 1e-4 * scale, "{worst} vs {scale}");
}

