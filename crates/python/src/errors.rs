//! The Python exception classes and the one place where a [`CoreError`] becomes one of them.
//!
//! Every class subclasses `adaptarm.AdaptarmError`, itself a `ValueError`:
//!
//! | Python class | Rust variants |
//! |---|---|
//! | `ShapeError` | `Shape` (and a wrong number of array dimensions, found here) |
//! | `NonFiniteError` | `NonFiniteInput` |
//! | `UrdfError` | `MalformedUrdf`, `Io`, `UnsupportedJoint`, `NoJoints` |
//! | `TreeError(UrdfError)` | `NotATree`, `SeveralRoots`, `UnknownLink` |
//! | `ModelError(UrdfError)` | `BadAxis`, `BadMass`, `BadInertia`, `NotFinite` |
//! | `DynamicsError` | `SingularMassMatrix` |
//! | `OptionError` | `BadOption` |
//! | `ControllerError` | a controller's `TimeNotIncreasing`, `MissingVelocity` ([`control_err`]) |
//! | `FrameError(OptionError)` | `UnknownFrame`, `AmbiguousFrame`, `DuplicateFrame`, `NoFrames` |
//!
//! The fields of the Rust variant become attributes of the exception (`argument`, `expected`,
//! `actual` on a `ShapeError`; `link` or `joint` on a model error; ...), so callers can react to
//! the error without parsing its message.

use adaptarm_dynamics::DynamicsError as CoreError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::{create_exception, PyErr};

create_exception!(adaptarm, AdaptarmError, PyValueError, "Base class of every adaptarm error (a ValueError).");
create_exception!(
    adaptarm,
    ShapeError,
    AdaptarmError,
    "An argument has the wrong shape. Attributes: argument, expected, actual (shape strings)."
);
create_exception!(
    adaptarm,
    NonFiniteError,
    AdaptarmError,
    "An argument contains NaN or infinity. Attributes: argument, index (first bad entry), value."
);
create_exception!(
    adaptarm,
    UrdfError,
    AdaptarmError,
    "A URDF description cannot be read, parsed or turned into a model."
);
create_exception!(
    adaptarm,
    TreeError,
    UrdfError,
    "The URDF joints do not form one tree (cycle, several roots, unknown link)."
);
create_exception!(
    adaptarm,
    ModelError,
    UrdfError,
    "A joint or link of the description is physically invalid (zero axis, negative mass, bad inertia, non-finite number). Attributes: link or joint."
);
create_exception!(
    adaptarm,
    DynamicsError,
    AdaptarmError,
    "A dynamics computation has no solution (a mass matrix that is not positive definite)."
);
create_exception!(
    adaptarm,
    OptionError,
    AdaptarmError,
    "An option of an algorithm is out of range. Attributes: name, value, allowed."
);

create_exception!(
    adaptarm,
    ControllerError,
    AdaptarmError,
    "A controller was stepped out of order: a time not after the previous step's (attributes t, previous), or no velocity where it measures one."
);
create_exception!(
    adaptarm,
    FrameError,
    OptionError,
    "A frame the robot does not have: an unknown or ambiguous name, an index out of range, a name already used (add_frame), or a robot without frames (a closed-form arm). Attributes: frame (the name or index asked for, or the arm's name), and name, value, allowed as an OptionError."
);

/// Creates `err` and sets the given attributes on its exception value.
fn with_attrs<'py>(py: Python<'py>, err: PyErr, attrs: &[(&str, Bound<'py, PyAny>)]) -> PyErr {
    let value = err.value(py);
    for (name, v) in attrs {
        // Setting an attribute on a fresh exception instance cannot fail in practice; if it ever
        // did, the exception is still raised, just without that attribute.
        let _ = value.setattr(*name, v);
    }
    err
}

fn s<'py>(py: Python<'py>, x: &str) -> Bound<'py, PyAny> {
    pyo3::types::PyString::new(py, x).into_any()
}

fn f<'py>(py: Python<'py>, x: f64) -> Bound<'py, PyAny> {
    pyo3::types::PyFloat::new(py, x).into_any()
}

/// A [`ShapeError`] for `argument`, with shape strings such as `"(7,)"`.
pub fn shape_error(py: Python<'_>, argument: &str, expected: &str, actual: &str) -> PyErr {
    let msg = format!("{argument} has shape {actual}; expected {expected}");
    with_attrs(
        py,
        ShapeError::new_err(msg),
        &[("argument", s(py, argument)), ("expected", s(py, expected)), ("actual", s(py, actual))],
    )
}

