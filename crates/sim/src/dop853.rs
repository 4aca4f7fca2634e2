//! The explicit Runge-Kutta method of order 8 of Dormand and Prince with adaptive step size
//! ("DOP853"): 12 stages, an error estimate of order 5 corrected by one of order 3, and the last
//! stage evaluated at the new point and reused as the first stage of the next step (FSAL).
//! Used for reference-accuracy runs; allocation-free per step after set-up.
//!
//! # Math
//!
//! ```text
//! k_1 = f(t, x),   k_i = f(t + c_i h, x + h sum_{j<i} a_ij k_j),   i = 2..12
//! x_new = x + h sum_i b_i k_i                                        (order 8)
//! e5 = h sum_i E5_i k_i,   e3 = h (sum_i b_i k_i - bhh_1 k_1 - bhh_2 k_9 - bhh_3 k_12)
//! sc_i = atol + rtol max(|x_i|, |x_new,i|)
//! err = |h| ||e5/sc||^2 / sqrt(N (||e5/sc||^2 + 0.01 ||e3/sc||^2))   (with e5, e3 without h)
//! accept when err <= 1;  h_new = h min(10, max(0.2, 0.9 err^(-1/8)))  (no growth after a rejection)
//! ```
//!
//! The integrator steps exactly onto each requested end time (no dense output): the closed loop
//! asks for the log instants and the times where the plant switches, so these are hit exactly.
//! The step size proposed before a shortened last step is kept for the next call.
//!
//! # References
//!
//! Prince & Dormand 1981, "High order embedded Runge-Kutta formulae", J. Comput. Appl. Math. 7;
//! Hairer, Norsett & Wanner 1993, *Solving Ordinary Differential Equations I*, 2nd ed., section
//! II.10 (DOP853, its error estimator and the coefficients of its published code `dop853.f`),
//! section II.4 (starting step size).

// the coefficients are typed as published (30 digits); Rust rounds each to the nearest f64
#![allow(clippy::excessive_precision)]

use crate::error::StepError;
use crate::ode::OdeSystem;

/// Number of stages of the method (the 13th evaluation is the next step's first).
const STAGES: usize = 12;

/// Nodes `c_i`.
const C: [f64; STAGES] = [
    0.0,
    0.526001519587677318785587544488e-1,
    0.789002279381515978178381316732e-1,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
];

/// The strictly lower triangle `a_ij` (row `i` has `i` entries, `j < i`).
const A: [&[f64]; STAGES] = [
    &[],
    &[5.26001519587677318785587544488e-2],
    &[1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2],
    &[2.95875854768068491816892993775e-2, 0.0, 8.87627564304205475450678981324e-2],
    &[2.41365134159266685502369798665e-1, 0.0, -8.84549479328286085344864962717e-1, 9.24834003261792003115737966543e-1],
    &[3.7037037037037037037037037037e-2, 0.0, 0.0, 1.70828608729473871279604482173e-1, 1.25467687566822425016691814123e-1],
    &[3.7109375e-2, 0.0, 0.0, 1.70252211019544039314978060272e-1, 6.02165389804559606850219397283e-2, -1.7578125e-2],
    &[
        3.70920001185047927108779319836e-2,
        0.0,
        0.0,
        1.70383925712239993810214054705e-1,
        1.07262030446373284651809199168e-1,
        -1.53194377486244017527936158236e-2,
        8.27378916381402288758473766002e-3,
    ],
    &[
        6.24110958716075717114429577812e-1,
        0.0,
        0.0,
        -3.36089262944694129406857109825,
        -8.68219346841726006818189891453e-1,
        2.75920996994467083049415600797e1,
        2.01540675504778934086186788979e1,
        -4.34898841810699588477366255144e1,
    ],
    &[
        4.77662536438264365890433908527e-1,
        0.0,
        0.0,
        -2.48811461997166764192642586468,
        -5.90290826836842996371446475743e-1,
        2.12300514481811942347288949897e1,
        1.52792336328824235832596922938e1,
        -3.32882109689848629194453265587e1,
        -2.03312017085086261358222928593e-2,
    ],
    &[
        -9.3714243008598732571704021658e-1,
        0.0,
        0.0,
        5.18637242884406370830023853209,
        1.09143734899672957818500254654,
        -8.14978701074692612513997267357,
        -1.85200656599969598641566180701e1,
        2.27394870993505042818970056734e1,
        2.49360555267965238987089396762,
        -3.0467644718982195003823669022,
    ],
    &[
        2.27331014751653820792359768449,
        0.0,
        0.0,
        -1.05344954667372501984066689879e1,
        -2.00087205822486249909675718444,
        -1.79589318631187989172765950534e1,
        2.79488845294199600508499808837e1,
        -2.85899827713502369474065508674,
        -8.87285693353062954433549289258,
        1.23605671757943030647266201528e1,
        6.43392746015763530355970484046e-1,
    ],
];

