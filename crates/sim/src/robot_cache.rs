//! URDF robots and their base-parameter sets, kept across the runs of a process.
//!
//! Building a URDF scenario parses the file (about 0.9 ms for the Panda) and, for the base
//! parameterisation, computes the base parameters by a pivoted QR of a stacked regressor (about
//! 1.3 ms): more than a 2-s run's first quarter. A sweep or a batch builds the same robot again
//! and again, so both are kept here, keyed by exactly what they are computed from:
//!
//! * a parsed model by the URDF's text (read from the file every time, so an edited file is
//!   parsed again) and the inertia check it was loaded with;
//! * a base-parameter set by the text, the inertia check, the locked joints with their positions
//!   and the gravity vector (the regressor's columns depend on the kinematics alone, not on the inertial
//!   parameters, so the plant and a model with scaled parameters share one set; its `values` are
//!   projected from each model's own parameters).
//!
//! A reused entry is a clone of what a fresh computation gives, so runs are bit for bit the same
//! either way. Each cache keeps the last [`CAPACITY`] entries.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::{Arc, Mutex};

use adaptarm_dynamics::base_parameters::{base_parameters, BaseParameters, DEFAULT_TOL};
use adaptarm_dynamics::urdf::{model_from_urdf_text, read_urdf_file};
use adaptarm_dynamics::{Dynamics, DynamicsError, InertiaCheck, Model};

/// Entries kept per cache.
pub const CAPACITY: usize = 8;

/// What a base-parameter set of a URDF robot is computed from.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseKey {
    /// The URDF's text (shared by the clones of a batch's plant arms).
    pub urdf: Arc<str>,
    /// How its inertias were checked.
    pub inertia_check: InertiaCheck,
    /// The locked joints and their positions.
    pub locked: Vec<(String, f64)>,
    /// The gravity vector.
    pub gravity: [f64; 3],
}

static MODELS: Mutex<VecDeque<((String, InertiaCheck), Model)>> = Mutex::new(VecDeque::new());
static BASES: Mutex<VecDeque<(BaseKey, BaseParameters)>> = Mutex::new(VecDeque::new());

fn lookup<K: PartialEq, V: Clone>(cache: &Mutex<VecDeque<(K, V)>>, key: &K) -> Option<V> {
    // a poisoned lock only means another thread panicked while holding it; the entries are whole
    let cache = cache.lock().unwrap_or_else(|p| p.into_inner());
    cache.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
}

fn insert<K: PartialEq, V>(cache: &Mutex<VecDeque<(K, V)>>, key: K, value: V) {
    let mut cache = cache.lock().unwrap_or_else(|p| p.into_inner());
    if cache.iter().any(|(k, _)| *k == key) {
        return;
    }
    if cache.len() == CAPACITY {
        cache.pop_front();
    }
    cache.push_back((key, value));
}

/// The model of the URDF file at `path`, its inertias checked as `check` says, and the file's
/// text: as [`adaptarm_dynamics::urdf::model_from_urdf_text`], parsed only when this text was not
/// parsed with this check before.
///
/// # Errors
///
/// As [`adaptarm_dynamics::urdf::model_from_urdf_file`].
pub fn urdf_model(path: &Path, check: InertiaCheck) -> Result<(Model, String), DynamicsError> {
    let key = (read_urdf_file(path)?, check);
    if let Some(model) = lookup(&MODELS, &key) {
        return Ok((model, key.0));
    }
    let model = model_from_urdf_text(&key.0, path, check)?;
    insert(&MODELS, key.clone(), model.clone());
    Ok((model, key.0))
}

/// The base-parameter set of `arm`, a robot built as `key` says, with its values projected from
/// `arm`'s parameters: as `base_parameters(arm, DEFAULT_TOL)` (what
/// [`adaptarm_dynamics::base_parameters::BaseParameterArm::new`] computes), computed only when
/// no robot built the same way was reduced before.
///
/// # Errors
///
/// As [`base_parameters`].
pub fn base_set(arm: &dyn Dynamics, key: BaseKey) -> Result<BaseParameters, DynamicsError> {
    let mut base = match lookup(&BASES, &key) {
        Some(base) => base,
        None => {
            let base = base_parameters(arm, DEFAULT_TOL)?;
            insert(&BASES, key, base.clone());
            base
        }
    };
    base.values = base.project(&arm.parameters())?;
    Ok(base)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_caches_keep_the_last_entries_and_no_duplicates() {
        let cache: Mutex<VecDeque<(u32, u32)>> = Mutex::new(VecDeque::new());
        for k in 0..(CAPACITY as u32 + 3) {
            insert(&cache, k, 10 * k);
            insert(&cache, k, 0);
        }
        assert_eq!(cache.lock().unwrap().len(), CAPACITY);
        // the oldest three went, the rest kept their first value
        assert_eq!(lookup(&cache, &2), None);
        assert_eq!(lookup(&cache, &3), Some(30));
        assert_eq!(lookup(&cache, &(CAPACITY as u32 + 2)), Some(10 * (CAPACITY as u32 + 2)));
    }
}
