//! numpy arrays in and out: float64 inputs read in place when their layout allows,
//! checked shapes and values with the CLI's messages, and outputs handed to numpy
//! without a copy.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{
    PyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

use crate::errors::Fail;

/// A float64 input: the array's own memory when it is a C-contiguous float64 ndarray,
/// else a copy in C order.
pub struct Floats<'py> {
    data: Data<'py>,
    shape: Vec<usize>,
}

enum Data<'py> {
    Borrowed(PyReadonlyArrayDyn<'py, f64>),
    Owned(Vec<f64>),
}

impl Floats<'_> {
    /// The values in C order.
    pub fn values(&self) -> &[f64] {
        match &self.data {
            Data::Borrowed(a) => a.as_slice().unwrap_or_default(),
            Data::Owned(v) => v,
        }
    }

    /// The shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }
}

fn readonly(ro: PyReadonlyArrayDyn<'_, f64>) -> Floats<'_> {
    let shape = ro.shape().to_vec();
    // C order only: `as_slice` also takes a Fortran-ordered array, in its memory order.
    let data = if ro.is_c_contiguous() && ro.as_slice().is_ok() {
        Data::Borrowed(ro)
    } else {
        Data::Owned(ro.as_array().iter().copied().collect())
    };
    Floats { data, shape }
}

static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// `obj` as float64 values: a float64 ndarray as it is, a list, tuple or scalar of
/// numbers converted; an ndarray of another dtype is refused (no silent casts).
///
/// # Errors
/// [`Fail::input`] naming `name`.
pub fn floats<'py>(obj: &Bound<'py, PyAny>, name: &str) -> Result<Floats<'py>, Fail> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        let ro = a
            .try_readonly()
            .map_err(|e| Fail::input(format!("{name} cannot be read: {e}")))?;
        return Ok(readonly(ro));
    }
    if let Ok(u) = obj.cast::<PyUntypedArray>() {
        return Err(Fail::input(format!(
            "{name} has dtype {}, not float64; give float64 values, e.g. numpy.asarray({name}, dtype=numpy.float64)",
            u.dtype()
        )));
    }
    let py = obj.py();
    let asarray = ASARRAY
        .get_or_try_init(py, || -> PyResult<Py<PyAny>> {
            Ok(py.import("numpy")?.getattr("asarray")?.unbind())
        })
        .map_err(|e| Fail::input(format!("cannot import numpy: {e}")))?;
    let converted = asarray
        .bind(py)
        .call1((obj, "float64"))
        .map_err(|e| {
            Fail::input(format!(
                "{name} is not an array of numbers ({e}); give a float64 numpy array or a list of numbers"
            ))
        })?;
    let a = converted.cast_into::<PyArrayDyn<f64>>().map_err(|_| {
        Fail::input(format!(
            "{name} is not an array of numbers; give a float64 numpy array or a list of numbers"
        ))
    })?;
    let ro = a
        .try_readonly()
        .map_err(|e| Fail::input(format!("{name} cannot be read: {e}")))?;
    // The converted array is a temporary: keep its values, not the borrow.
    let shape = ro.shape().to_vec();
    let values = ro.as_array().iter().copied().collect();
    Ok(Floats {
        data: Data::Owned(values),
        shape,
    })
}

/// A shape as Python prints it: `(6,)`, `(2, 6)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A number as Python prints the ones that are not finite.
pub fn number_text(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x == f64::INFINITY {
        "inf".to_owned()
    } else if x == f64::NEG_INFINITY {
        "-inf".to_owned()
    } else {
        x.to_string()
    }
}

/// Checks every value is finite: the CLI's `value K of --q is ..., not a finite
/// number` with `name` for the flag (and the row of a batch).
///
/// # Errors
/// [`Fail::input`] for the first value that is not finite.
pub fn check_finite(values: &[f64], width: usize, batched: bool, name: &str) -> Result<(), Fail> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => {
            let (row, col) = (k / width.max(1), k % width.max(1));
            let which = if batched {
                format!("{name}[{row}]")
            } else {
                name.to_owned()
            };
            Err(Fail::input(format!(
                "value {} of {which} is `{}`, not a finite number; give finite numbers",
                col + 1,
                number_text(values[k])
            )))
        }
    }
}

/// A fixed-size float input (a gravity vector, a twist, a wrench): `len` finite values.
///
/// # Errors
/// [`Fail::input`] for another shape or a value that is not finite.
pub fn fixed<const L: usize>(obj: &Bound<'_, PyAny>, name: &str) -> Result<[f64; L], Fail> {
    let f = floats(obj, name)?;
    if f.shape() != [L] {
        return Err(Fail::input(format!(
            "{name} has shape {}; give {L} numbers, shape ({L},)",
            shape_text(f.shape())
        )));
    }
    let v = f.values();
    check_finite(v, L, false, name)?;
    let mut out = [0.0; L];
    out.copy_from_slice(v);
    Ok(out)
}

/// A 4×4 homogeneous matrix, row-major.
///
/// # Errors
/// [`Fail::input`] for another shape or a value that is not finite.
pub fn matrix4(obj: &Bound<'_, PyAny>, name: &str) -> Result<[f64; 16], Fail> {
    let f = floats(obj, name)?;
    if f.shape() != [4, 4] {
        return Err(Fail::input(format!(
            "{name} has shape {}; give a 4x4 homogeneous matrix [[R, p], [0, 0, 0, 1]]",
            shape_text(f.shape())
        )));
    }
    let v = f.values();
    check_finite(v, 16, false, name)?;
    let mut out = [0.0; 16];
    out.copy_from_slice(v);
    Ok(out)
}

/// `values` as a numpy array of `shape`, without a copy.
///
/// # Errors
/// A `ValueError` if the sizes disagree (a bug).
pub fn output<'py>(
    py: Python<'py>,
    shape: &[usize],
    values: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), values)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok(PyArray::from_owned_array(py, a).into_any())
}
