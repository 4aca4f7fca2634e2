//! What a run returns: named arrays with time along the first axis, and facts about the run.
//!
//! # Arrays of a closed-loop run
//!
//! `N` rows (logged instants: every `decimation`-th control step and the final instant), `n`
//! joints, `p` parameters. Row `k` holds the values at time `t[k]`; in sampled mode `tau` is the
//! torque held from `t[k]` to the next sample.
//!
//! | name | shape | meaning |
//! |---|---|---|
//! | `t` | (N,) | time (s) |
//! | `q`, `qd` | (N, n) | the plant's true positions and velocities |
//! | `q_ref`, `qd_ref`, `qdd_ref` | (N, n) | the desired motion `q_d`, `q'_d`, `q''_d` |
//! | `q_meas` | (N, n) | the position the controller saw (after sensors) |
//! | `qd_hat` | (N, n) | the velocity the controller used (measured, finite difference or observer) |
//! | `tau` | (N, n) | torque applied to the arm (after actuator models) |
//! | `tau_cmd` | (N, n) | torque commanded by the controller |
//! | `v` | (N, n) | the passivity output driving the adaptation law |
//! | `theta_hat` | (N, p) | the estimate used in the torque |
//! | `controller_state`, `adaptation_state`, `observer_state` | (N, .) | the blocks' own states |
//! | `h2_supply` | (N,) | `<Phi theta~, v>_T = int_0^T v^T Phi theta~ dt` |
//! | `h1_supply` | (N,) | `<-v, Phi theta~>_T = -h2_supply` |
//! | `v_norm2` | (N,) | `||v||^2_T = int_0^T v^T v dt` |
//! | `h_min_eig` | (N,) | smallest eigenvalue of the plant's `H(q(t))` |
//! | `lyapunov` | (N,) | `V = v^T H(q) v / 2 + theta~^T Gamma^-1 theta~ / 2` |
//!
//! The monitor arrays exist when the true parameters are known in the controller's
//! parameterisation (and `lyapunov` when the adaptation gain is known).

use std::cell::RefCell;
use std::sync::Arc;

use adaptarm_dynamics::base_parameters::BaseParameters;
use serde::Serialize;

/// One named array: `rows x width` values, row-major; `scalar` arrays have shape `(rows,)`.
#[derive(Clone, PartialEq, Serialize)]
pub struct Series {
    /// Its name (`"q"`, `"theta_hat"`).
    pub name: String,
    /// Values per row.
    pub width: usize,
    /// Whether the array is one-dimensional (`width == 1`, shape `(rows,)`).
    pub scalar: bool,
    /// The values, row after row.
    pub data: Vec<f64>,
}

impl Series {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.width).unwrap_or(0)
    }

    /// The shape as numpy would give it.
    pub fn shape(&self) -> Vec<usize> {
        if self.scalar {
            vec![self.rows()]
        } else {
            vec![self.rows(), self.width]
        }
    }

    /// Row `k`.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.data[k * self.width..(k + 1) * self.width]
    }

    /// Column `j` as a vector.
    pub fn column(&self, j: usize) -> Vec<f64> {
        self.data.iter().skip(j).step_by(self.width.max(1)).copied().collect()
    }

    /// The last row, if any.
    pub fn last(&self) -> Option<&[f64]> {
        let r = self.rows();
        (r > 0).then(|| self.row(r - 1))
    }
}

impl std::fmt::Debug for Series {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{:?}", self.name, self.shape())
    }
}

/// A handle of one array of a [`RunLog`], given out when a block declares the array in a
/// [`LogLayout`] (so no block knows another's index).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel(usize);

/// The arrays a run will log, declared one by one by the blocks that fill them.
#[derive(Clone, Debug, Default)]
pub struct LogLayout {
    entries: Vec<(String, usize, bool)>,
}

impl LogLayout {
    /// An empty layout.
    pub fn new() -> Self {
        LogLayout::default()
    }

