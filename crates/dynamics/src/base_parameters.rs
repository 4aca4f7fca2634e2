//! A numerical minimal (base) parameter set: which standard parameters the regressor can identify,
//! the linear map from the standard parameters to them, and the regressor in base form.
//!
//! The regressor of a real arm has dependent columns (a link's mass moment about a fixed axis does
//! not move anything; a distal mass adds to a proximal inertia). Stacking inverse-dynamics
//! regressors `W` at random states and keeping, in parameter order, each column that is
//! independent of the columns kept before it gives the rank `r`, the independent columns and, for
//! each dependent column, its coefficients on the kept ones (`W_dependent = W_independent K`,
//! `K = R11^-1 R12` of the QR of `[W_independent W_dependent]`); then
//!
//! # Math
//!
//! ```text
//! Y theta = Y_b theta_b,   Y_b = Y[:, independent],   theta_b = theta_independent + K theta_dependent
//! ```
//!
//! The kept set is the first basis of the column space in parameter order, so it is fixed by the
//! arm's structure (not by the sampled states, nor by a seed), and with it `K` is unique: every
//! entry point (a `BaseParameterArm`, the simulator, Python's `Robot.base_parameters()`) gives the
//! same set, names and map. A distal mass is regrouped into the proximal parameters it moves with,
//! as in Khalil & Dombre's closed-form grouping (`link1.m + link2.m + ...`).
//!
//! # References
//!
//! Gautier 1991, "Numerical calculation of the base inertial parameters of robots"; Khalil &
//! Dombre 2002, ch. 12; Golub & Van Loan 2013, sections 5.2.2 and 5.4.1 (Householder QR, rank).

use std::sync::Arc;

use nalgebra::DMatrix;

use crate::dynamics::Dynamics;
use crate::error::{check_matrix, DynamicsError};
use crate::regressor::SKIP;
use crate::workspace::Workspace;

/// A minimal parameter set of an arm.
///
/// The columns, the map and the names are behind `Arc`s: they depend on the arm's kinematics
/// alone, so every run of one robot shares one copy of them (the Panda's map is 43 x 70), and
/// whether two runs share it is a pointer comparison; only `values` is each arm's own.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseParameters {
    /// Indices of the standard parameters kept as base columns, ascending.
    pub independent: Arc<Vec<usize>>,
    /// The `r x p` map with `theta_b = map * theta`.
    pub map: Arc<DMatrix<f64>>,
    /// `map * theta` for the arm's true parameters.
    pub values: Vec<f64>,
    /// Each base parameter as a readable linear combination of standard ones.
    pub names: Arc<Vec<String>>,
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
        Ok((&*self.map * nalgebra::DVector::from_column_slice(theta)).as_slice().to_vec())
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

/// The relative tolerance every entry point uses: [`BaseParameterArm::new`], the simulator and
/// the Python `Robot.base_parameters()`.
pub const DEFAULT_TOL: f64 = 1e-8;

/// Seed of the states the regressor is stacked at. The set found does not depend on it (see
/// [`independent_columns`]); it is fixed so that the map is the same to the last bit everywhere.
const SAMPLE_SEED: u64 = 0x5EED;

/// The first independent columns of `w` in column order, and the map that writes every column in
/// them: the `(independent, map)` of a [`BaseParameters`].
///
/// Column `j` is kept iff it is independent of the columns kept before it: its residual after
/// projection onto them is above `tol` times its own norm (and its norm is above `tol` times the
/// largest column norm; smaller columns are zero up to rounding). The test is relative to each
/// column's own size, so scaling a column (a parameter's unit) changes nothing; the kept set is the
/// lexicographically first basis of the column space, a property of the matrix's structure and not
/// of which rows were sampled, provided the rows span it.
///
/// # Math
///
/// ```text
/// Householder reflections in column order, a column whose remaining part is below tol |w_j| is
/// skipped (no reflection):   W[:, kept] = Q R11,   W[:, j] = Q [R12_j; 0]  for a skipped j
/// map[:, kept] = I,   map[:, j] = R11(:k_j, :k_j)^-1 R12_j   (k_j columns kept before j)
/// ```
///
/// so a dependent column is a combination of the kept columns before it only, and its map column
/// is unique (the kept columns are independent). Entries below `1e-10` in size are set to zero.
///
/// # References
///
/// Gautier 1991; Golub & Van Loan 2013, section 5.2.2 (Householder QR), 5.4.1 (rank).
pub fn independent_columns(w: &DMatrix<f64>, tol: f64) -> (Vec<usize>, DMatrix<f64>) {
    let (m, p) = w.shape();
    let mut a = w.clone();
    let norms: Vec<f64> = (0..p).map(|j| w.column(j).norm()).collect();
    let largest = norms.iter().copied().fold(0.0, f64::max);
    let mut kept: Vec<usize> = Vec::new();
    // for each column: how many columns were kept before it
    let mut kept_before = vec![0usize; p];
    let mut v = vec![0.0; m];
    for j in 0..p {
        let k = kept.len();
        kept_before[j] = k;
        if k == m {
            continue;
        }
        // the part of column j that the kept columns do not explain: a[k.., j]
        let alpha = a.view((k, j), (m - k, 1)).norm();
        if norms[j] <= tol * largest || alpha <= tol * norms[j] {
            continue;
        }
        // Householder reflector (I - 2 v v^T / v^T v) mapping a[k.., j] to -sign * alpha e_1,
        // applied to the columns j.. (column-major storage: a[k.., c] is one slice)
        let sign = if a[(k, j)] >= 0.0 { 1.0 } else { -1.0 };
        let v = &mut v[..m - k];
        v.copy_from_slice(&a.as_slice()[j * m + k..(j + 1) * m]);
        v[0] += sign * alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        for c in j..p {
            let col = &mut a.as_mut_slice()[c * m + k..(c + 1) * m];
            let dot: f64 = v.iter().zip(col.iter()).map(|(x, y)| x * y).sum();
            let f = 2.0 * dot / vnorm2;
            for (y, x) in col.iter_mut().zip(v.iter()) {
                *y -= f * x;
            }
        }
        kept.push(j);
    }
    let r = kept.len();
    let mut map = DMatrix::zeros(r, p);
    let mut x = vec![0.0; r];
    for j in 0..p {
        if kept.binary_search(&j).is_ok() {
            continue;
        }
        // R11(:k, :k) x = a[:k, j] by back substitution, k = columns kept before j
        let k = kept_before[j];
        for i in (0..k).rev() {
            let mut s = a[(i, j)];
            for (l, &xl) in x.iter().enumerate().take(k).skip(i + 1) {
                s -= a[(i, kept[l])] * xl;
            }
            x[i] = s / a[(i, kept[i])];
        }
        for (i, &xi) in x.iter().enumerate().take(k) {
            map[(i, j)] = if xi.abs() < 1e-10 { 0.0 } else { xi };
        }
    }
    for (row, &col) in kept.iter().enumerate() {
        map[(row, col)] = 1.0;
    }
    (kept, map)
}