/// Weights `b_i` of the 8th-order solution.
const B: [f64; STAGES] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566,
    1.89151789931450038304281599044,
    -5.8012039600105847814672114227,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// Weights of the 5th-order error estimate.
const E5: [f64; STAGES] = [
    0.1312004499419488073250102996e-1,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e1,
    -0.4957589496572501915214079952,
    0.1664377182454986536961530415e1,
    -0.3503288487499736816886487290,
    0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1,
];

/// `bhh_1, bhh_2, bhh_3` of the 3rd-order estimate (on stages 1, 9 and 12).
const BHH: [f64; 3] = [0.244094488188976377952755905512, 0.733846688281611857341361741547, 0.220588235294117647058823529412e-1];

/// Relative and absolute tolerance of the adaptive integrator (per component:
/// `|error_i| <= atol + rtol |x_i|`, in the root-mean-square sense of the estimator).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (> 0).
    pub atol: f64,
}

impl Default for Tolerances {
    /// `rtol = 1e-10`, `atol = 1e-12`.
    fn default() -> Self {
        Tolerances { rtol: 1e-10, atol: 1e-12 }
    }
}

/// Counters of an adaptive integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dop853Stats {
    /// Steps accepted.
    pub accepted: u64,
    /// Steps rejected.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// The DOP853 integrator: its stage buffers, tolerances and step-size state.
#[derive(Clone, Debug)]
pub struct Dop853 {
    dim: usize,
    /// Stage derivatives, `13 * dim` (the 13th is `f(t + h, x_new)`).
    k: Vec<f64>,
    stage: Vec<f64>,
    x_new: Vec<f64>,
    /// Tolerances.
    pub tol: Tolerances,
    /// Largest step allowed (s).
    pub h_max: f64,
    /// Smallest step allowed before giving up (s).
    pub h_min: f64,
    h_proposal: Option<f64>,
    /// Counters.
    pub stats: Dop853Stats,
}

