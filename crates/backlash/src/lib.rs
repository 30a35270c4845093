//! Piecewise-linear backlash and the contact intervals of a periodic response.
//!
//! The dead-zone restoring force with half-backlash `b > 0`:
//!
//! ```text
//! f(x) = x - b   if x >  b      drive-side contact
//!        0       if |x| <= b    teeth separated
//!        x + b   if x < -b      back-side contact
//! ```
//!
//! `f` is continuous with derivative `H(|x| - b)` (one in contact, zero inside
//! the backlash). For a Fourier-series response `x(tau)` the period `[0, 2 pi)`
//! splits at the crossings of `x = +b` and `x = -b` into intervals of constant
//! [`ContactState`]; [`contact_intervals`] computes that partition from the
//! certified root finder of [`fourier::roots`], re-exported here as [`roots`].
//!
//! # Example
//!
//! ```
//! use backlash::{contact_intervals, ContactState};
//! use fourier::FourierSeries;
//! // x = 0.5 + 2 cos(tau): drive contact near tau = 0, back contact near pi
//! let x = FourierSeries::from_parts(0.5, &[2.0], &[0.0]).unwrap();
//! let iv = contact_intervals(x.view(), 1.0).unwrap();
//! let total: f64 = iv.iter().map(|i| i.len()).sum();
//! assert!((total - std::f64::consts::TAU).abs() < 1e-14);
//! assert!(iv.iter().any(|i| i.state == ContactState::Back));
//! ```

pub use fourier::roots;

use fourier::roots::{Root, RootKind, RootOptions, RootTracker, TrackingStats};
use fourier::{SeriesView, TWO_PI};
use thiserror::Error;

/// Errors of this crate.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BacklashError {
    #[error("half-backlash b must be finite and > 0, got {0}")]
    InvalidBacklash(f64),
}

/// Which flank is in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ContactState {
    /// `x > b`: the drive flanks are in contact.
    Drive,
    /// `|x| <= b`: the teeth are inside the backlash, no force.
    Separated,
    /// `x < -b`: the back flanks collide.
    Back,
}

impl ContactState {
    /// `sign(x)` on a contact interval (`0` when separated): the `s_m` of the IHBM formulas.
    pub fn sign(self) -> f64 {
        match self {
            ContactState::Drive => 1.0,
            ContactState::Separated => 0.0,
            ContactState::Back => -1.0,
        }
    }

    /// `true` when a force acts.
    pub fn in_contact(self) -> bool {
        self != ContactState::Separated
    }
}

/// The dead-zone force law with half-backlash `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backlash {
    b: f64,
}

impl Backlash {
    /// `b` must be finite and positive.
    pub fn new(b: f64) -> Result<Self, BacklashError> {
        if b.is_finite() && b > 0.0 {
            Ok(Backlash { b })
        } else {
            Err(BacklashError::InvalidBacklash(b))
        }
    }

    /// The half-backlash `b`.
    pub fn half_gap(&self) -> f64 {
        self.b
    }

    /// The contact state at displacement `x` (`|x| = b` counts as separated).
    #[inline]
    pub fn state(&self, x: f64) -> ContactState {
        if x > self.b {
            ContactState::Drive
        } else if x < -self.b {
            ContactState::Back
        } else {
            ContactState::Separated
        }
    }

    /// `f(x)`.
    #[inline]
    pub fn force(&self, x: f64) -> f64 {
        if x > self.b {
            x - self.b
        } else if x < -self.b {
            x + self.b
        } else {
            0.0
        }
    }

    /// `f'(x) = H(|x| - b)` (taken as zero on `|x| = b`).
    #[inline]
    pub fn stiffness(&self, x: f64) -> f64 {
        if x.abs() > self.b {
            1.0
        } else {
            0.0
        }
    }
}

/// One interval `[start, end)` of constant contact state, `0 <= start < end <= 2 pi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactInterval {
    pub start: f64,
    pub end: f64,
    pub state: ContactState,
}

