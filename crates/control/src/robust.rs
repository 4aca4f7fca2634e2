//! Robust modifications of an adaptation law's update: fixed sigma, switching sigma,
//! e-modification (leakage), projection onto parameter bounds, and a dead zone.
//!
//! A [`Robust`] is an option of every law of this crate ([`crate::Gradient::with_robust`],
//! [`crate::ProportionalIntegral::with_robust`], [`crate::Composite::with_robust`]); a user's own
//! law applies it by calling [`Robust::modify`] on its nominal update and [`Robust::clamp`] on its
//! estimate.
//!
//! # Block
//!
//! * Inputs: the law's integral estimate `theta_i` (`theta^` itself for the gradient and
//!   composite laws, the integral part for the proportional + integral law), its nominal update
//!   `theta_i'`, the passivity output `v`, and the law's gain `Gamma` (`K_I` for the PI law, the
//!   current `P` for the composite law).
//! * Output: the modified update `theta_i'` (and, with projection, the clamped estimate).
//! * State: none of its own.
//! * At `t = 0`: nothing; the modifications act on every evaluation of the update.
//!
//! # Math
//!
//! In the order applied, with `d = theta_i - theta_0` (`theta_0 = 0` unless
//! [`Robust::with_leakage_center`] sets it):
//!
//! ```text
//! dead zone:        theta_i' = 0                         while ||v|| < d0        (the law freezes)
//! fixed sigma:      theta_i' += -sigma Gamma d
//! switching sigma:  theta_i' += -sigma(|d|) Gamma d,
//!                   sigma(x) = 0 (x < M0),  sigma0 (x/M0 - 1) (M0 <= x <= 2 M0),  sigma0 (x > 2 M0)
//! e-modification:   theta_i' += -nu ||v|| Gamma d
//! projection:       theta_i,j' = 0  if (theta_i,j >= hi_j and theta_i,j' > 0)
//!                                   or (theta_i,j <= lo_j and theta_i,j' < 0)
//!                   and the estimate the law outputs is clamped into [lo, hi]
//! ```
//!
//! At most one leakage (fixed sigma, switching sigma or e-modification) per law. Leakage makes
//! `theta_i' = -Gamma (g + c d)` with `c > 0`, so under a bounded driving term `g = Phi^T v` the
//! estimate stays bounded (`|d| -> |g| / c` for a constant `g`), where the plain law drifts.
//! The switching sigma keeps the ideal (disturbance-free) properties while `|d| < M0` and is
//! continuous in `d`. Projection zeroes components of the update, which keeps the Lyapunov
//! argument for a diagonal `Gamma`; with a full `Gamma` it keeps the bounds but not that argument.
//! With a numerical integrator the state can step slightly past a bound in one step; the output
//! clamp keeps the estimate the controller uses inside `[lo, hi]` regardless.
//!
//! # References
//!
//! Ioannou & Kokotovic 1983 (fixed sigma); Ioannou & Tsakalis 1986 and Zribi & Ahmad 1991,
//! Theorem 2 (switching sigma); Narendra & Annaswamy 1987 (e-modification); Ioannou & Sun 1996,
//! ch. 8 (projection, dead zone).

use crate::checks::{self, norm, Sign};
use crate::error::ControlError;

/// The leakage term `-c Gamma (theta_i - theta_0)` and how `c` is chosen.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Leakage {
    /// No leakage.
    #[default]
    None,
    /// `c = sigma`.
    Sigma {
        /// `sigma > 0`.
        sigma: f64,
    },
    /// `c = sigma(|theta_i - theta_0|)`, 0 below `m0`, `sigma0 (x/m0 - 1)` up to `2 m0`, `sigma0` beyond.
    SwitchingSigma {
        /// `sigma0 > 0`.
        sigma0: f64,
        /// `M0 > 0`, the size of estimate below which there is no leakage.
        m0: f64,
    },
    /// `c = nu ||v||`.
    EModification {
        /// `nu > 0`.
        nu: f64,
    },
}

/// A set of robust modifications for one law (none by default).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Robust {
    leakage: Leakage,
    center: Option<Vec<f64>>,
    bounds: Option<(Vec<f64>, Vec<f64>)>,
    dead_zone: Option<f64>,
}

impl Robust {
    /// No modification.
    pub fn new() -> Self {
        Robust::default()
    }

    /// Whether no modification is set (the law's update is left as it is).
    pub fn is_none(&self) -> bool {
        self.leakage == Leakage::None && self.bounds.is_none() && self.dead_zone.is_none()
    }

