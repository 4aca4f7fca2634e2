//! A numerical minimal (base) parameter set: which standard parameters the regressor can identify,
//! the linear map from the standard parameters to them, and the regressor in base form.
//!
//! The regressor of a real arm has dependent columns (a link's mass moment about a fixed axis does
//! not move anything; a distal mass adds to a proximal inertia). Stacking inverse-dynamics
//! regressors `W` at random states and factoring `W P = Q [R11 R12]` with column pivoting gives the
//! rank `r`, the independent columns (the first `r` pivots) and `K = R11^-1 R12` with
//! `W_dependent = W_independent K`; then
//!
//! # Math
//!
//! ```text
//! Y theta = Y_b theta_b,   Y_b = Y[:, independent],   theta_b = theta_independent + K theta_dependent
//! ```
//!
//! # References
//!
//! Gautier 1991, "Numerical calculation of the base inertial parameters of robots"; Khalil &
//! Dombre 2002, ch. 12; Golub & Van Loan 2013, section 5.4.1 (QR with column pivoting).

use std::sync::Arc;

use nalgebra::DMatrix;

use crate::dynamics::Dynamics;
use crate::error::{check_matrix, DynamicsError};
use crate::regressor::SKIP;
use crate::workspace::Workspace;

/// A minimal parameter set of an arm.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameters {
    /// Indices of the standard parameters kept as base columns, ascending.
    pub independent: Vec<usize>,
    /// The `r x p` map with `theta_b = map * theta`.
    pub map: DMatrix<f64>,
    /// `map * theta` for the arm's true parameters.
    pub values: Vec<f64>,
    /// Each base parameter as a readable linear combination of standard ones.
    pub names: Vec<String>,
}

impl BaseParameters {
    /// Number of base parameters `r`.
    pub fn count(&self) -> usize {
        self.independent.len()
    }

    /// `Y_b = Y[:, independent]`: the base-form regressor from a standard one.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] if `y_b` is not `n x r` or `y` has too few columns.
    pub fn select_columns(&self, y: &DMatrix<f64>, y_b: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        check_matrix("Y_b", y_b, y.nrows(), self.count())?;
        if y.ncols() != self.map.ncols() {
            return Err(DynamicsError::Shape {
                argument: "Y".into(),
                expected: format!("({}, {})", y.nrows(), self.map.ncols()),
                actual: format!("({}, {})", y.nrows(), y.ncols()),
            });
        }
        for (k, &col) in self.independent.iter().enumerate() {
            y_b.set_column(k, &y.column(col));
        }
        Ok(())
    }

    /// `theta_b = map * theta` for any parameter vector (estimates too).
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] for a wrong length.
    pub fn project(&self, theta: &[f64]) -> Result<Vec<f64>, DynamicsError> {
        crate::error::check_vector("theta", theta, self.map.ncols())?;
        Ok((&self.map * nalgebra::DVector::from_column_slice(theta)).as_slice().to_vec())
    }
}

