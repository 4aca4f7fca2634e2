//! Validation of user-given gains, bounds and arrays, each failure naming the option, the value and
//! what is allowed (one clear message per mistake).

use crate::error::ControlError;

/// What a check requires of every entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Sign {
    /// `> 0`.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// Any finite value.
    Finite,
}

impl Sign {
    fn allowed(self) -> &'static str {
        match self {
            Sign::Positive => "a finite value > 0",
            Sign::NonNegative => "a finite value >= 0",
            Sign::Finite => "a finite value",
        }
    }

    fn holds(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                Sign::Positive => x > 0.0,
                Sign::NonNegative => x >= 0.0,
                Sign::Finite => true,
            }
    }
}

/// A scalar option: finite and of the required sign.
pub(crate) fn scalar(name: &str, x: f64, sign: Sign) -> Result<f64, ControlError> {
    if sign.holds(x) {
        Ok(x)
    } else {
        Err(ControlError::BadOption { name: name.to_string(), value: format!("{x}"), allowed: sign.allowed().to_string() })
    }
}

/// A per-joint (or per-parameter) vector option: length `n` when given, every entry of the
/// required sign; the first offending entry is named `name[i]`.
pub(crate) fn vector(name: &str, x: &[f64], n: Option<usize>, sign: Sign) -> Result<Vec<f64>, ControlError> {
    if let Some(n) = n {
        length(name, x.len(), n)?;
    }
    if x.is_empty() {
        return Err(ControlError::Shape { argument: name.to_string(), expected: "(n,) with n >= 1".into(), actual: "(0,)".into() });
    }
    // (the entry's name is formatted only for the one that fails: a gain vector of the base
    // parameters has dozens of entries, checked for every run of a batch)
    if let Some((i, &xi)) = x.iter().enumerate().find(|(_, xi)| !sign.holds(**xi)) {
        scalar(&format!("{name}[{i}]"), xi, sign)?;
    }
    Ok(x.to_vec())
}

/// A length check: `actual == expected`.
pub(crate) fn length(name: &str, actual: usize, expected: usize) -> Result<(), ControlError> {
    if actual == expected {
        Ok(())
    } else {
        Err(ControlError::Shape { argument: name.to_string(), expected: format!("({expected},)"), actual: format!("({actual},)") })
    }
}

/// `x^T y`.
#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// Euclidean norm.
#[inline]
pub(crate) fn norm(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

/// `out = Phi^T v` (`phi` is n x p, `v` n long, `out` p long).
#[inline]
pub(crate) fn phi_transpose_times(phi: &nalgebra::DMatrix<f64>, v: &[f64], out: &mut [f64]) {
    for (j, o) in out.iter_mut().enumerate() {
        *o = dot(phi.column(j).as_slice(), v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vector_names_its_first_bad_entry_and_passes_a_good_one() {
        assert_eq!(vector("gamma", &[1.0, 2.0, 3.0], Some(3), Sign::Positive).unwrap(), vec![1.0, 2.0, 3.0]);
        match vector("gamma", &[1.0, 0.0, -1.0], None, Sign::Positive) {
            Err(ControlError::BadOption { name, value, allowed }) => {
                assert_eq!((name.as_str(), value.as_str(), allowed.as_str()), ("gamma[1]", "0", "a finite value > 0"));
            }
            other => panic!("expected the bad entry named, got {other:?}"),
        }
        match vector("kd", &[1.0, f64::NAN], None, Sign::NonNegative) {
            Err(ControlError::BadOption { name, .. }) => assert_eq!(name, "kd[1]"),
            other => panic!("expected the NaN entry named, got {other:?}"),
        }
        assert!(matches!(vector("kd", &[1.0], Some(2), Sign::Finite), Err(ControlError::Shape { .. })));
    }
}
