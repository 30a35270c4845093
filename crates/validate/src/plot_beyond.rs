//! SVG plots of the beyond-periodic studies: point clouds with lines over
//! them (bifurcation diagrams with the IHBM branch, Poincare sections, phase
//! portraits, spectra) and basin images.

use plotters::prelude::*;

/// A set of points drawn as dots.
pub struct Dots<'a> {
    pub label: &'a str,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub size: u32,
}

/// A polyline, solid or dashed.
pub struct Line<'a> {
    pub label: &'a str,
    pub colour: RGBColor,
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
}

/// Axis labels and title of a plot.
pub struct Axes<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
}

fn bounds<'a>(all: impl Iterator<Item = &'a (f64, f64)>) -> Option<((f64, f64), (f64, f64))> {
    let mut b = ((f64::INFINITY, f64::NEG_INFINITY), (f64::INFINITY, f64::NEG_INFINITY));
    for &(x, y) in all.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        b = ((b.0 .0.min(x), b.0 .1.max(x)), (b.1 .0.min(y), b.1 .1.max(y)));
    }
    let pad = |(lo, hi): (f64, f64)| {
        let d = (hi - lo).abs().max(1e-9 * (1.0 + lo.abs()));
        (lo - 0.04 * d, hi + 0.04 * d)
    };
    b.0 .0.is_finite().then(|| (pad(b.0), pad(b.1)))
}

/// Dots and lines on one pair of axes, with a legend below the plot area
/// (outside the data) naming every labelled series.
pub fn cloud_svg(axes: &Axes<'_>, dots: &[Dots<'_>], lines: &[Line<'_>]) -> Result<String, String> {
    let all = dots.iter().flat_map(|d| d.points.iter()).chain(lines.iter().flat_map(|l| l.points.iter()));
    let ((x0, x1), (y0, y1)) = bounds(all).ok_or("nothing to plot")?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, legend) = root.split_vertically(640);
        let mut chart = ChartBuilder::on(&plot)
            .caption(axes.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(axes.x).y_desc(axes.y).draw().map_err(|e| e.to_string())?;
        for d in dots {
            let c = d.colour;
            chart
                .draw_series(d.points.iter().map(|p| Circle::new(*p, d.size, c.mix(0.7).filled())))
                .map_err(|e| e.to_string())?;
        }
        for l in lines {
            let style = l.colour.stroke_width(2);
            if l.dashed {
                chart.draw_series(DashedLineSeries::new(l.points.clone(), 6, 4, style)).map_err(|e| e.to_string())?;
            } else {
                chart.draw_series(LineSeries::new(l.points.clone(), style)).map_err(|e| e.to_string())?;
            }
        }
        draw_legend(&legend, dots, lines)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
pub enum Mark {
    Line { colour: RGBColor, dashed: bool },
    Dot(RGBColor),
    Cross(RGBColor),
    Triangle(RGBColor),
    Square(RGBColor),
}

/// Legend entries (each label once, in order) in rows of their own strip
/// under the plot, so no entry hides data.
pub fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, Mark)],
) -> Result<(), String> {
    let width = area.dim_in_pixel().0 as i32;
    let font = ("sans-serif", 15).into_font();
    let (mut x, mut y) = (60, 18);
    let mut seen: Vec<&str> = Vec::new();
    for (label, mark) in entries {
        if label.is_empty() || seen.contains(&label.as_str()) {
            continue;
        }
        seen.push(label);
        let w = 44 + 9 * label.chars().count() as i32;
        if x + w > width - 20 && x > 60 {
            (x, y) = (60, y + 24);
        }
        draw_mark(area, *mark, x, y).map_err(|e| e.to_string())?;
        area.draw(&Text::new(label.clone(), (x + 28, y - 8), font.clone())).map_err(|e| e.to_string())?;
        x += w;
    }
    Ok(())
}