/// A small deterministic generator (SplitMix64) for reproducible sample states.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with the given seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// Householder QR with column pivoting of `a` (m x p, overwritten): returns the column order and
/// leaves `R` in the upper triangle.
fn qr_column_pivoting(a: &mut DMatrix<f64>) -> Vec<usize> {
    let (m, p) = a.shape();
    let mut perm: Vec<usize> = (0..p).collect();
    let mut norms: Vec<f64> = (0..p).map(|j| a.column(j).norm_squared()).collect();
    for k in 0..m.min(p) {
        // pivot: the remaining column of largest norm
        let (best, _) = (k..p).map(|j| (j, norms[j])).fold((k, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        a.swap_columns(k, best);
        perm.swap(k, best);
        norms.swap(k, best);
        // Householder reflector for a[k.., k]
        let alpha = a.view((k, k), (m - k, 1)).norm();
        if alpha == 0.0 {
            continue;
        }
        let sign = if a[(k, k)] >= 0.0 { 1.0 } else { -1.0 };
        let mut v: Vec<f64> = (k..m).map(|i| a[(i, k)]).collect();
        v[0] += sign * alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        for j in k..p {
            let dot: f64 = (k..m).map(|i| v[i - k] * a[(i, j)]).sum();
            let f = 2.0 * dot / vnorm2;
            for i in k..m {
                a[(i, j)] -= f * v[i - k];
            }
        }
        for j in k + 1..p {
            norms[j] = (k + 1..m).map(|i| a[(i, j)] * a[(i, j)]).sum();
        }
    }
    perm
}

/// Computes a base parameter set of `arm` from `samples` random states (0: chosen from the size).
///
/// A column is independent when its pivot exceeds `tol` times the largest one (`tol` around
/// `1e-8`). Positions are drawn in `[-pi, pi]`, velocities and accelerations in `[-3, 3]`; the
/// same seed gives the same set.
///
/// # Errors
///
/// [`DynamicsError::BadOption`] for `tol` outside `(0, 1)`; any error of the regressor.
pub fn base_parameters(arm: &dyn Dynamics, tol: f64, seed: u64) -> Result<BaseParameters, DynamicsError> {
    if !(tol > 0.0 && tol < 1.0) {
        return Err(DynamicsError::BadOption { name: "tol".into(), value: tol.to_string(), allowed: "0 < tol < 1".into() });
    }
    let n = arm.dof();
    let p = arm.num_parameters();
    let samples = (3 * p / n.max(1) + 20).max(30);
    let mut rng = SplitMix64::new(seed);
    let mut ws = arm.workspace();
    let mut y = DMatrix::zeros(n, p);
    let mut w = DMatrix::zeros(samples * n, p);
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for s in 0..samples {
        for j in 0..n {
            q[j] = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            qd[j] = rng.uniform(-3.0, 3.0);
            qdd[j] = rng.uniform(-3.0, 3.0);
        }
        arm.regressor(&mut ws, &q, &qd, &qd, &qdd, &mut y)?;
        w.view_mut((s * n, 0), (n, p)).copy_from(&y);
    }
    let perm = qr_column_pivoting(&mut w);
    let r00 = w[(0, 0)].abs();
    let rank = (0..n * samples).take(p).take_while(|&k| w[(k, k)].abs() > tol * r00).count();
    // K = R11^-1 R12 by back substitution
    let mut k_mat = DMatrix::zeros(rank, p - rank);
    for c in 0..p - rank {
        for i in (0..rank).rev() {
            let mut s = w[(i, rank + c)];
            for j in i + 1..rank {
                s -= w[(i, j)] * k_mat[(j, c)];
            }
            let value = s / w[(i, i)];
            k_mat[(i, c)] = if value.abs() < 1e-10 { 0.0 } else { value };
        }
    }
    // rows in ascending order of the independent column they stand for
    let mut order: Vec<usize> = (0..rank).collect();
    order.sort_by_key(|&i| perm[i]);
    let mut map = DMatrix::zeros(rank, p);
    for (row, &i) in order.iter().enumerate() {
        map[(row, perm[i])] = 1.0;
        for c in 0..p - rank {
            map[(row, perm[rank + c])] = k_mat[(i, c)];
        }
    }
    let independent: Vec<usize> = order.iter().map(|&i| perm[i]).collect();
    let theta = arm.parameters();
    let values = (&map * nalgebra::DVector::from_column_slice(&theta)).as_slice().to_vec();
    let pnames = arm.parameter_names();
    let names = (0..rank)
        .map(|row| {
            let mut terms = Vec::new();
            for col in 0..p {
                // named as printed to 6 decimals, so that a coefficient off 1 or 0 in its last
                // bits (from the QR) reads as the 1 or 0 it is
                let k = format!("{:.6}", map[(row, col)]);
                match k.as_str() {
                    "1.000000" => terms.push(pnames[col].clone()),
                    "0.000000" | "-0.000000" => {}
                    _ => terms.push(format!("{k}*{}", pnames[col])),
                }
            }
            terms.join(" + ")
        })
        .collect();
    Ok(BaseParameters { independent, map, values, names })
}

/// Checks a column map for [`Dynamics::regressor_columns`]: `p` long, every target a column of
/// `y` or [`SKIP`], and `y` as wide as the number of kept columns.
///
/// # Errors
///
/// [`DynamicsError::Shape`] naming `column_map` or `Y`.
pub fn check_column_map(column_map: &[usize], p: usize, y: &DMatrix<f64>) -> Result<(), DynamicsError> {
    // one pass: how many are kept, and the largest target
    let (mut kept, mut top) = (0usize, 0usize);
    for &c in column_map {
        if c != SKIP {
            kept += 1;
            top = top.max(c + 1);
        }
    }
    if column_map.len() != p || top > kept {
        return Err(DynamicsError::Shape {
            argument: "column_map".into(),
            expected: format!("({p},) with targets below the number kept ({kept}) or SKIP"),
            actual: format!("({},)", column_map.len()),
        });
    }
    check_matrix("Y", y, y.nrows(), kept)
}

/// `y[:, column_map[k]] = full[:, k]` for every kept `k`.
///
/// # Errors
///
/// As [`check_column_map`].
pub fn copy_mapped_columns(full: &DMatrix<f64>, column_map: &[usize], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
    check_column_map(column_map, full.ncols(), y)?;
    check_matrix("Y", y, full.nrows(), y.ncols())?;
    for (k, &c) in column_map.iter().enumerate() {
        if c != SKIP {
            y.set_column(c, &full.column(k));
        }
    }
    Ok(())
}

/// An arm re-parameterised by its base parameters: same dynamics, regressors with `r` columns.
/// This is what adaptation runs on for a URDF arm.
#[derive(Clone, Debug)]
pub struct BaseParameterArm {
    /// The arm with standard parameters.
    pub inner: Arc<dyn Dynamics>,
    /// Its base parameter set.
    pub base: BaseParameters,
    /// Standard column -> base column, or [`SKIP`].
    column_map: Vec<usize>,
}

impl BaseParameterArm {
    /// `inner` with its base parameter set computed by [`base_parameters`] (`tol = 1e-8`).
    ///
    /// # Errors
    ///
    /// As [`base_parameters`].
    pub fn new(inner: Arc<dyn Dynamics>) -> Result<Self, DynamicsError> {
        let base = base_parameters(inner.as_ref(), 1e-8, 0x5EED)?;
        Self::with_base(inner, base)
    }

    /// `inner` with a base parameter set computed before.
    ///
    /// # Errors
    ///
    /// [`DynamicsError::Shape`] if `base` is not a set of `inner`'s parameters.
    pub fn with_base(inner: Arc<dyn Dynamics>, base: BaseParameters) -> Result<Self, DynamicsError> {
        let p = inner.num_parameters();
        if base.map.ncols() != p || base.independent.iter().any(|&k| k >= p) {
            return Err(DynamicsError::Shape {
                argument: "base".into(),
                expected: format!("a base parameter set of {p} standard parameters"),
                actual: format!("one of {}", base.map.ncols()),
            });
        }
        let mut column_map = vec![SKIP; p];
        for (b, &k) in base.independent.iter().enumerate() {
            column_map[k] = b;
        }
        Ok(BaseParameterArm { inner, base, column_map })
    }

    fn reduce(&self, ws: &mut Workspace, y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        let full = std::mem::replace(&mut ws.y_full, DMatrix::zeros(0, 0));
        let result = self.base.select_columns(&full, y);
        ws.y_full = full;
        result
    }
}

macro_rules! delegate {
    ($($name:ident($($arg:ident: $ty:ty),*) -> $ret:ty;)*) => {
        $(fn $name(&self, ws: &mut Workspace, $($arg: $ty),*) -> $ret { self.inner.$name(ws, $($arg),*) })*
    };
}

impl Dynamics for BaseParameterArm {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn joint_names(&self) -> &[String] {
        self.inner.joint_names()
    }
    fn num_parameters(&self) -> usize {
        self.base.count()
    }
    fn parameters(&self) -> Vec<f64> {
        self.base.values.clone()
    }
    fn parameter_names(&self) -> Vec<String> {
        self.base.names.clone()
    }
    fn effort_limits(&self) -> Option<Vec<f64>> {
        self.inner.effort_limits()
    }
    fn velocity_limits(&self) -> Option<Vec<f64>> {
        self.inner.velocity_limits()
    }
    fn workspace(&self) -> Workspace {
        let mut ws = self.inner.workspace();
        ws.y_full = DMatrix::zeros(self.inner.dof(), self.inner.num_parameters());
        ws
    }
    fn kinematics(&self) -> Option<&crate::model::Model> {
        self.inner.kinematics()
    }
    delegate! {
        rnea(q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) -> Result<(), DynamicsError>;
        mass_matrix(q: &[f64], h: &mut DMatrix<f64>) -> Result<(), DynamicsError>;
        coriolis_matrix(q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) -> Result<(), DynamicsError>;
        gravity(q: &[f64], g: &mut [f64]) -> Result<(), DynamicsError>;
        forward_dynamics(q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> Result<(), DynamicsError>;
        kinetic_energy(q: &[f64], qd: &[f64]) -> Result<f64, DynamicsError>;
        potential_energy(q: &[f64]) -> Result<f64, DynamicsError>;
    }
    fn regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], qd_r: &[f64], qdd_r: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        // only the base columns are computed (no full-size regressor for a tree)
        self.inner.regressor_columns(ws, q, qd, qd_r, qdd_r, &self.column_map, y)
    }
    fn momentum_regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        let mut full = std::mem::replace(&mut ws.y_full, DMatrix::zeros(0, 0));
        let r = self.inner.momentum_regressor(ws, q, qd, &mut full);
        ws.y_full = full;
        r?;
        self.reduce(ws, y)
    }
    fn gravity_coriolis_transpose_regressor(&self, ws: &mut Workspace, q: &[f64], qd: &[f64], y: &mut DMatrix<f64>) -> Result<(), DynamicsError> {
        let mut full = std::mem::replace(&mut ws.y_full, DMatrix::zeros(0, 0));
        let r = self.inner.gravity_coriolis_transpose_regressor(ws, q, qd, &mut full);
        ws.y_full = full;
        r?;
        self.reduce(ws, y)
    }
}