    fn set_leakage(mut self, leakage: Leakage) -> Result<Self, ControlError> {
        if self.leakage != Leakage::None {
            return Err(ControlError::BadOption {
                name: "leakage".into(),
                value: format!("{:?} after {:?}", leakage, self.leakage),
                allowed: "one of fixed sigma, switching sigma, e-modification".into(),
            });
        }
        self.leakage = leakage;
        Ok(self)
    }

    /// Adds fixed-sigma leakage `-sigma Gamma (theta_i - theta_0)`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `sigma` unless finite and `> 0`, or naming `leakage` if
    /// a leakage is already set.
    pub fn with_sigma(self, sigma: f64) -> Result<Self, ControlError> {
        let sigma = checks::scalar("sigma", sigma, Sign::Positive)?;
        self.set_leakage(Leakage::Sigma { sigma })
    }

    /// Adds switching-sigma leakage (Zribi & Ahmad 1991, Theorem 2).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `sigma0` or `m0` unless finite and `> 0`, or `leakage`
    /// if a leakage is already set.
    pub fn with_switching_sigma(self, sigma0: f64, m0: f64) -> Result<Self, ControlError> {
        let sigma0 = checks::scalar("sigma0", sigma0, Sign::Positive)?;
        let m0 = checks::scalar("m0", m0, Sign::Positive)?;
        self.set_leakage(Leakage::SwitchingSigma { sigma0, m0 })
    }

    /// Adds e-modification `-nu ||v|| Gamma (theta_i - theta_0)` (Narendra & Annaswamy 1987).
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `nu` unless finite and `> 0`, or `leakage` if a leakage
    /// is already set.
    pub fn with_e_modification(self, nu: f64) -> Result<Self, ControlError> {
        let nu = checks::scalar("nu", nu, Sign::Positive)?;
        self.set_leakage(Leakage::EModification { nu })
    }

    /// Leaks toward `theta_0` (a prior estimate) instead of zero.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `theta_0[j]` for a non-finite entry.
    pub fn with_leakage_center(mut self, theta_0: &[f64]) -> Result<Self, ControlError> {
        self.center = Some(checks::vector("theta_0", theta_0, None, Sign::Finite)?);
        Ok(self)
    }

