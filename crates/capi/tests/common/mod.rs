//! Shared by the C-interface tests: scenarios and thin wrappers over the `extern "C"` calls.

#![allow(dead_code)]

use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::ptr;

use adaptarm::controller::*;
use adaptarm::plant::*;
use adaptarm::status::{adaptarm_last_error, AdaptarmStatus};
use adaptarm::{AdaptarmController, AdaptarmPlant};

/// scenarios/kco89.toml (a closed-form arm: no URDF needed).
pub fn kco89_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")
}

/// The Panda Slotine-Li case (fingers locked, base parameters 30 % off, gradient law), sampled.
pub fn panda_toml(urdf: &std::path::Path) -> String {
    format!(
        r#"
name = "panda_slotine_li"
duration = 0.3
[robot]
kind = "urdf"
urdf = "{}"
fixed_joints = ["panda_finger_joint1", "panda_finger_joint2"]
[model]
parameterisation = "base"
parameter_scale = 1.3
[controller]
kind = "slotine_li"
lambda = 10.0
kd = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]
[adaptation]
kind = "gradient"
gamma = 0.05
[trajectory]
kind = "sinusoid"
offset = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]
amplitude = [0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]
frequency = 0.5
phase = 1.5707963267948966
[sampling]
mode = "sampled"
period = 0.001
[output]
decimation = 1
metrics_after = 0.1
"#,
        urdf.display()
    )
}

pub fn c(s: &str) -> CString {
    CString::new(s).expect("no NUL")
}

pub fn last_error() -> String {
    // SAFETY: never NULL, NUL-terminated
    unsafe { CStr::from_ptr(adaptarm_last_error()) }.to_string_lossy().into_owned()
}

pub fn controller_from_file(path: &std::path::Path) -> *mut AdaptarmController {
    let p = c(path.to_str().expect("UTF-8 path"));
    let mut out = ptr::null_mut();
    // SAFETY: valid string and out-pointer
    let s = unsafe { adaptarm_controller_from_file(p.as_ptr(), &mut out) };
    assert_eq!(s, AdaptarmStatus::Ok, "{}", last_error());
    out
}

pub fn controller_from_toml(text: &str) -> (AdaptarmStatus, *mut AdaptarmController) {
    let t = c(text);
    let mut out = ptr::null_mut();
    // SAFETY: valid string and out-pointer
    let s = unsafe { adaptarm_controller_from_toml(t.as_ptr(), ptr::null(), &mut out) };
    (s, out)
}

pub fn plant_from_toml(text: &str) -> (AdaptarmStatus, *mut AdaptarmPlant) {
    let t = c(text);
    let mut out = ptr::null_mut();
    // SAFETY: valid string and out-pointer
    let s = unsafe { adaptarm_plant_from_toml(t.as_ptr(), ptr::null(), &mut out) };
    (s, out)
}

pub fn plant_from_file(path: &std::path::Path) -> *mut AdaptarmPlant {
    let p = c(path.to_str().expect("UTF-8 path"));
    let mut out = ptr::null_mut();
    // SAFETY: valid string and out-pointer
    let s = unsafe { adaptarm_plant_from_file(p.as_ptr(), &mut out) };
    assert_eq!(s, AdaptarmStatus::Ok, "{}", last_error());
    out
}

pub fn sizes(h: *const AdaptarmController) -> (usize, usize, usize) {
    let (mut n, mut p, mut l) = (0, 0, 0);
    // SAFETY: a live handle and valid out-pointers
    unsafe {
        assert_eq!(adaptarm_controller_dof(h, &mut n), AdaptarmStatus::Ok);
        assert_eq!(adaptarm_controller_num_parameters(h, &mut p), AdaptarmStatus::Ok);
        assert_eq!(adaptarm_controller_state_len(h, &mut l), AdaptarmStatus::Ok);
    }
    (n, p, l)
}