    /// Declares an array of `width` values per row (logged as `(rows, width)`).
    pub fn array(&mut self, name: &str, width: usize) -> Channel {
        self.entries.push((name.to_string(), width, false));
        Channel(self.entries.len() - 1)
    }

    /// Declares a scalar per row (logged as `(rows,)`).
    pub fn scalar(&mut self, name: &str) -> Channel {
        self.entries.push((name.to_string(), 1, true));
        Channel(self.entries.len() - 1)
    }

    /// Whether an array called `name` is declared.
    pub fn has(&self, name: &str) -> bool {
        self.entries.iter().any(|(n, _, _)| n == name)
    }

    /// The total number of values per row.
    pub fn row_width(&self) -> usize {
        self.entries.iter().map(|(_, w, _)| w).sum()
    }

    /// An empty log of these arrays with room for `rows` rows.
    ///
    /// # Errors
    ///
    /// [`crate::SimError::BadOption`] when two blocks declared the same name.
    pub fn build(&self, rows: usize) -> Result<RunLog, crate::SimError> {
        for (i, (name, _, _)) in self.entries.iter().enumerate() {
            if self.entries[..i].iter().any(|(n, _, _)| n == name) {
                return Err(crate::SimError::BadOption { name: "log layout".into(), value: format!("two arrays called '{name}'"), allowed: "one array per name".into() });
            }
        }
        let layout: Vec<(&str, usize, bool)> = self.entries.iter().map(|(n, w, s)| (n.as_str(), *w, *s)).collect();
        RunLog::try_with_layout(&layout, rows)
    }

    /// The names and widths of the declared arrays, in order.
    pub fn entries(&self) -> Vec<(String, usize, bool)> {
        self.entries.clone()
    }
}

/// The named arrays of a run, all with the same number of rows.
#[derive(Clone, Default, PartialEq, Serialize)]
pub struct RunLog {
    /// The arrays, `t` first.
    pub series: Vec<Series>,
}

impl std::fmt::Debug for RunLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(&self.series).finish()
    }
}

impl RunLog {
    /// An empty log with the given `(name, width, scalar)` arrays, room for `rows` rows.
    pub fn with_layout(layout: &[(&str, usize, bool)], rows: usize) -> Self {
        RunLog {
            series: layout
                .iter()
                .map(|(name, width, scalar)| Series { name: name.to_string(), width: *width, scalar: *scalar, data: Vec::with_capacity(rows * width) })
                .collect(),
        }
    }

    /// As [`RunLog::with_layout`], but an allocation that fails is an error instead of an abort.
    ///
    /// # Errors
    ///
    /// [`crate::SimError::OutOfMemory`] with the bytes asked for.
    pub fn try_with_layout(layout: &[(&str, usize, bool)], rows: usize) -> Result<Self, crate::SimError> {
        let mut series = Vec::with_capacity(layout.len());
        for (name, width, scalar) in layout {
            let mut data: Vec<f64> = Vec::new();
            let count = rows.checked_mul(*width).ok_or_else(|| crate::SimError::OutOfMemory { bytes: u64::MAX, what: format!("the log's '{name}'") })?;
            data.try_reserve_exact(count).map_err(|_| crate::SimError::OutOfMemory { bytes: (count as u64).saturating_mul(8), what: format!("the log's '{name}'") })?;
            series.push(Series { name: name.to_string(), width: *width, scalar: *scalar, data });
        }
        Ok(RunLog { series })
    }

    /// A log of the same arrays with nothing in them, each with the capacity this one's has.
    pub fn empty_like(&self) -> Self {
        RunLog { series: self.series.iter().map(|s| Series { name: s.name.clone(), width: s.width, scalar: s.scalar, data: Vec::with_capacity(s.data.capacity()) }).collect() }
    }

    /// The rows there is room for without a reallocation (those of its first array).
    pub fn rows_capacity(&self) -> usize {
        self.series.first().map_or(0, |s| s.data.capacity() / s.width.max(1))
    }

    /// Forgets every row, keeping the arrays and their capacity.
    pub fn clear(&mut self) {
        self.series.iter_mut().for_each(|s| s.data.clear());
    }

