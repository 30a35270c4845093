//! The numerics of a design map over (Omega, p), for the spur pair and the
//! generic model alike (docs/theory.md section 4.4): the located boundary
//! points of a map row (the fold and grazing events of its one-parameter
//! curves), the stable curve segments covering a grid frequency, and the
//! boundary curves through the rows' events by two-parameter continuation.
//!
//! Seeding: the middle, first and last rows are re-traced and every fold and
//! grazing event of theirs that no traced curve passes through starts a curve
//! over the whole p range (with a point exactly on every row); then every row
//! event off all curves seeds its row in row order, up to [`MAX_SEED_ROWS`]
//! rows and [`MAX_CURVES`] curves. Only the rows' located events enter, so the
//! curves do not depend on how the rows were sharded.

use crate::continuation::{ContinuationError, ContinuationOptions, StopReason};
use crate::frc::{Curve, CurveEvent, EventKind};
use crate::mdof_frc::{ModelCurve, ModelCurveEvent, ModelEventKind};
use crate::plane::{PlaneCurve, PlanePoint};
use crate::{GearParams, Parameter};
use gearmodel::{Model, ModelParam};
use serde::{Deserialize, Serialize};

/// A boundary point: a located fold or grazing event of a row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryPoint {
    pub row: usize,
    pub p: f64,
    /// `fold` or `grazing`.
    pub kind: String,
    pub detail: String,
    pub omega: f64,
    /// The grazing element of a generic model (`None` for the spur pair and folds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub element: Option<String>,
}

/// A fold or grazing boundary traced as a curve in the (Omega, p) plane.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryCurve {
    pub id: usize,
    /// `fold` or `grazing`.
    pub kind: &'static str,
    /// The seed event's detail (`x_min = b`, `jump_up`, ...).
    pub detail: String,
    /// The grazing element (generic model).
    pub element: Option<String>,
    /// The row whose one-parameter event the curve was started from.
    pub seed_row: usize,
    /// Ordered along the curve; points with `station = Some(i)` lie exactly on row `i`.
    pub points: Vec<PlanePoint>,
    pub stops: [StopReason; 2],
}

/// Row events farther than this from every curve of their kind seed a new curve;
/// distinct boundaries of one kind are much farther apart in the maps shipped.
pub const SAME_BOUNDARY: f64 = 1e-3;
/// At most this many rows are re-traced to seed curves, and at most this many curves.
pub const MAX_SEED_ROWS: usize = 12;
pub const MAX_CURVES: usize = 64;

/// The segments `(left, right, t)` of `points` whose ends are both stable and
/// bracket `omega`, with `t` the interpolation weight of `omega` in the segment;
/// `at` gives a point's `(omega, stable)`.
pub fn stable_segments<P>(points: &[P], omega: f64, at: impl Fn(&P) -> (f64, bool)) -> Vec<(&P, &P, f64)> {
    let mut out = Vec::new();
    for w in points.windows(2) {
        let ((w0, s0), (w1, s1)) = (at(&w[0]), at(&w[1]));
        if (w0 - omega) * (w1 - omega) <= 0.0 && w0 != w1 && s0 && s1 {
            out.push((&w[0], &w[1], (omega - w0) / (w1 - w0)));
        }
    }
    out
}

fn spur_kind(k: EventKind) -> Option<&'static str> {
    match k {
        EventKind::Fold => Some("fold"),
        EventKind::Grazing => Some("grazing"),
        EventKind::PeriodDoubling => None,
    }
}

fn model_kind(k: ModelEventKind) -> Option<&'static str> {
    match k {
        ModelEventKind::Fold => Some("fold"),
        ModelEventKind::Grazing => Some("grazing"),
        ModelEventKind::PeriodDoubling | ModelEventKind::NeimarkSacker => None,
    }
}

fn spur_point(row: usize, p: f64, e: &CurveEvent) -> Option<BoundaryPoint> {
    let kind = spur_kind(e.kind)?;
    Some(BoundaryPoint { row, p, kind: kind.into(), detail: e.detail.clone(), omega: e.omega, element: None })
}

fn model_point(row: usize, p: f64, e: &ModelCurveEvent) -> Option<BoundaryPoint> {
    let kind = model_kind(e.kind)?;
    let element = if e.kind == ModelEventKind::Grazing { e.element.clone() } else { None };
    Some(BoundaryPoint { row, p, kind: kind.into(), detail: e.detail.clone(), omega: e.point.omega, element })
}