impl ContactInterval {
    pub fn len(&self) -> f64 {
        self.end - self.start
    }

    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// Reusable finder of contact intervals (owns the root-finder scratch).
///
/// The roots of each level `±b` are tracked from the certified subdivision of
/// an earlier call ([`RootTracker`]: the certified finder's root set, found
/// from the earlier roots when the change of the series is small enough to
/// prove that no root appeared or vanished), so the consecutive series of a
/// Newton solve or a continuation cost little. A level `c` with
/// `|a0 - c| > sum_n r_n` (plus rounding slack) is skipped without a search:
/// `|x - c| >= |a0 - c| - sum_n r_n > 0` proves it has no root. The states of
/// the intervals follow from the order of the crossings (a rising crossing of
/// `+b` enters drive contact, a falling one of `-b` back contact, and so on);
/// only a root set whose crossings do not fit together so, or one without
/// crossings, has its states evaluated at the intervals' midpoints.
#[derive(Debug, Default, Clone)]
pub struct ContactFinder {
    trackers: [RootTracker; 2],
    upper: Vec<Root>,
    lower: Vec<Root>,
    cuts: Vec<f64>,
    crossings: Vec<Crossing>,
}

/// A crossing of `+b` or `-b`: the contact states on its two sides.
#[derive(Debug, Clone, Copy)]
struct Crossing {
    tau: f64,
    from: ContactState,
    to: ContactState,
}

impl Crossing {
    /// The crossing of root `r` of `x = +b` (`upper`) or `x = -b`; `None` for a tangency.
    fn of(r: &Root, upper: bool) -> Option<Crossing> {
        use ContactState::*;
        let (from, to) = match (upper, r.kind) {
            (_, RootKind::Tangent) => return None,
            (true, RootKind::Rising) => (Separated, Drive),
            (true, RootKind::Falling) => (Drive, Separated),
            (false, RootKind::Falling) => (Separated, Back),
            (false, RootKind::Rising) => (Back, Separated),
        };
        Some(Crossing { tau: r.tau, from, to })
    }
}

impl ContactFinder {
    pub fn new(opts: RootOptions) -> Self {
        ContactFinder { trackers: [RootTracker::new(opts), RootTracker::new(opts)], ..Default::default() }
    }

    /// Drop both levels' certificates: the next call runs the certified finder.
    pub fn forget(&mut self) {
        self.trackers.iter_mut().for_each(RootTracker::forget);
    }

    /// Calls of the two levels' root searches so far: answered by tracking,
    /// or by the certified finder (skipped levels count in neither).
    pub fn stats(&self) -> TrackingStats {
        let [a, b] = self.trackers.each_ref().map(|t| t.stats);
        TrackingStats { tracked: a.tracked + b.tracked, certified: a.certified + b.certified }
    }

    /// The partition of `[0, 2 pi)` into intervals of constant contact state, into
    /// `out` (cleared first), sorted by `start`. An interval that wraps across
    /// `2 pi` is returned as its two pieces, the last and the first entry, with
    /// the same state. Tangential touches of `±b` do not change the state and do
    /// not split intervals.
    pub fn find_into(
        &mut self,
        x: SeriesView<'_>,
        b: f64,
        out: &mut Vec<ContactInterval>,
    ) -> Result<(), BacklashError> {
        let law = Backlash::new(b)?;
        out.clear();
        self.level_roots(x, b);
        if !self.intervals_from_crossings(out) {
            self.intervals_from_midpoints(x, law, out);
        }
        Ok(())
    }

    /// The intervals from the crossings alone: every crossing leaves the
    /// state the one before entered, and the last enters the state the first
    /// leaves (the interval across `2 pi`). `false` (and `out` left to the
    /// caller, cleared) when they do not fit together so, or there are none.
    fn intervals_from_crossings(&mut self, out: &mut Vec<ContactInterval>) -> bool {
        self.crossings.clear();
        self.crossings.extend(self.upper.iter().filter_map(|r| Crossing::of(r, true)));
        self.crossings.extend(self.lower.iter().filter_map(|r| Crossing::of(r, false)));
        self.crossings.sort_by(|p, q| p.tau.total_cmp(&q.tau));
        let c = &self.crossings;
        let (Some(first), Some(last)) = (c.first(), c.last()) else { return false };
        let fits = c.windows(2).all(|w| w[0].tau < w[1].tau && w[0].to == w[1].from) && last.to == first.from;
        if !fits {
            return false;
        }
        if first.tau > 0.0 {
            out.push(ContactInterval { start: 0.0, end: first.tau, state: first.from });
        }
        for (k, cr) in c.iter().enumerate() {
            let end = c.get(k + 1).map_or(TWO_PI, |next| next.tau);
            if end > cr.tau {
                out.push(ContactInterval { start: cr.tau, end, state: cr.to });
            }
        }
        true
    }