    /// Adds projection onto the box `lo <= theta_i <= hi` (entries may be infinite).
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] if `lo` and `hi` differ in length or are empty;
    /// [`ControlError::BadOption`] naming `lo[j]` for a NaN or `lo[j] >= hi[j]`.
    pub fn with_projection(mut self, lo: &[f64], hi: &[f64]) -> Result<Self, ControlError> {
        checks::length("hi", hi.len(), lo.len())?;
        if lo.is_empty() {
            return Err(ControlError::Shape { argument: "lo".into(), expected: "(p,) with p >= 1".into(), actual: "(0,)".into() });
        }
        for j in 0..lo.len() {
            if lo[j].is_nan() || hi[j].is_nan() || lo[j] >= hi[j] {
                return Err(ControlError::BadOption {
                    name: format!("lo[{j}]"),
                    value: format!("{} (hi[{j}] = {})", lo[j], hi[j]),
                    allowed: format!("lo[{j}] < hi[{j}]"),
                });
            }
        }
        self.bounds = Some((lo.to_vec(), hi.to_vec()));
        Ok(self)
    }

    /// Adds a dead zone: no adaptation while `||v|| < d0`.
    ///
    /// # Errors
    ///
    /// [`ControlError::BadOption`] naming `d0` unless finite and `> 0`.
    pub fn with_dead_zone(mut self, d0: f64) -> Result<Self, ControlError> {
        self.dead_zone = Some(checks::scalar("d0", d0, Sign::Positive)?);
        Ok(self)
    }

    /// The leakage in use.
    pub fn leakage(&self) -> &Leakage {
        &self.leakage
    }

    /// The projection box, if any.
    pub fn bounds(&self) -> Option<(&[f64], &[f64])> {
        self.bounds.as_ref().map(|(lo, hi)| (lo.as_slice(), hi.as_slice()))
    }

    /// Whether any modification is set.
    pub fn is_active(&self) -> bool {
        self.leakage != Leakage::None || self.bounds.is_some() || self.dead_zone.is_some()
    }

    /// Checks the sizes against a law with `p` parameters.
    ///
    /// # Errors
    ///
    /// [`ControlError::Shape`] naming `theta_0` or `lo` if not `p` long.
    pub fn check(&self, p: usize) -> Result<(), ControlError> {
        if let Some(c) = &self.center {
            checks::length("theta_0", c.len(), p)?;
        }
        if let Some((lo, _)) = &self.bounds {
            checks::length("lo", lo.len(), p)?;
        }
        Ok(())
    }

    /// Whether the dead zone holds adaptation at this `v`.
    #[inline]
    pub fn in_dead_zone(&self, v: &[f64]) -> bool {
        matches!(self.dead_zone, Some(d0) if norm(v) < d0)
    }

    /// The leakage coefficient `c` at estimate `theta_i` and output `v`.
    ///
    /// # Math
    ///
    /// `c = sigma`, `sigma(|theta_i - theta_0|)` or `nu ||v||`, see the module documentation.
    pub fn leakage_coefficient(&self, theta_i: &[f64], v: &[f64]) -> f64 {
        match self.leakage {
            Leakage::None => 0.0,
            Leakage::Sigma { sigma } => sigma,
            Leakage::SwitchingSigma { sigma0, m0 } => {
                let x = self.distance(theta_i);
                if x < m0 {
                    0.0
                } else if x <= 2.0 * m0 {
                    sigma0 * (x / m0 - 1.0)
                } else {
                    sigma0
                }
            }
            Leakage::EModification { nu } => nu * norm(v),
        }
    }

    /// `|theta_i - theta_0|`.
    fn distance(&self, theta_i: &[f64]) -> f64 {
        match &self.center {
            Some(c) => theta_i.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt(),
            None => norm(theta_i),
        }
    }

    /// Modifies a law's nominal update `dx` (`p` long) of its integral estimate `theta_i`:
    /// dead zone, then leakage `-c Gamma (theta_i - theta_0)`, then projection. Returns `false`
    /// when the dead zone holds adaptation (then `dx` is zero and a law should also freeze any
    /// other adaptation state, such as the composite law's `P`).
    ///
    /// `gain(d, out)` writes `Gamma d` into `out`; `direction` and `gained` are `p`-long scratch.
    #[inline]
    pub fn modify<G: FnMut(&[f64], &mut [f64])>(
        &self,
        theta_i: &[f64],
        v: &[f64],
        mut gain: G,
        direction: &mut [f64],
        gained: &mut [f64],
        dx: &mut [f64],
    ) -> bool {
        // dead zone: theta_i' = 0 while ||v|| < d0
        if self.in_dead_zone(v) {
            dx.fill(0.0);
            return false;
        }
        // leakage: theta_i' += -c Gamma (theta_i - theta_0)
        let c = self.leakage_coefficient(theta_i, v);
        if c != 0.0 {
            for (j, d) in direction.iter_mut().enumerate() {
                *d = theta_i[j] - self.center.as_ref().map_or(0.0, |c| c[j]);
            }
            gain(direction, gained);
            for (dxj, gj) in dx.iter_mut().zip(gained.iter()) {
                *dxj -= c * gj;
            }
        }
        // projection: no component pushes further out of [lo, hi]
        if let Some((lo, hi)) = &self.bounds {
            for j in 0..dx.len() {
                if (theta_i[j] >= hi[j] && dx[j] > 0.0) || (theta_i[j] <= lo[j] && dx[j] < 0.0) {
                    dx[j] = 0.0;
                }
            }
        }
        true
    }

    /// Component `j` of `x` clamped into the projection box (unchanged without projection).
    #[inline]
    pub fn clamp_component(&self, j: usize, x: f64) -> f64 {
        match &self.bounds {
            Some((lo, hi)) => x.max(lo[j]).min(hi[j]),
            None => x,
        }
    }

    /// Clamps `theta` into the projection box in place (unchanged without projection).
    #[inline]
    pub fn clamp(&self, theta: &mut [f64]) {
        if self.bounds.is_some() {
            for j in 0..theta.len() {
                theta[j] = self.clamp_component(j, theta[j]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switching_sigma_is_continuous_and_piecewise() {
        let r = Robust::new().with_switching_sigma(0.5, 2.0).unwrap();
        let v = [0.0];
        assert_eq!(r.leakage_coefficient(&[1.9], &v), 0.0);
        assert_eq!(r.leakage_coefficient(&[2.0], &v), 0.0);
        assert!((r.leakage_coefficient(&[3.0], &v) - 0.25).abs() < 1e-15);
        assert!((r.leakage_coefficient(&[4.0], &v) - 0.5).abs() < 1e-15);
        assert_eq!(r.leakage_coefficient(&[40.0], &v), 0.5);
        // |theta| is the Euclidean norm: (3, 4) has norm 5 > 2 M0
        assert_eq!(r.leakage_coefficient(&[3.0, 4.0], &[0.0, 0.0]), 0.5);
    }

    #[test]
    fn e_modification_scales_with_v() {
        let r = Robust::new().with_e_modification(0.1).unwrap();
        assert!((r.leakage_coefficient(&[1.0], &[3.0, 4.0]) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn documented_errors() {
        assert!(matches!(Robust::new().with_sigma(0.0), Err(ControlError::BadOption { ref name, .. }) if name == "sigma"));
        assert!(matches!(Robust::new().with_sigma(f64::NAN), Err(ControlError::BadOption { ref name, .. }) if name == "sigma"));
        assert!(matches!(Robust::new().with_switching_sigma(-1.0, 1.0), Err(ControlError::BadOption { ref name, .. }) if name == "sigma0"));
        assert!(matches!(Robust::new().with_switching_sigma(1.0, 0.0), Err(ControlError::BadOption { ref name, .. }) if name == "m0"));
        assert!(matches!(Robust::new().with_e_modification(-0.1), Err(ControlError::BadOption { ref name, .. }) if name == "nu"));
        assert!(matches!(Robust::new().with_dead_zone(0.0), Err(ControlError::BadOption { ref name, .. }) if name == "d0"));
        let two = Robust::new().with_sigma(0.1).unwrap().with_e_modification(0.1);
        assert!(matches!(two, Err(ControlError::BadOption { ref name, .. }) if name == "leakage"));
        assert!(matches!(Robust::new().with_projection(&[0.0, 1.0], &[1.0]), Err(ControlError::Shape { .. })));
        assert!(matches!(Robust::new().with_projection(&[], &[]), Err(ControlError::Shape { .. })));
        assert!(matches!(Robust::new().with_projection(&[0.0, 1.0], &[1.0, 1.0]), Err(ControlError::BadOption { ref name, .. }) if name == "lo[1]"));
        assert!(matches!(Robust::new().with_projection(&[f64::NAN], &[1.0]), Err(ControlError::BadOption { ref name, .. }) if name == "lo[0]"));
        assert!(matches!(Robust::new().with_leakage_center(&[f64::INFINITY]), Err(ControlError::BadOption { ref name, .. }) if name == "theta_0[0]"));
        let r = Robust::new().with_projection(&[0.0; 3], &[1.0; 3]).unwrap();
        assert!(matches!(r.check(2), Err(ControlError::Shape { ref argument, .. }) if argument == "lo"));
        let r = Robust::new().with_leakage_center(&[0.0; 3]).unwrap();
        assert!(matches!(r.check(4), Err(ControlError::Shape { ref argument, .. }) if argument == "theta_0"));
        assert!(r.check(3).is_ok());
    }

    #[test]
    fn modify_applies_in_order() {
        let r = Robust::new().with_sigma(2.0).unwrap().with_leakage_center(&[1.0, 0.0]).unwrap().with_projection(&[-5.0, -1.0], &[5.0, 1.0]).unwrap();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        // Gamma = diag(3, 3); theta_i = (2, 1) at the upper bound of component 1
        let mut dx = [0.5, 0.5];
        let gain = |d: &[f64], out: &mut [f64]| {
            for j in 0..2 {
                out[j] = 3.0 * d[j];
            }
        };
        assert!(r.modify(&[2.0, 1.0], &[1.0], gain, &mut a, &mut b, &mut dx));
        // component 0: 0.5 - 2 * 3 * (2 - 1) = -5.5; component 1: 0.5 - 2 * 3 * 1 = -5.5 (inward, kept)
        assert!((dx[0] + 5.5).abs() < 1e-15 && (dx[1] + 5.5).abs() < 1e-15);
        // at the lower bound with an outward update, the component is zeroed
        let mut dx = [0.0, -1.0];
        let r2 = Robust::new().with_projection(&[-5.0, -1.0], &[5.0, 1.0]).unwrap();
        assert!(r2.modify(&[0.0, -1.0], &[1.0], gain, &mut a, &mut b, &mut dx));
        assert_eq!(dx, [0.0, 0.0]);
        let mut t = [7.0, -3.0];
        r2.clamp(&mut t);
        assert_eq!(t, [5.0, -1.0]);
    }
}
