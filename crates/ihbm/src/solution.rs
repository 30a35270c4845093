//! A converged periodic response and what a gear engineer reads off it.

use crate::gear::GearParams;
use crate::newton::NewtonReport;
use backlash::{ContactInterval, ContactState};
use fourier::SeriesView;
use serde::{Deserialize, Serialize};

/// Impact regime of one periodic response (docs/theory.md section 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// `x_min > b`: permanent drive-side contact.
    NoImpact,
    /// `-b <= x_min <= b`: the teeth separate and re-engage on the drive side.
    SingleSided,
    /// `x_min < -b`: back-side collisions.
    DoubleSided,
}

impl Regime {
    pub fn classify(x_min: f64, b: f64) -> Regime {
        if x_min > b {
            Regime::NoImpact
        } else if x_min >= -b {
            Regime::SingleSided
        } else {
            Regime::DoubleSided
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Regime::NoImpact => "no_impact",
            Regime::SingleSided => "single_sided",
            Regime::DoubleSided => "double_sided",
        }
    }
}

/// Summary statistics of a response `x(tau)` in the series layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseSummary {
    pub x_max: f64,
    pub x_min: f64,
    /// `tau` (slow time, period `2 pi`) of the maximum and the minimum.
    pub tau_max: f64,
    pub tau_min: f64,
    /// The mean `a0`.
    pub mean: f64,
    /// `(x_max - x_min) / 2`.
    pub half_peak_to_peak: f64,
    /// `sqrt(a_n^2 + b_n^2)` for `n = 1..=N` (index 0 holds `|a0|`).
    pub harmonic_amplitudes: Vec<f64>,
    /// The harmonic `n >= 1` of largest amplitude (in `tau`: frequency `n Omega / nu`).
    pub dominant_harmonic: usize,
    pub regime: Regime,
}

impl ResponseSummary {
    pub fn of(coeffs: &[f64], b: f64) -> ResponseSummary {
        let x = SeriesView::new(coeffs).expect("odd-length coefficient vector");
        let e = x.extrema();
        let amps: Vec<f64> = (0..=x.harmonics()).map(|n| x.amplitude(n)).collect();
        let dominant = (1..amps.len()).max_by(|&i, &j| amps[i].total_cmp(&amps[j])).unwrap_or(0);
        ResponseSummary {
            x_max: e.max,
            x_min: e.min,
            tau_max: e.tau_max,
            tau_min: e.tau_min,
            mean: x.a0(),
            half_peak_to_peak: 0.5 * (e.max - e.min),
            harmonic_amplitudes: amps,
            dominant_harmonic: dominant,
            regime: Regime::classify(e.min, b),
        }
    }

    /// A label of the response type: "primary", "n-th superharmonic" (`nu = 1`,
    /// dominant harmonic `n > 1`) or "1/nu subharmonic" family.
    pub fn response_type(&self, nu: usize) -> String {
        let n = self.dominant_harmonic;
        if n == 0 {
            return "static".into();
        }
        if n.is_multiple_of(nu) {
            let m = n / nu;
            if m == 1 {
                "primary (1x)".into()
            } else {
                format!("{} superharmonic ({m}x)", ordinal(m))
            }
        } else {
            format!("subharmonic ({n}/{nu} x)")
        }
    }
}

fn ordinal(m: usize) -> String {
    let suffix = match (m % 10, m % 100) {
        (1, r) if r != 11 => "st",
        (2, r) if r != 12 => "nd",
        (3, r) if r != 13 => "rd",
        _ => "th",
    };
    format!("{m}{suffix}")
}

/// Share of the period in each contact state.
pub fn contact_fractions(intervals: &[ContactInterval]) -> [f64; 3] {
    let mut f = [0.0; 3];
    for iv in intervals {
        let k = match iv.state {
            ContactState::Drive => 0,
            ContactState::Separated => 1,
            ContactState::Back => 2,
        };
        f[k] += iv.len() / fourier::TWO_PI;
    }
    f
}

/// One converged IHBM periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSolution {
    pub params: GearParams,
    pub omega: f64,
    pub nu: usize,
    pub harmonics: usize,
    /// `[a0, a1..aN, b1..bN]` in slow time `tau = Omega t / nu`.
    pub coeffs: Vec<f64>,
    pub summary: ResponseSummary,
    pub intervals: Vec<ContactInterval>,
    pub report: NewtonReport,
}

impl PeriodicSolution {
    pub fn x_max(&self) -> f64 {
        self.summary.x_max
    }
    pub fn x_min(&self) -> f64 {
        self.summary.x_min
    }
    pub fn regime(&self) -> Regime {
        self.summary.regime
    }
    /// Period in dimensionless time, `2 pi nu / Omega`.
    pub fn period(&self) -> f64 {
        fourier::TWO_PI * self.nu as f64 / self.omega
    }
    /// `x` and `dx/dt` at time `t` (not `tau`).
    pub fn state_at(&self, t: f64) -> [f64; 2] {
        let x = SeriesView::new(&self.coeffs).expect("layout");
        let w = self.omega / self.nu as f64;
        let d = x.eval_derivs(w * t);
        [d[0], w * d[1]]
    }
}