    /// The intervals between the sorted crossings, each one's state that of
    /// `x` at its midpoint (neighbours of one state merged).
    fn intervals_from_midpoints(&mut self, x: SeriesView<'_>, law: Backlash, out: &mut Vec<ContactInterval>) {
        out.clear();
        self.cuts.clear();
        self.cuts.push(0.0);
        let crossing = |r: &&Root| r.kind != RootKind::Tangent;
        self.cuts.extend(self.upper.iter().filter(crossing).map(|r| r.tau));
        self.cuts.extend(self.lower.iter().filter(crossing).map(|r| r.tau));
        self.cuts.push(TWO_PI);
        self.cuts.sort_by(f64::total_cmp);
        self.cuts.dedup();
        for w in self.cuts.windows(2) {
            let (start, end) = (w[0], w[1]);
            if end <= start {
                continue;
            }
            let state = law.state(x.eval(0.5 * (start + end)));
            match out.last_mut() {
                Some(last) if last.state == state => last.end = end,
                _ => out.push(ContactInterval { start, end, state }),
            }
        }
    }

    /// The roots of `x = b` and `x = -b` into `upper` and `lower`.
    fn level_roots(&mut self, x: SeriesView<'_>, b: f64) {
        let n = x.harmonics();
        // sqrt(a^2 + b^2), not hypot: within two ulps of it away from overflow, several times
        // cheaper, and the slack covers it (an overflow makes amp infinite: the search runs)
        let amp: f64 =
            (1..=n).map(|k| (x.cos_coeff(k) * x.cos_coeff(k) + x.sin_coeff(k) * x.sin_coeff(k)).sqrt()).sum();
        let slack = 8.0 * f64::EPSILON * (n as f64 + 2.0) * (x.a0().abs() + b + amp);
        let clear = |c: f64| (x.a0() - c).abs() > amp + slack;
        let levels = [(b, &mut self.upper), (-b, &mut self.lower)];
        for ((level, out), tracker) in levels.into_iter().zip(&mut self.trackers) {
            if clear(level) {
                out.clear();
            } else {
                tracker.find_into(x, level, out);
            }
        }
    }
}

/// [`ContactFinder::find_into`] with a fresh finder and default root options.
pub fn contact_intervals(x: SeriesView<'_>, b: f64) -> Result<Vec<ContactInterval>, BacklashError> {
    let mut out = Vec::new();
    ContactFinder::default().find_into(x, b, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_law() {
        let l = Backlash::new(1.0).unwrap();
        assert_eq!(l.force(1.5), 0.5);
        assert_eq!(l.force(-1.25), -0.25);
        assert_eq!(l.force(0.3), 0.0);
        assert_eq!(l.force(1.0), 0.0);
        assert_eq!(l.stiffness(2.0), 1.0);
        assert_eq!(l.stiffness(-2.0), 1.0);
        assert_eq!(l.stiffness(0.0), 0.0);
        assert_eq!(l.state(1.0 + 1e-15), ContactState::Drive);
        assert_eq!(l.state(-3.0), ContactState::Back);
        assert_eq!(ContactState::Back.sign(), -1.0);
        for b in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(Backlash::new(b).is_err());
        }
    }

    /// The intervals from the crossings' order are the midpoint evaluations'
    /// bit for bit, on random series with contact on both sides or one; a
    /// root set that does not fit together (a crossing dropped) is left to
    /// the midpoints.
    #[test]
    fn intervals_from_crossings_equal_the_midpoint_states() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut fitted, mut draws) = (0, 0);
        for _ in 0..400 {
            let n = 1 + (uniform() * 8.0) as usize;
            let mut c: Vec<f64> = (0..2 * n + 1).map(|k| (2.0 * uniform() - 1.0) / (1 + k % (n + 1)) as f64).collect();
            c[0] = 1.5 * uniform() - 0.5;
            let x = fourier::FourierSeries::from_coeffs(c).unwrap();
            let b = 0.1 + 0.8 * uniform();
            let mut f = ContactFinder::default();
            f.level_roots(x.view(), b);
            let (mut from_crossings, mut from_midpoints) = (Vec::new(), Vec::new());
            let fits = f.intervals_from_crossings(&mut from_crossings);
            f.intervals_from_midpoints(x.view(), Backlash::new(b).unwrap(), &mut from_midpoints);
            draws += 1;
            if fits {
                fitted += 1;
                assert_eq!(from_crossings, from_midpoints, "n = {n}, b = {b}");
            }
            // one crossing dropped: the states no longer fit together
            if f.upper.len() + f.lower.len() >= 2 {
                if f.upper.is_empty() {
                    f.lower.pop();
                } else {
                    f.upper.pop();
                }
                assert!(!f.intervals_from_crossings(&mut Vec::new()), "n = {n}, b = {b}");
            }
        }
        assert!(fitted > draws / 2, "{fitted} of {draws} draws with crossings");
    }
}
