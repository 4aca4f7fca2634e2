//! `adaptarm_controller_step` (and the other per-sample calls) allocate nothing after set-up, on
//! the KCO89 arm and on the Panda (base parameters), counted by the testkit's allocator.

mod common;

use adaptarm::controller::*;
use adaptarm::plant::*;
use adaptarm::status::AdaptarmStatus;
use adaptarm_testkit::{count_allocations, CountingAllocator};
use common::*;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Runs `steps` samples of the scenario's controller against its plant (explicit Euler, the
/// integrator does not matter here) and returns the allocations of the per-sample calls.
fn per_sample_allocations(ctrl: *mut adaptarm::AdaptarmController, plant: *mut adaptarm::AdaptarmPlant, steps: usize) -> usize {
    let (n, p, l) = sizes(ctrl);
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    let (mut tau, mut qdd, mut theta, mut state) = (vec![0.0; n], vec![0.0; n], vec![0.0; p], vec![0.0; l]);
    let (mut q_d, mut qd_d, mut qdd_d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut needs = 0;
    let h = 1e-3;
    // SAFETY: live handles and buffers of the checked sizes throughout
    unsafe {
        assert_eq!(adaptarm_plant_initial_state(plant, q.as_mut_ptr(), qd.as_mut_ptr(), n), AdaptarmStatus::Ok);
        assert_eq!(adaptarm_controller_needs_velocity(ctrl, &mut needs), AdaptarmStatus::Ok);
        assert_eq!(adaptarm_controller_reset(ctrl, 0.0, q.as_ptr(), qd.as_ptr(), n), AdaptarmStatus::Ok);
        // one warm-up step outside the count
        assert_eq!(adaptarm_controller_step(ctrl, 0.0, q.as_ptr(), qd.as_ptr(), n, tau.as_mut_ptr()), AdaptarmStatus::Ok);
        let (count, ()) = count_allocations(|| {
            for k in 1..=steps {
                let t = k as f64 * h;
                assert_eq!(adaptarm_plant_forward_dynamics(plant, t, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), n, qdd.as_mut_ptr()), AdaptarmStatus::Ok);
                for i in 0..n {
                    q[i] += h * qd[i];
                    qd[i] += h * qdd[i];
                }
                let qd_ptr = if needs == 1 { qd.as_ptr() } else { std::ptr::null() };
                assert_eq!(adaptarm_controller_step(ctrl, t, q.as_ptr(), qd_ptr, n, tau.as_mut_ptr()), AdaptarmStatus::Ok);
                assert_eq!(adaptarm_controller_theta_hat(ctrl, theta.as_mut_ptr(), p), AdaptarmStatus::Ok);
                assert_eq!(adaptarm_controller_reference(ctrl, t, q_d.as_mut_ptr(), qd_d.as_mut_ptr(), qdd_d.as_mut_ptr(), n), AdaptarmStatus::Ok);
                if k % 10 == 0 {
                    assert_eq!(adaptarm_controller_state(ctrl, state.as_mut_ptr(), l), AdaptarmStatus::Ok);
                    assert_eq!(adaptarm_controller_set_state(ctrl, state.as_ptr(), l), AdaptarmStatus::Ok);
                }
            }
        });
        assert!(tau.iter().chain(&theta).all(|v| v.is_finite()));
        count
    }
}

#[test]
fn the_counter_counts() {
    let (count, v) = count_allocations(|| vec![1.0f64; 3]);
    assert!(count >= 1 && v.len() == 3);
}

#[test]
fn a_step_allocates_nothing_on_the_kco89_arm() {
    let ctrl = controller_from_file(&kco89_file());
    let plant = plant_from_file(&kco89_file());
    assert_eq!(per_sample_allocations(ctrl, plant, 200), 0);
    // SAFETY: live handles, freed once
    unsafe {
        adaptarm_controller_free(ctrl);
        adaptarm_plant_free(plant);
    }
}

#[test]
fn a_step_allocates_nothing_on_the_panda() {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); skipping");
        return;
    };
    let text = panda_toml(&urdf);
    let (s, ctrl) = controller_from_toml(&text);
    assert_eq!(s, AdaptarmStatus::Ok, "{}", last_error());
    let (s, plant) = plant_from_toml(&text);
    assert_eq!(s, AdaptarmStatus::Ok, "{}", last_error());
    assert_eq!(sizes(ctrl).0, 7);
    assert_eq!(per_sample_allocations(ctrl, plant, 200), 0);
    // SAFETY: live handles, freed once
    unsafe {
        adaptarm_controller_free(ctrl);
        adaptarm_plant_free(plant);
    }
}
