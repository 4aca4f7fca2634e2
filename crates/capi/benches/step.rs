//! One `adaptarm_controller_step` for the Panda (Slotine-Li, gradient law on the 43 base
//! parameters, fingers locked), beside `ControllerStack::step` of the same scenario called from
//! Rust: the price of the C interface's checks and guard. Both replay the measurements of one
//! closed-loop run (explicit Euler on the plant's forward dynamics, 300 samples at 1 kHz), timing
//! the steps only.

use std::hint::black_box;
use std::ptr;
use std::time::{Duration, Instant};

use adaptarm::controller::*;
use adaptarm::plant::*;
use adaptarm::status::AdaptarmStatus;
use criterion::{criterion_group, criterion_main, Criterion};

const SAMPLES: usize = 300;

fn panda_toml(urdf: &std::path::Path) -> String {
    format!(
        "duration = 0.3\n[robot]\nkind = \"urdf\"\nurdf = \"{}\"\nfixed_joints = [\"panda_finger_joint1\", \"panda_finger_joint2\"]\n\
         [model]\nparameterisation = \"base\"\nparameter_scale = 1.3\n\
         [controller]\nkind = \"slotine_li\"\nlambda = 10.0\nkd = [20.0, 20.0, 10.0, 10.0, 2.0, 2.0, 0.5]\n\
         [adaptation]\nkind = \"gradient\"\ngamma = 0.5\n\
         [trajectory]\nkind = \"sinusoid\"\noffset = [0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8]\namplitude = [0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]\nfrequency = 0.5\nphase = 1.5707963267948966\n\
         [sampling]\nmode = \"sampled\"\nperiod = 0.001\n[output]\nmetrics_after = 0.1\n",
        urdf.display()
    )
}

/// `iters` steps `f(false, k, measurement k, tau)` in runs of [`SAMPLES`], each run after an untimed
/// `f(true, 0, measurement 0, tau)` (a reset); the time of the steps alone.
fn timed(iters: u64, measured: &[[f64; 14]], mut f: impl FnMut(bool, usize, &[f64; 14], &mut [f64; 7])) -> Duration {
    let mut total = Duration::ZERO;
    let mut tau = [0.0; 7];
    let mut done = 0u64;
    while done < iters {
        f(true, 0, &measured[0], &mut tau);
        let run = (iters - done).min(measured.len() as u64) as usize;
        let start = Instant::now();
        for (k, m) in measured.iter().enumerate().take(run) {
            f(false, k, black_box(m), &mut tau);
        }
        total += start.elapsed();
        black_box(tau);
        done += run as u64;
    }
    total
}

fn bench_step(c: &mut Criterion) {
    let Some(urdf) = adaptarm_testkit::panda_urdf() else {
        eprintln!("panda.urdf not found (set ADAPTARM_PANDA_URDF); skipping");
        return;
    };
    let text = std::ffi::CString::new(panda_toml(&urdf)).expect("no NUL");
    let (mut ctrl, mut plant) = (ptr::null_mut(), ptr::null_mut());
    let n = 7;
    let mut measured = vec![[0.0f64; 14]; SAMPLES];
    // SAFETY: valid strings, out-pointers and buffers of the handles' sizes throughout
    unsafe {
        let last = || std::ffi::CStr::from_ptr(adaptarm::status::adaptarm_last_error()).to_string_lossy().into_owned();
        assert_eq!(adaptarm_controller_from_toml(text.as_ptr(), ptr::null(), &mut ctrl), AdaptarmStatus::Ok, "{}", last());
        assert_eq!(adaptarm_plant_from_toml(text.as_ptr(), ptr::null(), &mut plant), AdaptarmStatus::Ok);
        let mut x = [0.0f64; 14];
        let (q, qd) = x.split_at_mut(n);
        assert_eq!(adaptarm_plant_initial_state(plant, q.as_mut_ptr(), qd.as_mut_ptr(), n), AdaptarmStatus::Ok);
        let (mut tau, mut qdd) = ([0.0; 7], [0.0; 7]);
        for (k, m) in measured.iter_mut().enumerate() {
            *m = x;
            let t = k as f64 * 1e-3;
            assert_eq!(adaptarm_controller_step(ctrl, t, x.as_ptr(), x[n..].as_ptr(), n, tau.as_mut_ptr()), AdaptarmStatus::Ok);
            assert_eq!(adaptarm_plant_forward_dynamics(plant, t, x.as_ptr(), x[n..].as_ptr(), tau.as_ptr(), n, qdd.as_mut_ptr()), AdaptarmStatus::Ok);
            for i in 0..n {
                x[i] += 1e-3 * x[n + i];
                x[n + i] += 1e-3 * qdd[i];
            }
        }
    }
    let s = adaptarm_sim::Scenario::from_toml_str(&panda_toml(&urdf), std::path::Path::new("")).expect("valid scenario");
    let mut stack = adaptarm_sim::build_stack(&s).expect("the stack builds");

    let mut group = c.benchmark_group("panda_slotine_li_gradient_base");
    group.bench_function("adaptarm_controller_step", |b| {
        b.iter_custom(|iters| {
            timed(iters, &measured, |reset, k, m, tau| {
                // SAFETY: a live handle and buffers of its sizes
                let s = unsafe {
                    if reset {
                        adaptarm_controller_reset(ctrl, 0.0, m.as_ptr(), m[7..].as_ptr(), 7)
                    } else {
                        adaptarm_controller_step(ctrl, k as f64 * 1e-3, m.as_ptr(), m[7..].as_ptr(), 7, tau.as_mut_ptr())
                    }
                };
                assert_eq!(s, AdaptarmStatus::Ok);
            })
        })
    });
    group.bench_function("ControllerStack::step (Rust)", |b| {
        b.iter_custom(|iters| {
            timed(iters, &measured, |reset, k, m, tau| {
                if reset {
                    stack.reset(0.0, &m[..7], Some(&m[7..])).expect("the reset succeeds");
                } else {
                    stack.step(k as f64 * 1e-3, &m[..7], Some(&m[7..]), tau).expect("the step succeeds");
                }
            })
        })
    });
    group.finish();
    // SAFETY: live handles, freed once
    unsafe {
        adaptarm_controller_free(ctrl);
        adaptarm_plant_free(plant);
    }
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
