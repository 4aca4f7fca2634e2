//! The one error type of the dynamics crate.

use thiserror::Error;

/// Everything that can go wrong when building a model or calling an algorithm on it.
///
/// Each variant names the offending link, joint or argument, what was given and what is allowed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DynamicsError {
    /// The URDF text could not be read or parsed as XML/URDF.
    #[error("malformed URDF: {reason}")]
    MalformedUrdf {
        /// What the parser reported.
        reason: String,
    },
    /// A file could not be read.
    #[error("cannot read '{path}': {reason}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// The joints do not form a tree: a link is reached twice (a cycle or a link with two parents).
    #[error("the kinematic graph is not a tree: {reason}")]
    NotATree {
        /// Which link or joint closes the loop.
        reason: String,
    },
    /// More than one link has no parent joint.
    #[error("URDF has several root links ({roots}); exactly one link may have no parent joint")]
    SeveralRoots {
        /// The root links found, comma separated.
        roots: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// A joint type the toolkit does not model.
    #[error("joint '{joint}' has type '{kind}'; allowed: revolute, continuous, prismatic, fixed")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint axis of zero (or non-finite) length.
    #[error("joint '{joint}' has axis {axis:?}; the axis must be a finite non-zero vector")]
    BadAxis {
        /// The joint.
        joint: String,
        /// The axis given.
        axis: [f64; 3],
    },
    /// A negative, zero-with-inertia or non-finite mass.
    #[error("link '{link}' has mass {mass}; the mass must be finite and >= 0")]
    BadMass {
        /// The link.
        link: String,
        /// The mass given.
        mass: f64,
    },
    /// A rotational inertia that is not symmetric positive (semi)definite or breaks the triangle
    /// inequality `I_a + I_b >= I_c` of its principal moments.
    #[error("link '{link}' has an invalid inertia: {reason}")]
    BadInertia {
        /// The link.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// A number in the description that is NaN or infinite.
    #[error("{what} of '{name}' is not finite ({value})")]
    NotFinite {
        /// Which quantity.
        what: String,
        /// Which link or joint.
        name: String,
        /// The value.
        value: f64,
    },
    /// The model has no moving joint.
    #[error("the model has no moving joint; at least one revolute, continuous or prismatic joint is needed")]
    NoJoints,
    /// An argument of the wrong length or shape.
    #[error("{argument} has shape {actual}; expected {expected}")]
    Shape {
        /// Which argument.
        argument: String,
        /// The expected shape.
        expected: String,
        /// The actual shape.
        actual: String,
    },
    /// An argument containing NaN or infinity.
    #[error("{argument} contains a non-finite value at index {index} ({value}); all entries must be finite")]
    NonFiniteInput {
        /// Which argument.
        argument: String,
        /// The first offending index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The mass matrix is not positive definite (so forward dynamics has no solution).
    #[error("the mass matrix is not positive definite at this configuration (pivot {pivot} is {value})")]
    SingularMassMatrix {
        /// The pivot index, a joint: for a tree the first joint from the leaves whose
        /// articulated-body pivot `D_i` is not positive (ABA), or from the root for the Cholesky
        /// factor (`Model::forward_dynamics_crba`).
        pivot: usize,
        /// Its value.
        value: f64,
    },
    /// A frame name or index that no frame of the model has.
    #[error("{frame} is not a frame of the model; {allowed}")]
    UnknownFrame {
        /// The name (quoted) or index (`#k`) asked for.
        frame: String,
        /// What is allowed: the closest names, or the range of indices.
        allowed: String,
    },
    /// A frame name that frames of several kinds share (a link and a joint of the same name).
    #[error("frame name '{frame}' is shared by frames of kinds {kinds}; give the kind (or the frame's index) to choose one")]
    AmbiguousFrame {
        /// The name.
        frame: String,
        /// The kinds that carry it, comma separated.
        kinds: String,
    },
    /// [`crate::Model::add_frame`] with a name some frame of the model already has.
    #[error("a frame named '{frame}' already exists; an added frame needs a name no frame of the model has")]
    DuplicateFrame {
        /// The name.
        frame: String,
    },
    /// Frames asked of an arm that has none (a closed-form arm has no kinematic tree).
    #[error("arm '{arm}' has no frames: frames, placements and Jacobians need a kinematic tree (a URDF robot or a Model), not a closed-form arm")]
    NoFrames {
        /// The arm's name.
        arm: String,
    },
    /// A parameter out of its allowed range (options of an algorithm).
    #[error("{name} = {value}; allowed: {allowed}")]
    BadOption {
        /// The option.
        name: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

/// Checks that `x` has length `n` and finite entries.
///
/// # Errors
///
/// [`DynamicsError::Shape`] or [`DynamicsError::NonFiniteInput`], naming `argument`.
#[inline(always)]
pub fn check_vector(argument: &str, x: &[f64], n: usize) -> Result<(), DynamicsError> {
    if x.len() != n {
        return Err(shape_error(argument, x.len(), n));
    }
    check_finite(argument, x)
}

/// Checks that every entry of `x` is finite.
///
/// # Errors
///
/// [`DynamicsError::NonFiniteInput`] with the first offending index.
#[inline(always)]
pub fn check_finite(argument: &str, x: &[f64]) -> Result<(), DynamicsError> {
    // the hot path is one pass of comparisons; the error is built out of line
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(non_finite_error(argument, x))
    }
}

#[cold]
#[inline(never)]
fn shape_error(argument: &str, actual: usize, n: usize) -> DynamicsError {
    DynamicsError::Shape { argument: argument.to_string(), expected: format!("({n},)"), actual: format!("({actual},)") }
}

#[cold]
#[inline(never)]
fn non_finite_error(argument: &str, x: &[f64]) -> DynamicsError {
    let index = x.iter().position(|v| !v.is_finite()).unwrap_or(0);
    DynamicsError::NonFiniteInput { argument: argument.to_string(), index, value: x.get(index).copied().unwrap_or(f64::NAN) }
}

/// [`DynamicsError::SingularMassMatrix`], built out of line: forward dynamics calls it only from a
/// branch that is never taken for a physical arm.
#[cold]
#[inline(never)]
pub(crate) fn singular_mass_matrix(pivot: usize, value: f64) -> DynamicsError {
    DynamicsError::SingularMassMatrix { pivot, value }
}

/// Checks that an output matrix has shape `rows x cols`.
///
/// # Errors
///
/// [`DynamicsError::Shape`].
#[inline]
pub fn check_matrix(argument: &str, m: &nalgebra::DMatrix<f64>, rows: usize, cols: usize) -> Result<(), DynamicsError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(matrix_shape_error(argument, m, rows, cols));
    }
    Ok(())
}

#[cold]
#[inline(never)]
fn matrix_shape_error(argument: &str, m: &nalgebra::DMatrix<f64>, rows: usize, cols: usize) -> DynamicsError {
    DynamicsError::Shape {
        argument: argument.to_string(),
        expected: format!("({rows}, {cols})"),
        actual: format!("({}, {})", m.nrows(), m.ncols()),
    }
}