impl Dop853 {
    /// Buffers for states of length `dim`, with the given tolerances, no maximum step and
    /// `h_min = 1e-14`.
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        Dop853 {
            dim,
            k: vec![0.0; 13 * dim],
            stage: vec![0.0; dim],
            x_new: vec![0.0; dim],
            tol,
            h_max: f64::INFINITY,
            h_min: 1e-14,
            h_proposal: None,
            stats: Dop853Stats::default(),
        }
    }

    /// The state dimension the buffers are sized for.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Forgets the step size learnt so far (call when the system changes discontinuously).
    pub fn reset_step_size(&mut self) {
        self.h_proposal = None;
    }

    /// A starting step from `f0 = k_1` (Hairer, Norsett & Wanner 1993, section II.4).
    fn initial_step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, x: &[f64], span: f64) -> Result<f64, StepError> {
        let d = self.dim;
        let (f0, rest) = self.k.split_at_mut(d);
        let d0 = {
            let mut s = 0.0;
            for i in 0..d {
                let sk = self.tol.atol + self.tol.rtol * x[i].abs();
                s += (x[i] / sk) * (x[i] / sk);
            }
            (s / d as f64).sqrt()
        };
        let d1 = {
            let mut s = 0.0;
            for i in 0..d {
                let sk = self.tol.atol + self.tol.rtol * x[i].abs();
                s += (f0[i] / sk) * (f0[i] / sk);
            }
            (s / d as f64).sqrt()
        };
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        h0 = h0.min(span).min(self.h_max);
        // one Euler step, then the second derivative estimate
        for i in 0..d {
            self.stage[i] = x[i] + h0 * f0[i];
        }
        let f1 = &mut rest[..d];
        sys.derivative(t + h0, &self.stage, f1)?;
        self.stats.evaluations += 1;
        let mut s = 0.0;
        for i in 0..d {
            let sk = self.tol.atol + self.tol.rtol * x[i].abs();
            s += ((f1[i] - f0[i]) / sk) * ((f1[i] - f0[i]) / sk);
        }
        let d2 = (s / d as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / 8.0) };
        Ok((100.0 * h0).min(h1).min(self.h_max))
    }

    /// Integrates `x` from `t0` to `t1` (> `t0`), ending exactly at `t1`.
    ///
    /// # Errors
    ///
    /// As [`OdeSystem::derivative`]; [`StepError::StepSizeTooSmall`] when the tolerance cannot be
    /// met with a step above `h_min`; [`StepError::NonFinite`] when a step produces NaN everywhere
    /// it is tried. On error `x` holds the last accepted state.
    pub fn integrate<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t0: f64, t1: f64, x: &mut [f64]) -> Result<(), StepError> {
        let d = self.dim;
        let x = &mut x[..d];
        if t1 <= t0 {
            return Ok(());
        }
        let mut t = t0;
        sys.derivative(t, x, &mut self.k[..d])?;
        self.stats.evaluations += 1;
        let mut h = match self.h_proposal {
            Some(h) => h,
            None => self.initial_step(sys, t, x, t1 - t0)?,
        };
        let mut rejected = false;
        loop {
            let remaining = t1 - t;
            let mut last = false;
            let mut h_step = h.min(self.h_max);
            if h_step >= remaining * (1.0 - 1e-12) {
                h_step = remaining;
                last = true;
            }
            // stages 2..12
            for s in 1..STAGES {
                for i in 0..d {
                    let mut acc = 0.0;
                    for (j, a) in A[s].iter().enumerate() {
                        if *a != 0.0 {
                            acc += a * self.k[j * d + i];
                        }
                    }
                    self.stage[i] = x[i] + h_step * acc;
                }
                let (_, ks) = self.k.split_at_mut(s * d);
                sys.derivative(t + C[s] * h_step, &self.stage, &mut ks[..d])?;
                self.stats.evaluations += 1;
            }
            // 8th-order solution and the two error estimates
            let mut err5 = 0.0;
            let mut err3 = 0.0;
            for i in 0..d {
                let mut inc = 0.0;
                let mut e5 = 0.0;
                for s in 0..STAGES {
                    let kv = self.k[s * d + i];
                    inc += B[s] * kv;
                    e5 += E5[s] * kv;
                }
                let e3 = inc - BHH[0] * self.k[i] - BHH[1] * self.k[8 * d + i] - BHH[2] * self.k[11 * d + i];
                self.x_new[i] = x[i] + h_step * inc;
                let sk = self.tol.atol + self.tol.rtol * x[i].abs().max(self.x_new[i].abs());
                err5 += (e5 / sk) * (e5 / sk);
                err3 += (e3 / sk) * (e3 / sk);
            }
            let mut deno = err5 + 0.01 * err3;
            if deno <= 0.0 {
                deno = 1.0;
            }
            let err = h_step.abs() * err5 / (d as f64 * deno).sqrt();
            if !err.is_finite() {
                // a stage blew up: retry smaller, as for a large error
                self.stats.rejected += 1;
                h = 0.2 * h_step;
                rejected = true;
                if h < self.h_min {
                    return Err(StepError::NonFinite { what: "adaptive step" });
                }
                continue;
            }
            if err <= 1.0 {
                // accept; the last evaluation f(t + h, x_new) is the next step's first stage
                let (k0, rest) = self.k.split_at_mut(d);
                let k12 = &mut rest[11 * d..12 * d];
                sys.derivative(t + h_step, &self.x_new, k12)?;
                self.stats.evaluations += 1;
                k0.copy_from_slice(k12);
                x.copy_from_slice(&self.x_new);
                self.stats.accepted += 1;
                let mut factor = if err == 0.0 { 10.0 } else { (0.9 * err.powf(-1.0 / 8.0)).clamp(0.2, 10.0) };
                if rejected {
                    factor = factor.min(1.0);
                }
                rejected = false;
                let proposal = h_step * factor;
                if last {
                    // a step shortened to land on t1 says little about the next one: keep h
                    self.h_proposal = Some(if h_step < h { h.max(proposal) } else { proposal });
                    return Ok(());
                }
                t += h_step;
                h = proposal;
            } else {
                self.stats.rejected += 1;
                rejected = true;
                h = h_step * (0.9 * err.powf(-1.0 / 8.0)).max(0.2);
                if h < self.h_min {
                    return Err(StepError::StepSizeTooSmall { h_min: self.h_min });
                }
            }
        }
    }
}
