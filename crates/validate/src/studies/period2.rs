//! Does a traced period-2 branch reach the period-1 orbit of a period
//! doubling? A branch born at one period doubling often ends at another
//! (it comes back to the period-1 branch there) or passes through it; such a
//! period doubling is not switched again, and the report says which branch
//! it lies on. Shared by the spur pair's and the generic models' studies.

/// How a period-2 branch meets the period-1 orbit of a period doubling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reach {
    Misses,
    /// The branch came back to the period-1 branch there: it stopped
    /// rejoined with its last point within 1e-2 of the orbit in frequency and
    /// in every extremum (on the side of the period-2 orbits, so no two of its
    /// points bracket that frequency).
    EndsHere,
    /// Two consecutive points bracket the frequency, and their extrema
    /// interpolated linearly to it agree with the orbit's to 1e-2.
    PassesThrough,
}

/// [`Reach`] of the branch `points` (stopped `rejoined` or not) at the orbit
/// of frequency `at` with extrema `orbit[i] = (max, min)` of every watched
/// quantity; `omega` and `extremum(p, i)` read a point. "Within 1e-2" is
/// relative to `max(|value|, 1)`.
pub(crate) fn reach<P>(
    points: &[P],
    rejoined: bool,
    (at, orbit): (f64, &[(f64, f64)]),
    omega: impl Fn(&P) -> f64,
    extremum: impl Fn(&P, usize) -> (f64, f64),
) -> Reach {
    let near = |a: f64, want: f64| (a - want).abs() < 1e-2 * want.abs().max(1.0);
    let ends = rejoined
        && points.last().is_some_and(|p| {
            near(omega(p), at)
                && orbit.iter().enumerate().all(|(i, &(mx, mn))| {
                    let (a, b) = extremum(p, i);
                    near(a, mx) && near(b, mn)
                })
        });
    if ends {
        return Reach::EndsHere;
    }
    let crosses = points.windows(2).any(|s| {
        let (p, q) = (&s[0], &s[1]);
        let (wp, wq) = (omega(p), omega(q));
        if (wp - at) * (wq - at) > 0.0 || wp == wq {
            return false;
        }
        let t = (at - wp) / (wq - wp);
        orbit.iter().enumerate().all(|(i, &(mx, mn))| {
            let ((a0, a1), (b0, b1)) = (extremum(p, i), extremum(q, i));
            near(a0 + t * (b0 - a0), mx) && near(a1 + t * (b1 - a1), mn)
        })
    });
    if crosses {
        Reach::PassesThrough
    } else {
        Reach::Misses
    }
}