    /// Number of rows logged.
    pub fn len(&self) -> usize {
        self.series.first().map_or(0, |s| s.rows())
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The array called `name`.
    pub fn get(&self, name: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.name == name)
    }

    /// The names of the arrays, in order.
    pub fn names(&self) -> Vec<&str> {
        self.series.iter().map(|s| s.name.as_str()).collect()
    }

    /// The time array (empty if there is none).
    pub fn t(&self) -> &[f64] {
        self.get("t").map_or(&[], |s| &s.data)
    }

    /// Appends `values` to array number `index` (no allocation while within the capacity given
    /// at construction).
    #[inline]
    pub fn push(&mut self, index: usize, values: &[f64]) {
        self.series[index].data.extend_from_slice(values);
    }

    /// Appends one value to array number `index`.
    #[inline]
    pub fn push_value(&mut self, index: usize, value: f64) {
        self.series[index].data.push(value);
    }

    /// Appends `values` to the array of `channel`. Rows of 1 to 4 values (most of a log's
    /// arrays) are copied as fixed-size arrays, inline, instead of by a call to `memcpy`.
    #[inline(always)]
    pub fn put(&mut self, channel: Channel, values: &[f64]) {
        let data = &mut self.series[channel.0].data;
        match *values {
            [a] => data.push(a),
            [a, b] => data.extend_from_slice(&[a, b]),
            [a, b, c] => data.extend_from_slice(&[a, b, c]),
            [a, b, c, d] => data.extend_from_slice(&[a, b, c, d]),
            _ => data.extend_from_slice(values),
        }
    }

    /// Appends one value to the array of `channel`.
    #[inline(always)]
    pub fn put_value(&mut self, channel: Channel, value: f64) {
        self.series[channel.0].data.push(value);
    }

    /// Appends one value per row to the array of `channel` (a scalar or width-1 array).
    #[inline]
    pub fn put_column(&mut self, channel: Channel, values: impl Iterator<Item = f64>) {
        self.series[channel.0].data.extend(values);
    }

    /// The values of the array of `channel`, row after row (for the lane code's blocks of rows).
    #[inline]
    pub(crate) fn column_mut(&mut self, channel: Channel) -> &mut Vec<f64> {
        &mut self.series[channel.0].data
    }