/// The Python exception for a [`CoreError`], with the message of its `Display` and its fields
/// as attributes.
pub fn to_py_err(py: Python<'_>, e: CoreError) -> PyErr {
    let msg = e.to_string();
    match e {
        CoreError::Shape { argument, expected, actual } => shape_error(py, &argument, &expected, &actual),
        CoreError::NonFiniteInput { argument, index, value } => {
            let index = pyo3::types::PyInt::new(py, index).into_any();
            with_attrs(
                py,
                NonFiniteError::new_err(msg),
                &[("argument", s(py, &argument)), ("index", index), ("value", f(py, value))],
            )
        }
        CoreError::MalformedUrdf { .. } | CoreError::NoJoints => UrdfError::new_err(msg),
        CoreError::Io { path, .. } => with_attrs(py, UrdfError::new_err(msg), &[("path", s(py, &path))]),
        CoreError::UnsupportedJoint { joint, .. } => {
            with_attrs(py, UrdfError::new_err(msg), &[("joint", s(py, &joint))])
        }
        CoreError::NotATree { .. } | CoreError::SeveralRoots { .. } => TreeError::new_err(msg),
        CoreError::UnknownLink { joint, link } => {
            with_attrs(py, TreeError::new_err(msg), &[("joint", s(py, &joint)), ("link", s(py, &link))])
        }
        CoreError::BadAxis { joint, .. } => with_attrs(py, ModelError::new_err(msg), &[("joint", s(py, &joint))]),
        CoreError::BadMass { link, .. } | CoreError::BadInertia { link, .. } => {
            with_attrs(py, ModelError::new_err(msg), &[("link", s(py, &link))])
        }
        CoreError::NotFinite { what, name, .. } => {
            with_attrs(py, ModelError::new_err(msg), &[("what", s(py, &what)), ("name", s(py, &name))])
        }
        CoreError::SingularMassMatrix { .. } => DynamicsError::new_err(msg),
        CoreError::UnknownFrame { frame, allowed } => frame_error(py, msg, &frame, &allowed),
        CoreError::AmbiguousFrame { frame, kinds } => frame_error(py, msg, &frame, &format!("the name with a kind: one of {kinds}")),
        CoreError::DuplicateFrame { frame } => frame_error(py, msg, &frame, "a name no frame of the robot has"),
        CoreError::NoFrames { arm } => frame_error(py, msg, &arm, "a robot with a kinematic tree (from URDF)"),
        CoreError::BadOption { name, value, allowed } => with_attrs(
            py,
            OptionError::new_err(msg),
            &[("name", s(py, &name)), ("value", s(py, &value)), ("allowed", s(py, &allowed))],
        ),
    }
}

/// A [`FrameError`] with `frame` and the attributes of an `OptionError` (`name = "frame"`).
fn frame_error(py: Python<'_>, msg: String, frame: &str, allowed: &str) -> PyErr {
    with_attrs(
        py,
        FrameError::new_err(msg),
        &[("frame", s(py, frame)), ("name", s(py, "frame")), ("value", s(py, frame)), ("allowed", s(py, allowed))],
    )
}

/// Adds every exception class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("AdaptarmError", py.get_type::<AdaptarmError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("ControllerError", py.get_type::<ControllerError>())?;
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("TreeError", py.get_type::<TreeError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("DynamicsError", py.get_type::<DynamicsError>())?;
    m.add("OptionError", py.get_type::<OptionError>())?;
    m.add("FrameError", py.get_type::<FrameError>())?;
    Ok(())
}

/// The Python exception for an error of the control crate (a controller stack's refusal): the
/// same classes as the dynamics errors where the meaning is the same (`ShapeError`,
/// `NonFiniteError`, `OptionError`), `ControllerError` for stepping out of order.
pub fn control_err(py: Python<'_>, e: adaptarm_control::ControlError) -> PyErr {
    use adaptarm_control::ControlError as C;
    let msg = e.to_string();
    match e {
        C::BadOption { name, value, allowed } => to_py_err(py, CoreError::BadOption { name, value, allowed }),
        C::Shape { argument, expected, actual } => to_py_err(py, CoreError::Shape { argument, expected, actual }),
        C::NonFinite { argument, index, value } => to_py_err(py, CoreError::NonFiniteInput { argument, index, value }),
        C::Dynamics(d) => to_py_err(py, d),
        C::TimeNotIncreasing { t, previous } => {
            let f = |x: f64| pyo3::types::PyFloat::new(py, x).into_any();
            with_attrs(py, ControllerError::new_err(msg), &[("t", f(t)), ("previous", f(previous))])
        }
        C::MissingVelocity => ControllerError::new_err(msg),
    }
}
