//! Bad input through every entry point comes back as a status code and a message naming what
//! was wrong, never as a panic across the boundary (which would abort this test binary); a
//! refused step changes nothing; a saved state resumes bit for bit.

mod common;

use std::ptr;

use adaptarm::controller::*;
use adaptarm::plant::*;
use adaptarm::status::{adaptarm_last_error_length, AdaptarmStatus as S};
use adaptarm::AdaptarmController;
use common::*;

fn ok(s: S) {
    assert_eq!(s, S::Ok, "{}", last_error());
}

fn refused(s: S, status: S, needle: &str) {
    assert_eq!(s, status, "{}", last_error());
    let m = last_error();
    assert!(m.contains(needle), "{m:?} should contain {needle:?}");
    assert_eq!(adaptarm_last_error_length(), m.len());
}

fn state(h: *mut AdaptarmController) -> Vec<f64> {
    let (_, _, l) = sizes(h);
    let mut s = vec![0.0; l];
    // SAFETY: live handle, buffer of its length
    ok(unsafe { adaptarm_controller_state(h, s.as_mut_ptr(), l) });
    s
}

#[test]
fn null_pointers_are_refused() {
    let h = controller_from_file(&kco89_file());
    let (q, qd, mut tau) = ([0.0, 1.745], [0.0; 2], [0.0; 2]);
    let mut n = 0usize;
    // SAFETY: every pointer is NULL or valid; NULL ones are what is tested
    unsafe {
        refused(adaptarm_controller_step(ptr::null_mut(), 0.0, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::InvalidArgument, "adaptarm_controller_step: controller is NULL");
        refused(adaptarm_controller_step(h, 0.0, ptr::null(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::InvalidArgument, "q is NULL");
        refused(adaptarm_controller_step(h, 0.0, q.as_ptr(), qd.as_ptr(), 2, ptr::null_mut()), S::InvalidArgument, "tau_out is NULL");
        refused(adaptarm_controller_dof(h, ptr::null_mut()), S::InvalidArgument, "out is NULL");
        refused(adaptarm_controller_dof(ptr::null(), &mut n), S::InvalidArgument, "controller is NULL");
        refused(adaptarm_controller_reset(h, 0.0, ptr::null(), qd.as_ptr(), 2), S::InvalidArgument, "q0 is NULL");
        refused(adaptarm_controller_theta_hat(h, ptr::null_mut(), 4), S::InvalidArgument, "out is NULL");
        refused(adaptarm_controller_set_state(h, ptr::null(), 3), S::InvalidArgument, "state is NULL");
        refused(adaptarm_controller_from_toml(ptr::null(), ptr::null(), &mut ptr::null_mut()), S::InvalidArgument, "text is NULL");
        refused(adaptarm_controller_from_file(c("x.toml").as_ptr(), ptr::null_mut()), S::InvalidArgument, "out is NULL");
        refused(adaptarm_plant_forward_dynamics(ptr::null_mut(), 0.0, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), 2, tau.as_mut_ptr()), S::InvalidArgument, "plant is NULL");
        // free of NULL is a no-op
        ok(adaptarm_controller_free(ptr::null_mut()));
        ok(adaptarm_plant_free(ptr::null_mut()));
        adaptarm_controller_free(h);
    }
}

#[test]
fn wrong_lengths_nan_time_and_missing_velocity_are_refused_and_change_nothing() {
    let h = controller_from_file(&kco89_file());
    let (q, qd, mut tau) = ([0.0, 1.745, 0.0], [0.0; 3], [0.0; 3]);
    // SAFETY: buffers of at least the lengths passed
    unsafe {
        ok(adaptarm_controller_step(h, 0.0, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
        ok(adaptarm_controller_step(h, 1e-3, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
        let before = state(h);
        refused(adaptarm_controller_step(h, 2e-3, q.as_ptr(), qd.as_ptr(), 3, tau.as_mut_ptr()), S::InvalidArgument, "q has length 3; expected 2");
        let nan = [f64::NAN, 1.0];
        refused(adaptarm_controller_step(h, 2e-3, nan.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::NonFinite, "q[0] = NaN; allowed: finite numbers");
        refused(adaptarm_controller_step(h, f64::INFINITY, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::NonFinite, "t[0] = inf");
        refused(adaptarm_controller_step(h, 0.5e-3, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::TimeNotIncreasing, "t = 0.0005 is not after the previous step's t = 0.001");
        refused(adaptarm_controller_step(h, 1e-3, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()), S::TimeNotIncreasing, "call reset to start again");
        refused(adaptarm_controller_step(h, 2e-3, q.as_ptr(), ptr::null(), 2, tau.as_mut_ptr()), S::MissingVelocity, "qd is missing");
        // tau_out on top of q
        let mut qq = [0.0, 1.745];
        refused(adaptarm_controller_step(h, 2e-3, qq.as_ptr(), qd.as_ptr(), 2, qq.as_mut_ptr()), S::InvalidArgument, "tau_out overlaps q");
        assert_eq!(state(h), before, "a refused step changed the controller");
        let (_, p, l) = sizes(h);
        let mut theta = vec![0.0; p + 1];
        refused(adaptarm_controller_theta_hat(h, theta.as_mut_ptr(), p + 1), S::InvalidArgument, &format!("out has length {}; expected {p}", p + 1));
        let mut bad = before.clone();
        *bad.last_mut().unwrap() = 7.0;
        refused(adaptarm_controller_set_state(h, bad.as_ptr(), l), S::InvalidArgument, "state[phase] = 7");
        bad[0] = f64::NAN;
        refused(adaptarm_controller_set_state(h, bad.as_ptr(), l), S::NonFinite, "state[0] = NaN");
        refused(adaptarm_controller_set_state(h, bad.as_ptr(), l - 1), S::InvalidArgument, &format!("state has length {}; expected {l}", l - 1));
        assert_eq!(state(h), before);
        refused(adaptarm_controller_reset(h, f64::NAN, q.as_ptr(), qd.as_ptr(), 2), S::NonFinite, "t0");
        refused(adaptarm_controller_reset(h, 0.0, q.as_ptr(), ptr::null(), 2), S::MissingVelocity, "qd is missing");
        refused(adaptarm_controller_reference(h, 0.0, ptr::null_mut(), ptr::null_mut(), ptr::null_mut(), 5), S::InvalidArgument, "n = 5; expected 2");
        // the controller still works after all that
        ok(adaptarm_controller_step(h, 2e-3, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
        adaptarm_controller_free(h);
    }
}

#[test]
fn a_saved_state_resumes_bit_for_bit_and_reset_starts_again() {
    let a = controller_from_file(&kco89_file());
    let b = controller_from_file(&kco89_file());
    let qd = [0.1, -0.2];
    let q_at = |k: usize| [0.01 * k as f64, 1.745 - 0.002 * k as f64];
    let mut ta = [[0.0; 2]; 40];
    let mut saved = Vec::new();
    // SAFETY: live handles, buffers of their lengths
    unsafe {
        for (k, tau) in ta.iter_mut().enumerate() {
            ok(adaptarm_controller_step(a, k as f64 * 1e-3, q_at(k).as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
            if k == 19 {
                saved = state(a);
            }
        }
        ok(adaptarm_controller_set_state(b, saved.as_ptr(), saved.len()));
        for (k, expected) in ta.iter().enumerate().skip(20) {
            let mut tau = [0.0; 2];
            ok(adaptarm_controller_step(b, k as f64 * 1e-3, q_at(k).as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
            assert_eq!(tau.map(f64::to_bits), expected.map(f64::to_bits), "step {k}");
        }
        assert_eq!(state(a), state(b));
        // reset: theta_hat back to initial.theta_hat of the file (zeros), and time may start again
        ok(adaptarm_controller_reset(b, 0.0, q_at(0).as_ptr(), qd.as_ptr(), 2));
        let mut theta = [1.0; 4];
        ok(adaptarm_controller_theta_hat(b, theta.as_mut_ptr(), 4));
        assert_eq!(theta, [0.0; 4]);
        let mut tau = [0.0; 2];
        ok(adaptarm_controller_step(b, 0.0, q_at(0).as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()));
        assert_eq!(tau.map(f64::to_bits), ta[0].map(f64::to_bits));
        adaptarm_controller_free(a);
        adaptarm_controller_free(b);
    }
}

#[test]
fn an_invalid_scenario_lists_every_mistake() {
    let text = "duration = -1.0\n[robot]\nkind = \"kco89\"\n[controller]\nkind = \"slotine\"\nlambda = 1.0\n[adaptation]\nkind = \"gradient\"\ngamma = -1.0\n[trajectory]\nkind = \"kco89\"\n";
    let (s, h) = controller_from_toml(text);
    assert!(h.is_null());
    refused(s, S::InvalidScenario, "adaptarm_controller_from_toml: the scenario has");
    let m = last_error();
    for field in ["duration", "controller.kind", "adaptation.gamma"] {
        assert!(m.contains(field), "{m}");
    }
    assert!(m.contains("\"slotine_li\""), "the allowed kinds are named: {m}");
    let (s, _) = controller_from_toml("this is = = not toml");
    refused(s, S::InvalidScenario, "is not valid TOML");
    let (s, p) = plant_from_toml(text);
    assert!(p.is_null());
    refused(s, S::InvalidScenario, "controller.kind");
    let missing = c("/nonexistent/adaptarm/scenario.toml");
    let mut out = ptr::null_mut();
    // SAFETY: valid string and out-pointer
    refused(unsafe { adaptarm_controller_from_file(missing.as_ptr(), &mut out) }, S::Io, "cannot access '/nonexistent/adaptarm/scenario.toml'");
    // not UTF-8
    let bytes = [0xffu8, 0xfe, 0];
    // SAFETY: NUL-terminated
    refused(unsafe { adaptarm_controller_from_toml(bytes.as_ptr().cast(), ptr::null(), &mut out) }, S::InvalidArgument, "text is not UTF-8");
}

#[test]
fn a_payload_change_is_unsupported_by_the_plant() {
    let text = std::fs::read_to_string(kco89_file()).unwrap() + "\n[plant.payload]\ntime = 0.5\nparameters = [0.2, 0.05, 0.03, 0.025]\n";
    // the scenario is valid: the controller is made
    let (s, h) = controller_from_toml(&text);
    ok(s);
    // SAFETY: a live handle
    unsafe { adaptarm_controller_free(h) };
    let (s, p) = plant_from_toml(&text);
    assert!(p.is_null());
    refused(s, S::Unsupported, "plant.payload");
}

#[test]
fn names_come_one_at_a_time_into_buffers_of_any_size() {
    let h = controller_from_file(&kco89_file());
    let (n, p, l) = sizes(h);
    let mut len = 0usize;
    let mut buf = [0 as std::ffi::c_char; 64];
    // SAFETY: buffers of the capacities passed
    unsafe {
        for i in 0..p {
            ok(adaptarm_controller_parameter_name(h, i, ptr::null_mut(), 0, &mut len));
            assert!(len > 0);
            refused(adaptarm_controller_parameter_name(h, i, buf.as_mut_ptr(), len, &mut len), S::BufferTooSmall, "bytes with its NUL");
            ok(adaptarm_controller_parameter_name(h, i, buf.as_mut_ptr(), len + 1, ptr::null_mut()));
            assert_eq!(std::ffi::CStr::from_ptr(buf.as_ptr()).to_bytes().len(), len);
        }
        refused(adaptarm_controller_parameter_name(h, p, buf.as_mut_ptr(), 64, &mut len), S::InvalidArgument, &format!("index {p} is out of range for the {p} parameter names"));
        ok(adaptarm_controller_state_name(h, l - 1, buf.as_mut_ptr(), 64, &mut len));
        assert_eq!(std::ffi::CStr::from_ptr(buf.as_ptr()).to_str().unwrap(), "phase");
        ok(adaptarm_controller_joint_name(h, n - 1, buf.as_mut_ptr(), 64, &mut len));
        refused(adaptarm_controller_joint_name(h, 0, ptr::null_mut(), 5, &mut len), S::InvalidArgument, "buf is NULL with capacity 5");
        adaptarm_controller_free(h);
    }
}

#[test]
fn the_plant_is_the_engines_forward_dynamics() {
    let plant = plant_from_file(&kco89_file());
    let (mut q0, mut qd0) = ([0.0; 2], [0.0; 2]);
    let (mut period, mut duration, mut substeps) = (0.0, 0.0, 0usize);
    let mut n = 0;
    // SAFETY: live handle, buffers of their lengths
    unsafe {
        ok(adaptarm_plant_dof(plant, &mut n));
        assert_eq!(n, 2);
        ok(adaptarm_plant_initial_state(plant, q0.as_mut_ptr(), qd0.as_mut_ptr(), 2));
        assert_eq!(q0, [0.0, 1.745]);
        ok(adaptarm_plant_sampling(plant, &mut period, &mut duration, &mut substeps));
        assert_eq!((period, duration, substeps), (1e-3, 2.0, 1));
        let (q, qd, tau) = ([0.3, 1.2], [0.5, -0.4], [1.0, 0.2]);
        let mut qdd = [0.0; 2];
        ok(adaptarm_plant_forward_dynamics(plant, 0.0, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), 2, qdd.as_mut_ptr()));
        // against the dynamics of the same arm directly
        let s = adaptarm_sim::Scenario::from_file(kco89_file()).unwrap();
        let arm = adaptarm_sim::robot::build_robot(&s).unwrap().plant;
        let mut ws = arm.workspace();
        let mut expected = [0.0; 2];
        arm.forward_dynamics(&mut ws, &q, &qd, &tau, &mut expected).unwrap();
        assert_eq!(qdd.map(f64::to_bits), expected.map(f64::to_bits));
        let nan = [0.0, f64::NAN];
        refused(adaptarm_plant_forward_dynamics(plant, 0.0, q.as_ptr(), nan.as_ptr(), tau.as_ptr(), 2, qdd.as_mut_ptr()), S::NonFinite, "qd[1] = NaN");
        refused(adaptarm_plant_forward_dynamics(plant, 0.0, q.as_ptr(), qd.as_ptr(), tau.as_ptr(), 3, qdd.as_mut_ptr()), S::InvalidArgument, "q has length 3; expected 2");
        adaptarm_plant_free(plant);
    }
}