/// The base parameter set of `arm`: the first independent regressor columns in parameter order,
/// found from inverse-dynamics regressors stacked at random states (see [`independent_columns`];
/// `tol` around `1e-8`, [`DEFAULT_TOL`] everywhere in adaptarm).
///
/// The set, its names and its map are a property of the arm's kinematics alone: the same arm
/// gives the same set from every entry point, and an arm with other inertial parameters but the
/// same kinematics gives the same set and map (only `values` differ). Positions are drawn in
/// `[-pi, pi]`, velocities and accelerations in `[-3, 3]`, at `max(3 p / n + 20, 30)` states, the
/// same states every time.
///
/// # Errors
///
/// [`DynamicsError::BadOption`] for `tol` outside `(0, 1)`; any error of the regressor.
pub fn base_parameters(arm: &dyn Dynamics, tol: f64) -> Result<BaseParameters, DynamicsError> {
    if !(tol > 0.0 && tol < 1.0) {
        return Err(DynamicsError::BadOption { name: "tol".into(), value: tol.to_string(), allowed: "0 < tol < 1".into() });
    }
    let n = arm.dof();
    let p = arm.num_parameters();
    let samples = (3 * p / n.max(1) + 20).max(30);
    let mut rng = SplitMix64::new(SAMPLE_SEED);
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
    let (independent, map) = independent_columns(&w, tol);
    let theta = arm.parameters();
    let values = (&map * nalgebra::DVector::from_column_slice(&theta)).as_slice().to_vec();
    let names = base_names(&map, &arm.parameter_names());
    Ok(BaseParameters { independent: Arc::new(independent), map: Arc::new(map), values, names: Arc::new(names) })
}

/// Each row of `map` as a readable combination of the standard parameters' names, its
/// coefficients rounded to 6 decimals (so one off 1 or 0 in its last bits reads as the 1 or 0 it
/// is) without trailing zeros: `"link1.Izz + link2.Iyy - 0.425*link2.mcx"`.
fn base_names(map: &DMatrix<f64>, pnames: &[String]) -> Vec<String> {
    (0..map.nrows())
        .map(|row| {
            let mut out = String::new();
            for (col, name) in pnames.iter().enumerate().take(map.ncols()) {
                let k = format!("{:.6}", map[(row, col)].abs());
                let k = k.trim_end_matches('0').trim_end_matches('.');
                if k == "0" {
                    continue;
                }
                let negative = map[(row, col)] < 0.0;
                out.push_str(match (out.is_empty(), negative) {
                    (true, false) => "",
                    (true, true) => "-",
                    (false, false) => " + ",
                    (false, true) => " - ",
                });
                if k != "1" {
                    out.push_str(k);
                    out.push('*');
                }
                out.push_str(name);
            }
            out
        })
        .collect()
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
    /// `inner` with its base parameter set computed by [`base_parameters`] ([`DEFAULT_TOL`]).
    ///
    /// # Errors
    ///
    /// As [`base_parameters`].
    pub fn new(inner: Arc<dyn Dynamics>) -> Result<Self, DynamicsError> {
        let base = base_parameters(inner.as_ref(), DEFAULT_TOL)?;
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
        self.base.names.to_vec()
    }
    fn shared_parameter_names(&self) -> Arc<Vec<String>> {
        self.base.names.clone()
    }
    fn effort_limits(&self) -> Option<Vec<f64>> {
        self.inner.effort_limits()
    }
    fn velocity_limits(&self) -> Option<Vec<f64>> {
        self.inner.velocity_limits()
    }
    fn base_parameters(&self) -> Option<&BaseParameters> {
        Some(&self.base)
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
