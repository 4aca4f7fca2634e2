//! The floor of the KCO89 2-s case on this machine: the same closed loop as `scenarios/kco89.toml`
//! (KCO89 law, gradient update, the Slotine-Li arm in absolute angles, the quintic reference, RK4
//! at 1 kHz, both monitor integrals, every row logged) hand-fused into one function of fixed-size
//! arrays. Not toolkit code: a yardstick. Nothing generic is left to pay for (no dynamic sizes,
//! no calls between blocks, no checks), so its time is what the arithmetic and the dependency chain
//! of four sequential RK4 stages cost on the hardware; the engine's time over it is the price of
//! the engine's generality. `tests/floor.rs` checks that it computes the engine's run.
//!
//! # Math
//!
//! ```text
//! e = q - q_d,  v = w + e',  f1 = q''_d - K_v e' - K_p e,  f2 = q' - v        (KCO89 eqs. 4.1-4.4)
//! w' = -lambda w - (lambda - K_v) e' + K_p e
//! tau = Y(q, q', f2, f1) theta^,  theta^' = -gamma Y^T v                       (eq. 4.17, gradient law)
//! H q'' + C q' = tau                                                         (the arm, G = 0)
//! m' = (v^T Y (theta^ - theta), v^T v)                                        (the monitors)
//! ```
//!
//! # References
//!
//! Kelly, Carelli & Ortega 1989, section 4.4; SPEC.md section 2.

/// The true parameters `theta = (0.15, 0.04, 0.03, 0.025)`.
pub const THETA: [f64; 4] = [0.15, 0.04, 0.03, 0.025];

/// Values logged per row: t, q, q', q_d, q'_d, q''_d, tau, v, theta^, w, the two monitors.
pub const ROW: usize = 1 + 2 * 8 + 4 + 2;

/// Gains of one run.
#[derive(Clone, Copy, Debug)]
pub struct Gains {
    /// `K_v` (diagonal).
    pub k_v: [f64; 2],
    /// `K_p` (diagonal).
    pub k_p: [f64; 2],
    /// The filter pole.
    pub lambda: f64,
    /// The adaptation gain (`Gamma = gamma I`).
    pub gamma: f64,
}

impl Gains {
    /// The paper's gains: `k1 = 20`, `k2 = 30`, `lambda = 30`, `gamma = 0.2`.
    pub fn paper() -> Self {
        Gains { k_v: [40.0, 60.0], k_p: [400.0, 900.0], lambda: 30.0, gamma: 0.2 }
    }
}

/// `(q_d, q'_d, q''_d)` of joint 1 (quintic 0 -> 1 rad over 0.5 s); joint 2 holds 1.745 rad.
#[inline(always)]
fn reference(t: f64) -> (f64, f64, f64) {
    let inv = 2.0;
    let s = (t * inv).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    (s3 * (10.0 - 15.0 * s + 6.0 * s2), 30.0 * s2 * (1.0 - 2.0 * s + s2) * inv, 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) * (inv * inv))
}

/// The loop's right-hand side at `(t, x)`, `x = [q, q', w, theta^, m]`, and the row's outputs
/// `(tau, v, reference)`.
#[inline(always)]
fn rhs(g: &Gains, t: f64, x: &[f64; 12]) -> ([f64; 12], [f64; 2], [f64; 2], [f64; 6]) {
    let (p, pd, pdd) = reference(t);
    let (q_d, qd_d, qdd_d) = ([p, 1.745], [pd, 0.0], [pdd, 0.0]);
    let (q, qd, w) = ([x[0], x[1]], [x[2], x[3]], [x[4], x[5]]);
    let th = [x[6], x[7], x[8], x[9]];
    let mut dx = [0.0; 12];
    let (mut v, mut f1, mut f2) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for i in 0..2 {
        let e = q[i] - q_d[i];
        let ed = qd[i] - qd_d[i];
        v[i] = w[i] + ed;
        f1[i] = qdd_d[i] - g.k_v[i] * ed - g.k_p[i] * e;
        f2[i] = qd[i] - v[i];
        dx[4 + i] = -g.lambda * w[i] - (g.lambda - g.k_v[i]) * ed + g.k_p[i] * e;
    }
    let (s, c) = (q[1] - q[0]).sin_cos();
    let y0 = [f1[0], 0.0, c * f1[1] - s * qd[1] * f2[1], s * f1[1] + c * qd[1] * f2[1]];
    let y1 = [0.0, f1[1], c * f1[0] + s * qd[0] * f2[0], s * f1[0] - c * qd[0] * f2[0]];
    let mut tau = [0.0; 2];
    let mut supply = 0.0;
    for k in 0..4 {
        tau[0] += y0[k] * th[k];
        tau[1] += y1[k] * th[k];
        let yv = y0[k] * v[0] + y1[k] * v[1];
        dx[6 + k] = -g.gamma * yv;
        supply += yv * (th[k] - THETA[k]);
    }
    let [t1, t2, t3, t4] = THETA;
    let m12 = t3 * c + t4 * s;
    let d = -t3 * s + t4 * c;
    let r = [tau[0] - d * qd[1] * qd[1], tau[1] + d * qd[0] * qd[0]];
    let det = t1 * t2 - m12 * m12;
    dx[0] = qd[0];
    dx[1] = qd[1];
    dx[2] = (t2 * r[0] - m12 * r[1]) / det;
    dx[3] = (t1 * r[1] - m12 * r[0]) / det;
    dx[10] = supply;
    dx[11] = v[0] * v[0] + v[1] * v[1];
    (dx, tau, v, [q_d[0], q_d[1], qd_d[0], qd_d[1], qdd_d[0], qdd_d[1]])
}

/// Runs the 2-s case (2000 RK4 steps of 1 ms) with gains `g`, logging every row into `log`
/// (cleared; `ROW` values per row; give it the capacity of 2001 rows to keep allocation out of
/// the loop), and returns the final state `[q, q', w, theta^, m]`.
pub fn run(g: &Gains, log: &mut Vec<f64>) -> [f64; 12] {
    let h = 1e-3;
    let mut x = [0.0; 12];
    x[1] = 1.745;
    log.clear();
    for k in 0..=2000 {
        let t = k as f64 * h;
        let (k1, tau, v, r) = rhs(g, t, &x);
        log.push(t);
        log.extend_from_slice(&x[..4]);
        log.extend_from_slice(&r);
        log.extend_from_slice(&tau);
        log.extend_from_slice(&v);
        log.extend_from_slice(&x[4..12]);
        if k == 2000 {
            break;
        }
        let stage = |x: &[f64; 12], k: &[f64; 12], a: f64| -> [f64; 12] { std::array::from_fn(|i| x[i] + a * k[i]) };
        let (k2, ..) = rhs(g, t + 0.5 * h, &stage(&x, &k1, 0.5 * h));
        let (k3, ..) = rhs(g, t + 0.5 * h, &stage(&x, &k2, 0.5 * h));
        let (k4, ..) = rhs(g, t + h, &stage(&x, &k3, h));
        for i in 0..12 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        if !x.iter().all(|v| v.is_finite()) {
            break;
        }
    }
    x
}