/// The boundary points of a spur-pair row: the fold and grazing events of its curve.
pub fn spur_row_boundary(curve: &Curve, row: usize, p: f64) -> Vec<BoundaryPoint> {
    curve.events.iter().filter_map(|e| spur_point(row, p, e)).collect()
}

/// The boundary points of a generic-model row: the fold and per-element
/// grazing events of its curves, in curve order.
pub fn model_row_boundary(curves: &[ModelCurve], row: usize, p: f64) -> Vec<BoundaryPoint> {
    curves.iter().flat_map(|c| c.events.iter().filter_map(|e| model_point(row, p, e))).collect()
}

/// Same boundary family: folds match folds (a fold curve through a cusp turns
/// `jump_up` into `jump_down`), grazing matches grazing of the same element on the same surface.
fn same_family(b: &BoundaryPoint, curve: &BoundaryCurve) -> bool {
    b.kind == curve.kind && (b.kind == "fold" || (b.detail == curve.detail && b.element == curve.element))
}

/// `|Omega_curve - Omega_event|` for the nearest exact row point of a curve of
/// the same family, if one is within [`SAME_BOUNDARY`].
pub fn nearest_on_curves(curves: &[BoundaryCurve], b: &BoundaryPoint) -> Option<f64> {
    curves
        .iter()
        .filter(|c| same_family(b, c))
        .flat_map(|c| c.points.iter().filter(|q| q.station == Some(b.row)).map(|q| (q.omega - b.omega).abs()))
        .filter(|d| *d < SAME_BOUNDARY)
        .min_by(|a, b| a.total_cmp(b))
}

/// How well the curves reproduce the rows' events: `(events on a curve, all
/// fold/grazing events, max |Omega_curve - Omega_event|)`.
pub fn curve_agreement(curves: &[BoundaryCurve], boundary: &[BoundaryPoint]) -> (usize, usize, f64) {
    let d: Vec<f64> = boundary.iter().filter_map(|b| nearest_on_curves(curves, b)).collect();
    (d.len(), boundary.len(), d.iter().fold(0.0, |m: f64, v| m.max(*v)))
}

/// What [`boundary_curves`] needs of a model: a row's boundary events with
/// whatever starts a curve from them, and the trace of one curve.
pub trait BoundarySeeder {
    type Event;
    /// The boundary points of row `row` at `p`, each with its seed.
    fn row_events(&self, row: usize, p: f64) -> Result<Vec<(BoundaryPoint, Self::Event)>, String>;
    /// The curve through `event` of the row at `p0`, over `within`, a point on every station.
    fn trace(
        &self,
        p0: f64,
        event: &Self::Event,
        within: (f64, f64),
        stations: &[f64],
    ) -> Result<PlaneCurve, ContinuationError>;
}

/// Fold and grazing curves through the map (see the module docs); `boundary`
/// holds the located events of all rows.
pub fn boundary_curves<S: BoundarySeeder>(
    seeder: &S,
    ps: &[f64],
    boundary: &[BoundaryPoint],
) -> Result<Vec<BoundaryCurve>, String> {
    let within = (ps[0].min(ps[ps.len() - 1]), ps[0].max(ps[ps.len() - 1]));
    let mut seed_rows: Vec<usize> = Vec::new();
    for i in [ps.len() / 2, 0, ps.len() - 1] {
        if !seed_rows.contains(&i) {
            seed_rows.push(i);
        }
    }
    let first_seeds = seed_rows.len();
    let mut curves: Vec<BoundaryCurve> = Vec::new();
    let mut traced_rows = 0;
    let mut k = 0;
    while k < seed_rows.len() && traced_rows < MAX_SEED_ROWS && curves.len() < MAX_CURVES {
        let i = seed_rows[k];
        k += 1;
        let covered = |curves: &[BoundaryCurve]| {
            boundary.iter().filter(|b| b.row == i).all(|b| nearest_on_curves(curves, b).is_some())
        };
        if k > first_seeds && covered(&curves) {
            continue;
        }
        traced_rows += 1;
        for (here, ev) in seeder.row_events(i, ps[i]).map_err(|e| format!("seed row {i}: {e}"))? {
            if nearest_on_curves(&curves, &here).is_some() || curves.len() >= MAX_CURVES {
                continue;
            }
            // a boundary that cannot be followed is left as its located row points
            if let Ok(c) = seeder.trace(ps[i], &ev, within, ps) {
                let kind = if here.kind == "fold" { "fold" } else { "grazing" };
                curves.push(BoundaryCurve {
                    id: curves.len(),
                    kind,
                    detail: here.detail,
                    element: here.element,
                    seed_row: i,
                    points: c.points,
                    stops: c.stops,
                });
            }
        }
        if k == first_seeds {
            // then every row with an event off the curves, in row order
            for b in boundary {
                if !seed_rows.contains(&b.row) && nearest_on_curves(&curves, b).is_none() {
                    seed_rows.push(b.row);
                }
            }
        }
    }
    Ok(curves)
}

