//! Validation of a [`Model`]: dimensions, finiteness, `M` symmetric positive
//! definite, gaps `>= 0`, unique element names, harmonics `>= 1`.

use crate::error::ModelError;
use crate::model::{Element, Forcing, Model};

// Field names are formatted only for an error: a continuation in an element
// parameter re-checks the model at every evaluation.
fn finite(field: impl FnOnce() -> String, v: f64) -> Result<(), ModelError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ModelError::field(field(), format!("must be a finite number, got {v}")))
    }
}

fn vector(field: &dyn Fn() -> String, v: &[f64], n: usize, optional: bool) -> Result<(), ModelError> {
    if !(v.len() == n || optional && v.is_empty()) {
        return Err(ModelError::field(field(), format!("length {}, mass is {n} x {n}", v.len())));
    }
    v.iter().enumerate().try_for_each(|(i, &x)| finite(|| format!("{}[{i}]", field()), x))
}

fn matrix(field: &str, m: &[Vec<f64>], n: usize) -> Result<(), ModelError> {
    if m.len() != n {
        return Err(ModelError::field(field, format!("{} rows, mass is {n} x {n}", m.len())));
    }
    m.iter().enumerate().try_for_each(|(i, row)| vector(&|| format!("{field}[{i}]"), row, n, false))
}

/// `M` symmetric (to 1e-12 relative) and positive definite (Cholesky succeeds).
fn symmetric_positive_definite(m: &[Vec<f64>]) -> Result<(), ModelError> {
    let n = m.len();
    let scale = m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    for i in 0..n {
        for j in 0..i {
            if (m[i][j] - m[j][i]).abs() > 1e-12 * scale {
                return Err(ModelError::field(
                    format!("mass[{i}][{j}]"),
                    format!("{} differs from mass[{j}][{i}] = {}: the mass matrix must be symmetric", m[i][j], m[j][i]),
                ));
            }
        }
    }
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let d = m[j][j] - (0..j).map(|k| l[j * n + k] * l[j * n + k]).sum::<f64>();
        if !(d > 1e-14 * scale) {
            return Err(ModelError::field("mass", "must be positive definite (Cholesky pivot <= 0)"));
        }
        l[j * n + j] = d.sqrt();
        for i in j + 1..n {
            let s = m[i][j] - (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
            l[i * n + j] = s / l[j * n + j];
        }
    }
    Ok(())
}

fn check_element(k: usize, e: &Element, n: usize, names: &[&str]) -> Result<(), ModelError> {
    let f = |s: &str| format!("element[{k}].{s}");
    if e.name.is_empty() || !e.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(ModelError::field(f("name"), format!("`{}` must be non-empty [A-Za-z0-9_-]+", e.name)));
    }
    if names.contains(&e.name.as_str()) {
        return Err(ModelError::field(f("name"), format!("`{}` is used by an earlier element", e.name)));
    }
    vector(&|| f("direction"), &e.direction, n, false)?;
    if e.direction.iter().all(|&w| w == 0.0) {
        return Err(ModelError::field(f("direction"), "must not be all zeros"));
    }
    finite(|| f("stiffness"), e.stiffness)?;
    finite(|| f("gap"), e.gap)?;
    finite(|| f("damping"), e.damping)?;
    if e.stiffness < 0.0 {
        return Err(ModelError::field(f("stiffness"), format!("{} must be >= 0", e.stiffness)));
    }
    if e.gap < 0.0 {
        return Err(ModelError::field(f("gap"), format!("{} must be >= 0 (0: a linear spring)", e.gap)));
    }
    if e.damping < 0.0 {
        return Err(ModelError::field(f("damping"), format!("{} must be >= 0", e.damping)));
    }
    let mut eps_sum = 0.0;
    for (h, sh) in e.stiffness_harmonics.iter().enumerate() {
        let g = |s: &str| f(&format!("stiffness_harmonics[{h}].{s}"));
        if sh.harmonic == 0 {
            return Err(ModelError::field(g("harmonic"), "must be >= 1"));
        }
        finite(|| g("eps"), sh.eps)?;
        finite(|| g("phase"), sh.phase)?;
        eps_sum += 2.0 * sh.eps.abs();
    }
    if !(eps_sum < 1.0) {
        return Err(ModelError::field(
            f("stiffness_harmonics"),
            format!("sum of 2|eps| = {eps_sum} must be < 1 so the stiffness stays positive"),
        ));
    }
    for (h, st) in e.ste.iter().enumerate() {
        let g = |s: &str| f(&format!("ste[{h}].{s}"));
        if st.harmonic == 0 {
            return Err(ModelError::field(g("harmonic"), "must be >= 1"));
        }
        finite(|| g("cos"), st.cos)?;
        finite(|| g("sin"), st.sin)?;
    }
    Ok(())
}

fn check_forcing(j: usize, fo: &Forcing, n: usize) -> Result<(), ModelError> {
    let f = |s: &str| format!("forcing[{j}].{s}");
    if fo.harmonic == 0 {
        return Err(ModelError::field(f("harmonic"), "must be >= 1 (the constant part is `load`)"));
    }
    vector(&|| f("cos"), &fo.cos, n, true)?;
    vector(&|| f("sin"), &fo.sin, n, true)?;
    vector(&|| f("omega2_cos"), &fo.omega2_cos, n, true)?;
    vector(&|| f("omega2_sin"), &fo.omega2_sin, n, true)
}

/// Every check of [`Model::validated`] (which fills omitted matrices first).
pub fn check_model(m: &Model) -> Result<(), ModelError> {
    let n = m.dof();
    matrix("mass", &m.mass, n)?;
    matrix("damping", &m.damping, n)?;
    matrix("stiffness", &m.stiffness, n)?;
    symmetric_positive_definite(&m.mass)?;
    vector(&|| "load".to_string(), &m.load, n, false)?;
    for (j, f) in m.forcing.iter().enumerate() {
        check_forcing(j, f, n)?;
    }
    if m.elements.is_empty() {
        return Err(ModelError::field("element", "at least one element is required"));
    }
    let mut names: Vec<&str> = Vec::new();
    for (k, e) in m.elements.iter().enumerate() {
        check_element(k, e, n, &names)?;
        names.push(&e.name);
    }
    Ok(())
}