    /// Makes room for `additional` more values in the array of `channel`.
    pub fn reserve(&mut self, channel: Channel, additional: usize) {
        self.series[channel.0].data.reserve(additional);
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum RunStatus {
    /// It reached its final time.
    Completed,
    /// It stopped early at `t`, for `reason` (the error it returned says more).
    Stopped {
        /// Time (s).
        t: f64,
        /// Why.
        reason: String,
    },
}

/// The base-parameter set of a run's controller model, as [`BaseParameters`] (the map row by
/// row): how its parameters (`theta_hat`, `theta_true`) are made from the arm's standard ones.
///
/// The columns, map and names are the arm's, the same for every run of one robot, and shared
/// between the runs made on one thread (`Arc`s, see [`RunBaseParameters::from`]); `values` is
/// the run's own.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunBaseParameters {
    /// Indices of the standard parameters kept as base columns, ascending.
    pub independent: Arc<Vec<usize>>,
    /// The `r x p` map, `r` rows of `p`: `theta_b = map theta`.
    pub map: Arc<Vec<Vec<f64>>>,
    /// The controller model's base parameters, `map theta_model` (the default `theta_hat(0)`).
    pub values: Vec<f64>,
    /// Each base parameter as a combination of standard parameter names.
    pub names: Arc<Vec<String>>,
}

/// A base-parameter set as made into a [`RunBaseParameters`]: the set's own columns, map and
/// names (the `Arc`s it came with) and the map row by row.
struct SharedSet {
    independent: Arc<Vec<usize>>,
    map: Arc<nalgebra::DMatrix<f64>>,
    names: Arc<Vec<String>>,
    rows: Arc<Vec<Vec<f64>>>,
}

thread_local! {
    /// The last base-parameter set made into a [`RunBaseParameters`] on this thread: a batch's
    /// runs of one robot share it instead of each making its own (for the Panda 43 rows of 70
    /// values and 43 names a run: in a batch of 2,000 short Panda runs from Python, making
    /// them and the fresh memory they took were about a fifteenth of the batch).
    static LAST_SET: RefCell<Option<SharedSet>> = const { RefCell::new(None) };
}

/// Whether `set` is `b`'s columns, map and names: the same `Arc`s (runs of one robot), or the
/// same contents, the map bit for bit.
fn same_set(set: &SharedSet, b: &BaseParameters) -> bool {
    if Arc::ptr_eq(&set.map, &b.map) && Arc::ptr_eq(&set.independent, &b.independent) && Arc::ptr_eq(&set.names, &b.names) {
        return true;
    }
    *set.independent == *b.independent
        && *set.names == *b.names
        && set.map.shape() == b.map.shape()
        && set.map.iter().zip(b.map.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

impl From<&BaseParameters> for RunBaseParameters {
    /// The run's copy of `b`: its columns, map and names those of the last set made on this
    /// thread where they are the same (bit for bit), else made and kept for the next run.
    fn from(b: &BaseParameters) -> Self {
        let (independent, map, names) = LAST_SET.with(|last| {
            let mut last = last.borrow_mut();
            match last.as_ref() {
                Some(set) if same_set(set, b) => (set.independent.clone(), set.rows.clone(), set.names.clone()),
                _ => {
                    let rows: Arc<Vec<Vec<f64>>> = Arc::new((0..b.map.nrows()).map(|i| b.map.row(i).iter().copied().collect()).collect());
                    *last = Some(SharedSet { independent: b.independent.clone(), map: b.map.clone(), names: b.names.clone(), rows: rows.clone() });
                    (b.independent.clone(), rows, b.names.clone())
                }
            }
        });
        RunBaseParameters { independent, map, values: b.values.clone(), names }
    }
}

/// Facts about a run besides its arrays.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunInfo {
    /// The scenario's name (empty when built from Rust).
    pub name: String,
    /// The plant's name ([`crate::Plant::name`]: `"arm"` for adaptarm's own, `"mujoco/rk4"`, ...).
    pub plant: String,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Parameter names of the controller's parameterisation (shared between the runs of one
    /// robot's base parameters, see [`adaptarm_dynamics::Dynamics::shared_parameter_names`]).
    pub parameter_names: Arc<Vec<String>>,
    /// The base-parameter set the controller's model is parameterised by (`None` for a model in
    /// standard parameters): the same set, names and map as `base_parameters` of the arm.
    pub base_parameters: Option<RunBaseParameters>,
    /// For a controller in standard parameters of a URDF arm: the arm's base-parameter set (its
    /// `map` takes standard parameters to the identifiable combinations), through which the
    /// metrics give the parameter error in base parameters. `None` when `base_parameters` is set
    /// (the estimate is in base parameters already) or for a closed-form arm.
    pub identifiable: Option<RunBaseParameters>,
    /// True parameters at the start, in the controller's parameterisation, where known.
    pub theta_true: Option<Vec<f64>>,
    /// True parameters at the end (after a payload change), where known.
    pub theta_true_final: Option<Vec<f64>>,
    /// `"continuous"` or `"sampled"`.
    pub mode: String,
    /// Control period (sampled) or integration step (continuous) (s).
    pub period: f64,
    /// Plant sub-steps per period.
    pub substeps: usize,
    /// `"rk4"` or `"dop853"`.
    pub integrator: String,
    /// The controller's, the law's and the velocity source's names.
    pub controller: String,
    /// The adaptation law (`"none"` for fixed estimates).
    pub adaptation: String,
    /// The velocity source.
    pub velocity_source: String,
    /// The seed of the run's randomness.
    pub seed: u64,
    /// How it ended.
    pub status: RunStatus,
    /// Control steps taken (samples in sampled mode, periods in continuous mode).
    pub control_steps: u64,
    /// Plant integration steps taken (RK4 steps or accepted adaptive steps).
    pub plant_steps: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
    /// The SIMD lanes the run was stepped in: 1 when it ran alone (the scalar engine), else the
    /// width of the lane group of its batch (4 with AVX2, 8 with AVX-512) whose runs were
    /// stepped together ([`crate::lanes`]); its arrays are the same either way.
    pub lanes: usize,
    /// Where the whole log went when it was streamed to a file (`output.stream`): the log here
    /// then keeps only every `keep_every`-th row.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub streamed: Option<StreamedLog>,
    /// The shape of one row of the arrays whose rows are not flat vectors, by name: a
    /// cooperative run's `contact_wrench`, `internal_wrench`, `wrench_desired`,
    /// `internal_wrench_desired` and `reference_mismatch` are `(arms, 3 or 6)`. The log keeps
    /// every row flat (`width` = the product); a saved file and Python's arrays have the shape
    /// `(N, arms, 3 or 6)`.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub array_shapes: std::collections::BTreeMap<String, Vec<usize>>,
}

/// A log streamed to a file while the run went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StreamedLog {
    /// The `.npz` with every logged row.
    pub file: String,
    /// The rows in it.
    pub rows: u64,
    /// The run in memory keeps every `keep_every`-th of them (and the last).
    pub keep_every: u64,
}

/// A run: its arrays, facts, and (when computed) metrics and passivity certificate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// Facts about the run.
    pub info: RunInfo,
    /// The named arrays.
    pub log: RunLog,
    /// Tracking metrics, when computed.
    pub metrics: Option<crate::metrics::Metrics>,
    /// The metrics of a cooperative run (several arms carrying an object), when computed; such
    /// a run has no single-arm `metrics`, and its saved file and Python's `run.metrics` carry
    /// these in their place.
    pub cooperative_metrics: Option<crate::metrics::CooperativeMetrics>,
    /// The passivity and Lyapunov certificate, when computed.
    pub certificate: Option<crate::passivity::Certificate>,
}

