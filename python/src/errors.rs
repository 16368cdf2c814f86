//! The exception classes (`chasles.Error` and one subclass per kind) and the error
//! value the Rust side carries until it is raised.

use chasles_host::client::ClientError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// What kind of failure an error is: one Python class each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `chasles.Error` itself (a device error of a kind this version does not know).
    Base,
    /// A bad argument: shape, dtype, NaN, an unknown option (`InputError`, a `ValueError`).
    Input,
    /// A URDF, DH table, screw list or model that cannot be used (`ModelError`).
    Model,
    /// A move that cannot be planned (`PlanError`).
    Plan,
    /// The link to the device: opening, no answer, lost (`LinkError`, an `OSError`).
    Link,
    /// No reply in time (`DeviceTimeout`, a `LinkError` and a `TimeoutError`).
    Timeout,
    /// The device speaks another protocol, or answered nonsense (`ProtocolError`).
    Protocol,
    /// The device refused the request; nothing changed (`DeviceRefused`).
    Refused,
    /// No joint configuration reaches a pose (`UnreachableError`).
    Unreachable,
    /// A move did not finish in time (`MoveError`).
    Move,
}

/// `(class name, bases by name, docstring)`, in [`Kind`] order.
const CLASSES: [(&str, &[&str], &str); 10] = [
    (
        "Error",
        &["Exception"],
        "Base class of every error chasles raises.",
    ),
    (
        "InputError",
        &["Error", "ValueError"],
        "An argument has the wrong shape, dtype or value (NaN, an unknown option).",
    ),
    (
        "ModelError",
        &["Error", "ValueError"],
        "A URDF, DH table, screw list or model that cannot be used.",
    ),
    (
        "PlanError",
        &["Error", "ValueError"],
        "A move that cannot be planned (outside the limits, leaves the workspace).",
    ),
    (
        "LinkError",
        &["Error", "OSError"],
        "The link to the device failed: cannot open, no answer, lost.",
    ),
    (
        "DeviceTimeout",
        &["LinkError", "TimeoutError"],
        "No reply from the device in time (after every retry).",
    ),
    (
        "ProtocolError",
        &["Error"],
        "The device speaks another protocol version, or answered with the wrong reply.",
    ),
    (
        "DeviceRefused",
        &["Error"],
        "The device refused the request; nothing changed on it.",
    ),
    (
        "UnreachableError",
        &["Error"],
        "No joint configuration within the limits reaches the pose.",
    ),
    ("MoveError", &["Error"], "A move did not finish in time."),
];

static TYPES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

/// Creates the classes and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let builtins = py.import("builtins")?;
    let make = builtins.getattr("type")?;
    let mut made: Vec<Py<PyType>> = Vec::with_capacity(CLASSES.len());
    for (name, bases, doc) in CLASSES {
        let mut base_types = Vec::with_capacity(bases.len());
        for b in bases {
            let own = CLASSES
                .iter()
                .position(|(n, _, _)| n == b)
                .and_then(|i| made.get(i));
            base_types.push(match own {
                Some(t) => t.bind(py).clone().into_any(),
                None => builtins.getattr(*b)?,
            });
        }
        let attrs = PyDict::new(py);
        attrs.set_item("__doc__", doc)?;
        attrs.set_item("__module__", "chasles")?;
        let class = make.call1((name, PyTuple::new(py, base_types)?, attrs))?;
        let class = class.cast_into::<PyType>()?;
        m.add(name, &class)?;
        made.push(class.unbind());
    }
    // A second initialisation (another interpreter) keeps the first classes.
    let _ = TYPES.set(py, made);
    Ok(())
}

/// An error on its way to Python: its kind and its one-line message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fail {
    /// Which class it is raised as.
    pub kind: Kind,
    /// The message (the CLI's words).
    pub message: String,
}

impl Fail {
    /// A failure of `kind`.
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }
    /// A bad argument.
    pub fn input(message: impl Into<String>) -> Self {
        Self::new(Kind::Input, message)
    }
    /// A model that cannot be used.
    pub fn model(message: impl Into<String>) -> Self {
        Self::new(Kind::Model, message)
    }
    /// A move that cannot be planned.
    pub fn plan(message: impl Into<String>) -> Self {
        Self::new(Kind::Plan, message)
    }
    /// A device error, with the CLI's message (`text::client_error`).
    pub fn client(e: &ClientError, joints: &chasles_host::text::JointNames) -> Self {
        Self::new(client_kind(e), chasles_host::text::client_error(e, joints))
    }
}

/// The class a device error is raised as.
pub fn client_kind(e: &ClientError) -> Kind {
    match e {
        ClientError::Open { .. }
        | ClientError::NoAnswer { .. }
        | ClientError::Io { .. }
        | ClientError::Disconnected { .. }
        | ClientError::DeviceRestarted { .. } => Kind::Link,
        ClientError::Timeout { .. } | ClientError::RetryWindowClosed { .. } => Kind::Timeout,
        ClientError::VersionMismatch { .. }
        | ClientError::Undecodable { .. }
        | ClientError::UnexpectedReply { .. }
        | ClientError::Encode { .. } => Kind::Protocol,
        ClientError::Refused { .. } | ClientError::StaleRetry { .. } => Kind::Refused,
        ClientError::TooMany { .. } => Kind::Input,
        ClientError::BadModel { .. } => Kind::Model,
        ClientError::Unreachable { .. } | ClientError::Ik { .. } => Kind::Unreachable,
        ClientError::MoveTimeout { .. }
        | ClientError::ProgramChanged { .. }
        | ClientError::StreamEnded { .. } => Kind::Move,
        _ => Kind::Base,
    }
}

impl From<Fail> for PyErr {
    fn from(f: Fail) -> Self {
        Python::attach(|py| {
            let class = TYPES.get(py).and_then(|t| t.get(f.kind as usize));
            match class {
                Some(c) => PyErr::from_type(c.bind(py).clone(), f.message),
                None => pyo3::exceptions::PyValueError::new_err(f.message),
            }
        })
    }
}
