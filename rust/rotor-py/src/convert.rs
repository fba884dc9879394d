//! Conversions from core types to fresh numpy arrays (never views of Rust memory).

use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

pub fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub fn vector<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// Columns → (rows × columns) complex array.
pub fn complex_columns<'py>(py: Python<'py>, rows: usize, columns: &[&[Complex64]]) -> Bound<'py, PyArray2<Complex64>> {
    Array2::from_shape_fn((rows, columns.len()), |(i, j)| columns[j][i]).into_pyarray(py)
}

/// Rows of equal length → (rows × columns) array (0 columns if there are no rows).
pub fn rows<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let cols = rows.first().map_or(0, Vec::len);
    Array2::from_shape_fn((rows.len(), cols), |(i, j)| rows[i][j]).into_pyarray(py)
}
