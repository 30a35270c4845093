//! SVG plots (plotters, pure Rust, no system libraries).

use crate::plot_beyond::{legend_strip, Mark};
use ihbm::Curve;
use plotters::prelude::*;

/// Sweep overlay points `(omega, x_max, x_min)`, up and down.
pub struct SweepOverlay<'a> {
    pub up: &'a [(f64, f64, f64)],
    pub down: &'a [(f64, f64, f64)],
}

fn segments(curve: &Curve, value: impl Fn(&ihbm::CurvePoint) -> f64) -> Vec<(bool, Vec<(f64, f64)>)> {
    let mut out: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    for p in &curve.points {
        let xy = (p.lambda, value(p));
        match out.last_mut() {
            Some((s, pts)) if *s == p.stable => pts.push(xy),
            Some((_, pts)) => {
                let last = *pts.last().expect("non-empty");
                out.push((p.stable, vec![last, xy]));
            }
            None => out.push((p.stable, vec![xy])),
        }
    }
    out
}

/// x_max and x_min against the continuation parameter: stable solid, unstable
/// dashed, the lines x = ±b, events marked, optional RK45 sweep points.
/// `extra` curves (e.g. a period-2 branch) are drawn in their own colours.
pub fn curve_svg(
    curve: &Curve,
    extra: &[&Curve],
    b: f64,
    title: &str,
    xlabel: &str,
    sweep: Option<SweepOverlay<'_>>,
) -> Result<String, String> {
    let mut svg = String::new();
    let mut legend: Vec<(String, Mark)> = Vec::new();
    {
        let canvas = SVGBackend::with_string(&mut svg, (900, 740)).into_drawing_area();
        canvas.fill(&WHITE).map_err(|e| e.to_string())?;
        let (root, strip) = canvas.split_vertically(600);
        legend.push(("IHBM: solid stable, dashed unstable".into(), Mark::Line { colour: BLACK, dashed: true }));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut ymin, mut ymax) = (-b * 1.2, b * 1.2);
        // the y range follows the main curve and the sweep; extra branches that run
        // off (e.g. an unbounded period-2 branch) are clipped to it
        for p in &curve.points {
            ymin = ymin.min(p.x_min);
            ymax = ymax.max(p.x_max);
        }
        if let Some(sw) = &sweep {
            for &(_, mx, mn) in sw.up.iter().chain(sw.down.iter()) {
                ymin = ymin.min(mn);
                ymax = ymax.max(mx);
            }
        }
        let span = ymax - ymin;
        let (ymin, ymax) = (ymin - 0.25 * span, ymax + 0.25 * span);
        for p in curve.points.iter().chain(extra.iter().flat_map(|c| c.points.iter())) {
            lo = lo.min(p.lambda);
            hi = hi.max(p.lambda);
        }
        let pad = 0.05 * (ymax - ymin);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(lo..hi, (ymin - pad)..(ymax + pad))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(xlabel).y_desc("x (dimensionless DTE)").draw().map_err(|e| e.to_string())?;
        for lvl in [b, -b] {
            chart
                .draw_series(LineSeries::new(vec![(lo, lvl), (hi, lvl)], BLACK.mix(0.4)))
                .map_err(|e| e.to_string())?;
        }
        let all: Vec<&Curve> = std::iter::once(curve).chain(extra.iter().copied()).collect();
        for (ci, c) in all.iter().enumerate() {
            let (cmax, cmin) = match ci {
                0 => (BLUE, RED),
                1 => (RGBColor(120, 0, 160), RGBColor(230, 120, 0)),
                _ => (RGBColor(0, 140, 140), RGBColor(140, 90, 40)),
            };
            for (value, color, label) in [(0usize, cmax, "x_max"), (1, cmin, "x_min")] {
                let f = move |p: &ihbm::CurvePoint| if value == 0 { p.x_max } else { p.x_min };
                let mut first = true;
                for (stable, pts) in segments(c, f) {
                    let pts: Vec<(f64, f64)> = pts.into_iter().filter(|q| q.1 >= ymin && q.1 <= ymax).collect();
                    let style = color.stroke_width(2);
                    if stable {
                        chart.draw_series(LineSeries::new(pts, style)).map_err(|e| e.to_string())?;
                        if first {
                            // every branch after the period-doubling one is a seeded half: one label for all
                            let what = match ci {
                                0 => String::new(),
                                1 => " branch 2".to_string(),
                                _ => " seeded branches".to_string(),
                            };
                            legend.push((
                                format!("{label}{what} (period {})", c.nu),
                                Mark::Line { colour: color, dashed: false },
                            ));
                            first = false;
                        }
                    } else {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(1)))
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
        }
        // where a branch was cut at the amplitude limit (it goes on beyond)
        let mut cut_labelled = false;
        for c in all.iter().filter(|c| c.stop == ihbm::StopReason::NormLimit) {
            if let Some(p) = c.points.last() {
                let y = p.x_max.clamp(ymin, ymax);
                chart
                    .draw_series(std::iter::once(TriangleMarker::new((p.lambda, y), 8, BLACK.filled())))
                    .map_err(|e| e.to_string())?;
                if !cut_labelled {
                    cut_labelled = true;
                    legend.push(("branch cut at the amplitude limit (it goes on)".into(), Mark::Triangle(BLACK)));
                }
            }
        }
        for e in all.iter().flat_map(|c| c.events.iter()) {
            let marker = match e.kind {
                ihbm::EventKind::Fold => Circle::new((e.lambda, e.x_max), 5, BLACK.filled()),
                ihbm::EventKind::PeriodDoubling => Circle::new((e.lambda, e.x_max), 5, MAGENTA.filled()),
                ihbm::EventKind::Grazing => Circle::new((e.lambda, e.x_min), 5, GREEN.filled()),
            };
            chart.draw_series(std::iter::once(marker)).map_err(|e| e.to_string())?;
        }
        if let Some(sw) = sweep {
            for (pts, color, label) in
                [(sw.up, RGBColor(0, 150, 0), "RK45 sweep up"), (sw.down, RGBColor(200, 120, 0), "RK45 sweep down")]
            {
                chart
                    .draw_series(
                        pts.iter()
                            .flat_map(|&(w, mx, mn)| [Cross::new((w, mx), 4, color), Cross::new((w, mn), 4, color)]),
                    )
                    .map_err(|e| e.to_string())?;
                legend.push((label.into(), Mark::Cross(color)));
            }
        }
        for (kind, label, colour) in [
            (ihbm::EventKind::Fold, "fold", BLACK),
            (ihbm::EventKind::PeriodDoubling, "period doubling", MAGENTA),
            (ihbm::EventKind::Grazing, "grazing", GREEN),
        ] {
            if all.iter().flat_map(|c| c.events.iter()).any(|e| e.kind == kind) {
                legend.push((label.to_string(), Mark::Dot(colour)));
            }
        }
        legend_strip(&strip, &legend)?;
        canvas.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Time history over one period and phase portrait, IHBM against RK45 samples
/// `(t, x, v)`, and the IHBM harmonic amplitude spectrum (log scale).
pub fn point_svg(title: &str, sol: &ihbm::PeriodicSolution, rk: &[[f64; 3]], b: f64) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1350, 450)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((1, 3));
        let period = sol.period();
        let m = 400;
        let ihbm: Vec<[f64; 3]> = (0..=m)
            .map(|i| {
                let t = period * i as f64 / m as f64;
                let s = sol.state_at(t);
                [t, s[0], s[1]]
            })
            .collect();
        let (xmin, xmax) = (sol.x_min().min(-b) - 0.1, sol.x_max().max(b) + 0.1);
        let vabs = ihbm.iter().chain(rk).fold(0.0f64, |a, s| a.max(s[2].abs())) * 1.1 + 1e-9;
        // time history
        let mut c = ChartBuilder::on(&panels[0])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..period, xmin..xmax)
            .map_err(|e| e.to_string())?;
        c.configure_mesh().x_desc("t").y_desc("x").draw().map_err(|e| e.to_string())?;
        c.draw_series(LineSeries::new(ihbm.iter().map(|s| (s[0], s[1])), BLUE.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label("IHBM")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        c.draw_series(rk.iter().step_by((rk.len() / 60).max(1)).map(|s| Cross::new((s[0], s[1]), 3, RED)))
            .map_err(|e| e.to_string())?
            .label("RK45")
            .legend(|(x, y)| Cross::new((x + 10, y), 3, RED));
        for lvl in [b, -b] {
            c.draw_series(LineSeries::new(vec![(0.0, lvl), (period, lvl)], BLACK.mix(0.4)))
                .map_err(|e| e.to_string())?;
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        // phase portrait
        let mut c = ChartBuilder::on(&panels[1])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(xmin..xmax, -vabs..vabs)
            .map_err(|e| e.to_string())?;
        c.configure_mesh().x_desc("x").y_desc("dx/dt").draw().map_err(|e| e.to_string())?;
        c.draw_series(LineSeries::new(ihbm.iter().map(|s| (s[1], s[2])), BLUE.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        c.draw_series(rk.iter().step_by((rk.len() / 60).max(1)).map(|s| Cross::new((s[1], s[2]), 3, RED)))
            .map_err(|e| e.to_string())?;
        // spectrum
        let amps = &sol.summary.harmonic_amplitudes;
        let n = amps.len() - 1;
        let lo = amps.iter().skip(1).cloned().filter(|a| *a > 0.0).fold(1.0f64, f64::min).max(1e-16);
        let hi = amps.iter().skip(1).cloned().fold(1e-16f64, f64::max) * 2.0;
        let mut c = ChartBuilder::on(&panels[2])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..(n as f64 + 1.0), (lo * 0.5..hi).log_scale())
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc("harmonic n (frequency n Omega / nu)")
            .y_desc("amplitude")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| e.to_string())?;
        c.draw_series((1..=n).map(|k| {
            Rectangle::new([(k as f64 - 0.35, lo * 0.5), (k as f64 + 0.35, amps[k].max(lo * 0.5))], BLUE.filled())
        }))
        .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A design map: cells coloured by the worst stable regime, coexistence
/// (more than one stable response) marked, boundary points drawn over.
pub fn map_svg(
    title: &str,
    pname: &str,
    rows: &[crate::map::RowResult],
    curves: &[crate::map::BoundaryCurve],
) -> Result<String, String> {
    let mut svg = String::new();
    let mut legend: Vec<(String, Mark)> = Vec::new();
    {
        let canvas = SVGBackend::with_string(&mut svg, (1000, 720)).into_drawing_area();
        canvas.fill(&WHITE).map_err(|e| e.to_string())?;
        let (root, strip) = canvas.split_vertically(650);
        let cells: Vec<&crate::map::Cell> = rows.iter().flat_map(|r| r.cells.iter()).collect();
        if cells.is_empty() {
            return Err("empty map".into());
        }
        let (wlo, whi) =
            cells.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.omega), b.max(c.omega)));
        let (plo, phi) = cells.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c.p), b.max(c.p)));
        let ncol = cells.iter().map(|c| c.col).max().unwrap_or(0) + 1;
        let nrow = rows.len().max(1);
        let dw = (whi - wlo) / (ncol.max(2) - 1) as f64;
        let dp = if nrow > 1 { (phi - plo) / (nrow - 1) as f64 } else { 1.0 };
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((wlo - dw / 2.0)..(whi + dw / 2.0), (plo - dp / 2.0)..(phi + dp / 2.0))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().disable_mesh().x_desc("Omega").y_desc(pname).draw().map_err(|e| e.to_string())?;
        let colour = |r: Option<ihbm::Regime>| match r {
            None => RGBColor(220, 220, 220),
            Some(ihbm::Regime::NoImpact) => RGBColor(120, 200, 120),
            Some(ihbm::Regime::SingleSided) => RGBColor(250, 210, 90),
            Some(ihbm::Regime::DoubleSided) => RGBColor(220, 80, 70),
        };
        chart
            .draw_series(cells.iter().map(|c| {
                Rectangle::new(
                    [(c.omega - dw / 2.0, c.p - dp / 2.0), (c.omega + dw / 2.0, c.p + dp / 2.0)],
                    colour(c.worst).filled(),
                )
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                cells.iter().filter(|c| c.stable_count > 1).map(|c| Circle::new((c.omega, c.p), 2, BLACK.filled())),
            )
            .map_err(|e| e.to_string())?;
        legend.push(("coexisting stable responses".into(), Mark::Dot(BLACK)));
        chart
            .draw_series(
                rows.iter()
                    .flat_map(|r| r.boundary.iter())
                    .map(|b| Cross::new((b.omega, b.p), 4, BLUE.stroke_width(2))),
            )
            .map_err(|e| e.to_string())?;
        legend.push(("fold / grazing (located)".into(), Mark::Cross(BLUE)));
        let fold_colour = RGBColor(120, 0, 160);
        let (mut fold_labelled, mut grazing_labelled) = (false, false);
        for c in curves {
            let pts = c.points.iter().map(|q| (q.omega, q.p));
            if c.kind == "fold" {
                chart
                    .draw_series(DashedLineSeries::new(pts, 7, 4, fold_colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
                if !fold_labelled {
                    fold_labelled = true;
                    legend.push(("fold (jump) curves".into(), Mark::Line { colour: fold_colour, dashed: true }));
                }
            } else {
                chart.draw_series(LineSeries::new(pts, BLACK.stroke_width(2))).map_err(|e| e.to_string())?;
                if !grazing_labelled {
                    grazing_labelled = true;
                    legend.push(("grazing curves (x_min = +-b)".into(), Mark::Line { colour: BLACK, dashed: false }));
                }
            }
        }
        for (r, label) in [
            (None, "no stable period-1 response"),
            (Some(ihbm::Regime::NoImpact), "worst: no impact"),
            (Some(ihbm::Regime::SingleSided), "worst: single-sided"),
            (Some(ihbm::Regime::DoubleSided), "worst: double-sided"),
        ] {
            legend.push((label.into(), Mark::Square(colour(r))));
        }
        legend_strip(&strip, &legend)?;
        canvas.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Runs of equal stability of one value along a generic curve.
fn model_segments(
    points: &[ihbm::mdof_frc::ModelCurvePoint],
    value: impl Fn(&ihbm::mdof_frc::ModelCurvePoint) -> f64,
) -> Vec<(bool, Vec<(f64, f64)>)> {
    let mut out: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    for p in points {
        let xy = (p.lambda, value(p));
        match out.last_mut() {
            Some((s, pts)) if *s == p.stable => pts.push(xy),
            Some((_, pts)) => {
                let last = *pts.last().expect("non-empty");
                out.push((p.stable, vec![last, xy]));
            }
            None => out.push((p.stable, vec![xy])),
        }
    }
    out
}

/// RK45 sweep points `(omega, u_max per element, u_min per element)`, up and down.
pub type ModelSweep<'a> = (&'a [(f64, Vec<f64>, Vec<f64>)], &'a [(f64, Vec<f64>, Vec<f64>)]);

/// One panel per element: `u_max`, `u_min` against the continuation parameter
/// (stable solid, unstable dashed), the lines `u = ±b_e`, the events (fold
/// black, period doubling magenta, Neimark-Sacker cyan, this element's
/// grazing green) and optional RK45 sweep points.
pub fn elements_svg(
    model: &gearmodel::Model,
    branches: &[ihbm::mdof_frc::ModelCurve],
    sweep: Option<ModelSweep<'_>>,
    title: &str,
    xlabel: &str,
) -> Result<String, String> {
    let ne = model.elements.len();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 260 * ne as u32 + 60)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((ne, 1));
        let all = || branches.iter().flat_map(|c| c.points.iter());
        let (lo, hi) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.lambda), b.max(p.lambda)));
        for (k, (panel, el)) in panels.iter().zip(&model.elements).enumerate() {
            let b = el.gap;
            let (mut ymin, mut ymax) = (-b * 1.2 - 1e-9, b * 1.2 + 1e-9);
            for p in all() {
                ymin = ymin.min(p.elements[k].u_min);
                ymax = ymax.max(p.elements[k].u_max);
            }
            let pad = 0.08 * (ymax - ymin);
            let mut chart = ChartBuilder::on(panel)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .right_y_label_area_size(10)
                .build_cartesian_2d(lo..hi, (ymin - pad)..(ymax + pad))
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(xlabel)
                .y_desc(format!("u ({})", el.name))
                .draw()
                .map_err(|e| e.to_string())?;
            if el.has_gap() {
                for lvl in [b, -b] {
                    chart
                        .draw_series(LineSeries::new(vec![(lo, lvl), (hi, lvl)], BLACK.mix(0.4)))
                        .map_err(|e| e.to_string())?;
                }
            }
            for (which, color) in [(0usize, BLUE), (1, RED)] {
                let value = move |p: &ihbm::mdof_frc::ModelCurvePoint| {
                    if which == 0 {
                        p.elements[k].u_max
                    } else {
                        p.elements[k].u_min
                    }
                };
                for (stable, pts) in branches.iter().flat_map(|c| model_segments(&c.points, value)) {
                    if stable {
                        chart.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(|e| e.to_string())?;
                    } else {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(1)))
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
            for e in branches.iter().flat_map(|c| c.events.iter()) {
                use ihbm::mdof_frc::ModelEventKind as K;
                let (y, colour) = match e.kind {
                    K::Fold => (e.point.elements[k].u_max, BLACK),
                    K::PeriodDoubling => (e.point.elements[k].u_max, MAGENTA),
                    K::NeimarkSacker => (e.point.elements[k].u_max, CYAN),
                    K::Grazing if e.element.as_deref() == Some(el.name.as_str()) => (
                        if e.detail.starts_with("u_min") {
                            e.point.elements[k].u_min
                        } else {
                            e.point.elements[k].u_max
                        },
                        GREEN,
                    ),
                    K::Grazing => continue,
                };
                chart
                    .draw_series(std::iter::once(Circle::new((e.point.lambda, y), 5, colour.filled())))
                    .map_err(|e| e.to_string())?;
            }
            if let Some((up, down)) = sweep {
                for (pts, color) in [(up, RGBColor(0, 150, 0)), (down, RGBColor(200, 120, 0))] {
                    chart
                        .draw_series(pts.iter().flat_map(|(w, mx, mn)| {
                            [Cross::new((*w, mx[k]), 3, color), Cross::new((*w, mn[k]), 3, color)]
                        }))
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The regime colour of an element cell (grey: no stable period-1 response).
fn element_colour(r: Option<ihbm::mdof::ElementRegime>) -> RGBColor {
    use ihbm::mdof::ElementRegime as R;
    match r {
        None => RGBColor(220, 220, 220),
        Some(R::NoContactLoss) => RGBColor(120, 200, 120),
        Some(R::SingleSided) => RGBColor(250, 210, 90),
        Some(R::DoubleSided) => RGBColor(220, 80, 70),
        Some(R::NoContact) => RGBColor(110, 150, 220),
    }
}

/// A generic design map: one panel per element (the worst regime of its
/// stable responses in each cell) and one for the worst over the elements;
/// `cells[row][column] = (stable count, worst regime per element)`. Each
/// element's panel carries its located grazing points (crosses) and grazing
/// curves (solid) and every fold point and curve (dashed); the last panel all of them.
pub fn element_map_svg(
    title: &str,
    pname: &str,
    (ws, ps): (&[f64], &[f64]),
    cells: &[&crate::generic::MapRow],
    names: &[String],
    (boundary, curves): (&[ihbm::map_row::BoundaryPoint], &[ihbm::map_row::BoundaryCurve]),
) -> Result<String, String> {
    use ihbm::mdof::ElementRegime as R;
    let panels = names.len() + 1;
    let cols = if panels > 2 { 2 } else { 1 };
    let prow = panels.div_ceil(cols);
    let mut svg = String::new();
    {
        // three legend rows below the panels
        let canvas =
            SVGBackend::with_string(&mut svg, (560 * cols as u32, 380 * prow as u32 + 130)).into_drawing_area();
        canvas.fill(&WHITE).map_err(|e| e.to_string())?;
        let (root, strip) = canvas.split_vertically(380 * prow as u32 + 40);
        let root = root.titled(title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (dw, dp) = (step(ws), step(ps));
        let (wlo, whi) = (ws[0] - dw / 2.0, ws[ws.len() - 1] + dw / 2.0);
        let (plo, phi) = (ps[0].min(ps[ps.len() - 1]) - dp.abs() / 2.0, ps[0].max(ps[ps.len() - 1]) + dp.abs() / 2.0);
        for (k, panel) in root.split_evenly((prow, cols)).iter().enumerate().take(panels) {
            let label = names.get(k).map_or("worst over the elements".to_string(), |n| format!("element {n}"));
            let mut chart = ChartBuilder::on(panel)
                .caption(label, ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(wlo..whi, plo..phi)
                .map_err(|e| e.to_string())?;
            chart.configure_mesh().disable_mesh().x_desc("Omega").y_desc(pname).draw().map_err(|e| e.to_string())?;
            let rects = cells.iter().zip(ps).flat_map(|(row, p)| {
                row.iter().zip(ws).map(move |((_, worst), w)| {
                    let r = if k < worst.len() { worst[k] } else { worst.iter().flatten().max().copied() };
                    let (x0, y0) = (w - dw / 2.0, p - dp / 2.0);
                    Rectangle::new([(x0, y0), (x0 + dw, y0 + dp)], element_colour(r).filled())
                })
            });
            chart.draw_series(rects).map_err(|e| e.to_string())?;
            let mine = |kind: &str, element: &Option<String>| {
                kind == "fold" || names.get(k).is_none_or(|n| element.as_deref() == Some(n.as_str()))
            };
            let crosses = boundary.iter().filter(|b| mine(&b.kind, &b.element));
            chart
                .draw_series(crosses.map(|b| Cross::new((b.omega, b.p), 4, BLUE.stroke_width(2))))
                .map_err(|e| e.to_string())?;
            for c in curves.iter().filter(|c| mine(c.kind, &c.element)) {
                let pts = c.points.iter().map(|q| (q.omega, q.p));
                if c.kind == "fold" {
                    let dashed = DashedLineSeries::new(pts, 7, 4, RGBColor(120, 0, 160).stroke_width(2));
                    chart.draw_series(dashed).map_err(|e| e.to_string())?;
                } else {
                    chart.draw_series(LineSeries::new(pts, BLACK.stroke_width(2))).map_err(|e| e.to_string())?;
                }
            }
        }
        let mut legend: Vec<(String, Mark)> = vec![
            ("fold / grazing (located)".into(), Mark::Cross(BLUE)),
            ("fold (jump) curves".into(), Mark::Line { colour: RGBColor(120, 0, 160), dashed: true }),
            ("grazing curves (u = +-b)".into(), Mark::Line { colour: BLACK, dashed: false }),
        ];
        legend.extend(
            [
                (None, "no stable period-1 response"),
                (Some(R::NoContactLoss), "no contact loss"),
                (Some(R::SingleSided), "single-sided"),
                (Some(R::DoubleSided), "double-sided"),
                (Some(R::NoContact), "no contact"),
            ]
            .into_iter()
            .map(|(r, l)| (l.to_string(), Mark::Square(element_colour(r)))),
        );
        legend_strip(&strip, &legend)?;
        canvas.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Samples `(t, q, q')` of one coordinate over one orbit period.
pub type Trace = Vec<(f64, f64, f64)>;

/// Time history (left) and phase portrait (right) of every coordinate of
/// one orbit: the IHBM series as lines, the RK45 samples as crosses.
pub fn orbit_svg(title: &str, ihbm: &[Trace], rk45: &[Trace]) -> Result<String, String> {
    let n = ihbm.len();
    let mut svg = String::new();
    {
        let canvas = SVGBackend::with_string(&mut svg, (1000, 280 * n as u32 + 90)).into_drawing_area();
        canvas.fill(&WHITE).map_err(|e| e.to_string())?;
        let (root, strip) = canvas.split_vertically(280 * n as u32 + 50);
        let root = root.titled(title, ("sans-serif", 20)).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((n, 2));
        for (i, (ih, rk)) in ihbm.iter().zip(rk45).enumerate() {
            let all = || ih.iter().chain(rk.iter());
            let range = |f: &dyn Fn(&(f64, f64, f64)) -> f64| {
                let (a, b) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(f(s)), b.max(f(s))));
                let pad = 0.06 * (b - a).max(1e-9);
                (a - pad)..(b + pad)
            };
            let (tr, qr, vr) = (range(&|s| s.0), range(&|s| s.1), range(&|s| s.2));
            let blue = RGBColor(30, 90, 200);
            let orange = RGBColor(230, 120, 20);
            let mut left = ChartBuilder::on(&panels[2 * i])
                .margin(10)
                .x_label_area_size(32)
                .y_label_area_size(55)
                .build_cartesian_2d(tr, qr.clone())
                .map_err(|e| e.to_string())?;
            left.configure_mesh().x_desc("t").y_desc(format!("q{i}")).draw().map_err(|e| e.to_string())?;
            left.draw_series(LineSeries::new(ih.iter().map(|s| (s.0, s.1)), blue.stroke_width(2)))
                .map_err(|e| e.to_string())?;
            left.draw_series(rk.iter().map(|s| Cross::new((s.0, s.1), 3, orange))).map_err(|e| e.to_string())?;
            let mut right = ChartBuilder::on(&panels[2 * i + 1])
                .margin(10)
                .x_label_area_size(32)
                .y_label_area_size(55)
                .build_cartesian_2d(qr, vr)
                .map_err(|e| e.to_string())?;
            right
                .configure_mesh()
                .x_desc(format!("q{i}"))
                .y_desc(format!("q{i}'"))
                .draw()
                .map_err(|e| e.to_string())?;
            right
                .draw_series(LineSeries::new(ih.iter().map(|s| (s.1, s.2)), blue.stroke_width(2)))
                .map_err(|e| e.to_string())?;
            right.draw_series(rk.iter().map(|s| Cross::new((s.1, s.2), 3, orange))).map_err(|e| e.to_string())?;
        }
        let legend = [
            ("IHBM series".to_string(), Mark::Line { colour: RGBColor(30, 90, 200), dashed: false }),
            ("RK45 from the IHBM state at t = 0".to_string(), Mark::Cross(RGBColor(230, 120, 20))),
        ];
        legend_strip(&strip, &legend)?;
        canvas.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