#[cfg(test)]
mod run_base_parameters_tests {
    use super::*;
    use nalgebra::DMatrix;

    fn set(x: f64, values: [f64; 2]) -> BaseParameters {
        BaseParameters { independent: Arc::new(vec![0, 2]), map: Arc::new(DMatrix::from_row_slice(2, 3, &[1.0, 0.0, x, 0.0, 0.0, 1.0])), values: values.to_vec(), names: Arc::new(vec!["a + x c".into(), "c".into()]) }
    }

    #[test]
    fn runs_of_one_set_share_its_map_and_names_and_keep_their_own_values() {
        let first = RunBaseParameters::from(&set(0.5, [1.0, 2.0]));
        let second = RunBaseParameters::from(&set(0.5, [3.0, 4.0]));
        assert!(Arc::ptr_eq(&first.map, &second.map) && Arc::ptr_eq(&first.names, &second.names) && Arc::ptr_eq(&first.independent, &second.independent));
        assert_eq!((first.values.as_slice(), second.values.as_slice()), ([1.0, 2.0].as_slice(), [3.0, 4.0].as_slice()));
        assert_eq!(*second.map, vec![vec![1.0, 0.0, 0.5], vec![0.0, 0.0, 1.0]]);
        // another map is its own set, a zero of the other sign too (bit for bit)
        let other = RunBaseParameters::from(&set(-0.5, [1.0, 2.0]));
        assert!(!Arc::ptr_eq(&first.map, &other.map));
        assert_eq!(other.map[0][2], -0.5);
        let zero = RunBaseParameters::from(&set(0.0, [1.0, 2.0]));
        let minus_zero = RunBaseParameters::from(&set(-0.0, [1.0, 2.0]));
        assert!(zero.map[0][2].is_sign_positive() && minus_zero.map[0][2].is_sign_negative());
        // as JSON, a shared set is written out in full
        let json = serde_json::to_value(&second).unwrap();
        assert_eq!(json["map"][0][2], 0.5);
        assert_eq!(json["names"][1], "c");
        assert_eq!(json["values"][0], 3.0);
    }
}
