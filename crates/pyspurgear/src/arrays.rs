//! numpy arrays without a compiled numpy dependency: the values' native bytes
//! through `numpy.frombuffer(...).reshape(shape).copy()`, exact to the bit.
//!
//! Keeping the `numpy` crate out keeps the dependency features of this crate
//! those of the workspace, so a build after `cargo test --workspace` reuses
//! its compiled dependencies (see `.ci/run`).

use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// A scalar stored in a numpy array.
pub trait Scalar {
    /// The numpy dtype string.
    const DTYPE: &'static str;
    /// Append the value's native-endian bytes.
    fn put(&self, out: &mut Vec<u8>);
}

impl Scalar for f64 {
    const DTYPE: &'static str = "=f8";
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_ne_bytes());
    }
}

impl Scalar for i64 {
    const DTYPE: &'static str = "=i8";
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_ne_bytes());
    }
}

impl Scalar for bool {
    const DTYPE: &'static str = "?";
    fn put(&self, out: &mut Vec<u8>) {
        out.push(u8::from(*self));
    }
}

/// A complex number `re + i im` (numpy `complex128`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct C(pub f64, pub f64);

impl C {
    /// `|z|`.
    pub fn norm(&self) -> f64 {
        self.0.hypot(self.1)
    }
}

impl Scalar for C {
    const DTYPE: &'static str = "=c16";
    fn put(&self, out: &mut Vec<u8>) {
        self.0.put(out);
        self.1.put(out);
    }
}

/// Complex numbers from `(re, im)` pairs.
pub fn complex(m: &[(f64, f64)]) -> Vec<C> {
    m.iter().map(|&(re, im)| C(re, im)).collect()
}

/// A writable numpy array of `shape` holding `data` (row-major).
pub fn array<'py, T: Scalar>(py: Python<'py>, data: &[T], shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let mut bytes = Vec::with_capacity(data.len() * 16);
    data.iter().for_each(|v| v.put(&mut bytes));
    let np = py.import("numpy")?;
    let flat = np.call_method1("frombuffer", (PyBytes::new(py, &bytes), T::DTYPE))?;
    flat.call_method1("reshape", (shape.to_vec(),))?.call_method0("copy")
}

/// A 1-D array.
pub fn arr1<'py, T: Scalar>(py: Python<'py>, data: &[T]) -> PyResult<Bound<'py, PyAny>> {
    array(py, data, &[data.len()])
}

/// A 2-D array of `cols` columns (`data.len() / cols` rows).
pub fn arr2<'py, T: Scalar>(py: Python<'py>, data: &[T], cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let r = data.len().checked_div(cols).unwrap_or(0);
    array(py, data, &[r, cols])
}