fn draw_mark<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    mark: Mark,
    x: i32,
    y: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match mark {
        Mark::Line { colour, dashed: false } => {
            area.draw(&PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2)))
        }
        Mark::Line { colour, dashed: true } => {
            area.draw(&PathElement::new(vec![(x, y), (x + 8, y)], colour.stroke_width(2)))?;
            area.draw(&PathElement::new(vec![(x + 14, y), (x + 22, y)], colour.stroke_width(2)))
        }
        Mark::Dot(c) => area.draw(&Circle::new((x + 10, y), 4, c.filled())),
        Mark::Cross(c) => area.draw(&Cross::new((x + 10, y), 4, c)),
        Mark::Triangle(c) => area.draw(&TriangleMarker::new((x + 10, y), 6, c.filled())),
        Mark::Square(c) => area.draw(&Rectangle::new([(x + 3, y - 6), (x + 17, y + 6)], c.filled())),
    }
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    dots: &[Dots<'_>],
    lines: &[Line<'_>],
) -> Result<(), String> {
    let entries: Vec<(String, Mark)> = dots
        .iter()
        .map(|d| (d.label.to_string(), Mark::Dot(d.colour)))
        .chain(lines.iter().map(|l| (l.label.to_string(), Mark::Line { colour: l.colour, dashed: l.dashed })))
        .collect();
    legend_strip(area, &entries)
}

/// A basin image: cell `(row, column)` of `ids` at `(xs[column], vs[row])`
/// coloured by its attractor (`-1`, not settled, grey), `marks` (stroboscopic
/// points of the IHBM orbits: filled stable, hollow unstable) drawn over it.
pub fn basins_svg(
    axes: &Axes<'_>,
    xs: &[f64],
    vs: &[f64],
    ids: &[Vec<i64>],
    labels: &[String],
    marks: &[(f64, f64, bool)],
) -> Result<String, String> {
    let (dx, dv) = (step(xs), step(vs));
    let (x0, x1) = (xs[0] - dx / 2.0, xs[xs.len() - 1] + dx / 2.0);
    let (v0, v1) = (vs[0] - dv / 2.0, vs[vs.len() - 1] + dv / 2.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, legend) = root.split_vertically(760);
        let mut chart = ChartBuilder::on(&plot)
            .caption(axes.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, v0..v1)
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().disable_mesh().x_desc(axes.x).y_desc(axes.y).draw().map_err(|e| e.to_string())?;
        let cells = ids.iter().enumerate().flat_map(|(r, row)| row.iter().enumerate().map(move |(c, id)| (r, c, *id)));
        chart
            .draw_series(cells.map(|(r, c, id)| {
                let (x, v) = (xs[c], vs[r]);
                Rectangle::new([(x - dx / 2.0, v - dv / 2.0), (x + dx / 2.0, v + dv / 2.0)], palette(id).filled())
            }))
            .map_err(|e| e.to_string())?;
        for &(x, v, stable) in marks {
            let style = if stable { BLACK.filled() } else { BLACK.stroke_width(2) };
            chart.draw_series(std::iter::once(Circle::new((x, v), 6, style))).map_err(|e| e.to_string())?;
        }
        let mut entries: Vec<Dots<'_>> = labels
            .iter()
            .enumerate()
            .map(|(i, l)| Dots { label: l.as_str(), colour: palette(i as i64), points: vec![], size: 4 })
            .collect();
        entries.push(Dots {
            label: "IHBM orbit (filled stable, hollow unstable)",
            colour: BLACK,
            points: vec![],
            size: 4,
        });
        draw_legend(&legend, &entries, &[])?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn step(nodes: &[f64]) -> f64 {
    match nodes {
        [a, b, ..] => b - a,
        _ => 1.0,
    }
}

/// Attractor colours; grey for cells that did not settle.
pub fn palette(id: i64) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(70, 130, 200),
        RGBColor(230, 150, 50),
        RGBColor(90, 180, 90),
        RGBColor(200, 70, 70),
        RGBColor(150, 100, 190),
        RGBColor(140, 90, 60),
        RGBColor(220, 120, 180),
        RGBColor(100, 190, 190),
    ];
    if id < 0 {
        RGBColor(200, 200, 200)
    } else {
        COLOURS[id as usize % COLOURS.len()]
    }
}