/// The spur pair's rows: frequency responses over `omega_range` of `params` with `parameter = p`.
pub struct SpurSeeder<'a> {
    pub params: &'a GearParams,
    pub parameter: Parameter,
    pub omega_range: (f64, f64),
    pub opts: &'a crate::CurveOptions,
}

impl BoundarySeeder for SpurSeeder<'_> {
    type Event = CurveEvent;

    fn row_events(&self, row: usize, p: f64) -> Result<Vec<(BoundaryPoint, CurveEvent)>, String> {
        let mut par = self.params.clone();
        par.set(self.parameter, p);
        let curve = crate::frequency_response(&par, self.omega_range.0, self.omega_range.1, self.opts)
            .map_err(|e| e.to_string())?;
        Ok(curve.events.into_iter().filter_map(|e| Some((spur_point(row, p, &e)?, e))).collect())
    }

    fn trace(
        &self,
        p0: f64,
        event: &CurveEvent,
        within: (f64, f64),
        stations: &[f64],
    ) -> Result<PlaneCurve, ContinuationError> {
        let co: ContinuationOptions = self.opts.continuation;
        crate::plane::trace_event_through(self.params, self.parameter, p0, event, self.opts.nu, within, stations, co)
    }
}

/// The one-parameter curves of a generic-model row over `omega_range`: traced
/// up from the low end, and down from the high end when the first trace
/// stopped short of it.
pub fn model_row_curves(model: &Model, omega_range: (f64, f64), opts: &crate::CurveOptions) -> Vec<ModelCurve> {
    let (lo, hi) = omega_range;
    // rows run in parallel: their curves keep their monitors on their own threads
    let opts = &crate::CurveOptions { monitor_threads: Some(0), ..*opts };
    let trace = |from, to| crate::mdof_frc::trace_model(model, ModelParam::Omega, f64::NAN, from, to, None, opts);
    let mut curves: Vec<ModelCurve> = trace(lo, hi).into_iter().collect();
    let reached = curves.iter().flat_map(|c| c.points.iter()).map(|p| p.omega).fold(lo, f64::max);
    if reached < hi - 1e-3 * (hi - lo) {
        curves.extend(trace(hi, lo));
    }
    curves
}

/// A generic model's rows: [`model_row_curves`] of `model` with `parameter = p`.
pub struct ModelSeeder<'a> {
    pub model: &'a Model,
    pub parameter: ModelParam,
    pub omega_range: (f64, f64),
    pub opts: &'a crate::CurveOptions,
}

impl BoundarySeeder for ModelSeeder<'_> {
    type Event = ModelCurveEvent;

    fn row_events(&self, row: usize, p: f64) -> Result<Vec<(BoundaryPoint, ModelCurveEvent)>, String> {
        let mut m = self.model.clone();
        m.set(self.parameter, p);
        let curves = model_row_curves(&m, self.omega_range, self.opts);
        Ok(curves.into_iter().flat_map(|c| c.events).filter_map(|e| Some((model_point(row, p, &e)?, e))).collect())
    }

    fn trace(
        &self,
        p0: f64,
        event: &ModelCurveEvent,
        within: (f64, f64),
        stations: &[f64],
    ) -> Result<PlaneCurve, ContinuationError> {
        let co = self.opts.continuation;
        crate::mdof_plane::trace_model_event_through(
            self.model,
            self.parameter,
            p0,
            event,
            self.opts.nu,
            within,
            stations,
            co,
        )
    }
}
