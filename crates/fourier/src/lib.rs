//! Truncated Fourier series and exact trigonometric integrals.
//!
//! This crate implements the function space of the harmonic-balance method:
//!
//! ```text
//! x(tau) = a0 + sum_{n=1..N} a_n cos(n tau) + b_n sin(n tau)
//! ```
//!
//! * [`series`]: the coefficient layout `[a0, a1..aN, b1..bN]` (the order of the
//!   IHBM unknown vector), evaluation with derivatives, grids, and the global
//!   maximum and minimum located to rounding.
//! * [`roots`]: every root in `[0, 2 pi)` of `x(tau) = c` for any degree `N`,
//!   certified by derivative bounds (no close pair can be missed).
//! * [`integrals`]: closed-form integrals of `cos(k tau)`, `sin(k tau)`, the basis
//!   products `phi_i phi_j` and the parametric products
//!   `2 cos(nu tau) phi_i phi_j` over arbitrary intervals, both as the source
//!   paper's named antiderivatives `A..F`, `A*..F*` and as an `O(N^2)` table
//!   builder over caller-owned buffers.
//! * [`wide`]: kernels in a second build for CPUs with AVX2, bit for bit
//!   the results of the baseline build.
//! * [`quadrature`]: adaptive Gauss-Kronrod quadrature, the independent oracle the
//!   tests of this and the downstream crates check closed forms against.
//!
//! # Example
//!
//! ```
//! use fourier::FourierSeries;
//! // x = 1.5 + 0.8 cos(tau) + 0.3 sin(2 tau)
//! let x = FourierSeries::from_parts(1.5, &[0.8, 0.0], &[0.0, 0.3]).unwrap();
//! let ext = x.view().extrema();
//! assert!((x.view().eval(ext.tau_max) - ext.max).abs() < 1e-15);
//! let roots = fourier::roots::find_roots(x.view(), 1.0);
//! assert_eq!(roots.len(), 2);
//! ```

pub mod integrals;
pub mod quadrature;
pub mod roots;
pub mod series;
pub mod wide;

pub use integrals::{
    add_gram_from_weighted, add_projection_from_weighted, set_gram_from_weighted, BasisFunction, TrigMoments,
    WeightTerm,
};
pub use series::{Extrema, FourierSeries, SeriesView};

use thiserror::Error;

/// Errors of this crate: only malformed coefficient vectors.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FourierError {
    /// The layout `[a0, a1..aN, b1..bN]` has odd length `2N + 1`.
    #[error("coefficient vector has length {len}; the layout [a0, a1..aN, b1..bN] needs an odd length 2N+1")]
    EvenLength { len: usize },
    /// Cosine and sine parts of different lengths were given.
    #[error("{cos} cosine coefficients but {sin} sine coefficients")]
    PartMismatch { cos: usize, sin: usize },
    /// A coefficient is NaN or infinite.
    #[error("coefficient {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
}

/// `2 pi`.
pub const TWO_PI: f64 = std::f64::consts::TAU;
