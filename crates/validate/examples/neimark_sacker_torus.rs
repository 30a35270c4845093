//! The closed invariant curve beyond a supercritical Neimark-Sacker point:
//! the IHBM branch of a two-mesh model (mesh1 losing contact once per period)
//! locates the point, RK45 settles slightly beyond it, and the stroboscopic
//! section is written as CSV and as an SVG/PNG figure.
//!
//! ```text
//! cargo run --release -p validate --example neimark_sacker_torus -- OUT_DIR
//! ```
//!
//! Writes `OUT_DIR/torus_section.csv` (`omega, k, q0, q1, q0', q1'` of every
//! section point), `OUT_DIR/torus_section.svg` and `.png`.

use gearmodel::{Model, ModelParam};
use gearsim::spectrum::poincare_section;
use gearsim::SimOptions;
use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{trace_model, ModelEventKind};
use plotters::style::RGBColor;
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use validate::plot_beyond::{cloud_svg, Axes, Dots};
use validate::png::png_from_svg;

/// Distances beyond the Neimark-Sacker frequency at which the section is taken.
const BEYOND: [f64; 2] = [2e-3, 4e-3];

/// The model of `tests/neimark_sacker.rs`: modes 1 and sqrt 3, mesh stiffness
/// variations a quarter period apart, transmission error 0.6 on mesh1.
fn torus_model() -> Model {
    gearmodel::reference::torus_2dof()
}

/// `(q, q')` at `t = 0` of a period-1 IHBM orbit with `harmonics` harmonics.
fn orbit_state(coeffs: &[f64], n: usize, harmonics: usize, omega: f64) -> Vec<f64> {
    validate::generic::state_at_zero(coeffs, n, harmonics, omega, 1)
}

fn run(out: &Path) -> Result<(), Box<dyn Error>> {
    std::fs::create_dir_all(out)?;
    let model = torus_model();
    let opts = CurveOptions { harmonics: 16, ..Default::default() };
    let curve = trace_model(&model, ModelParam::Omega, f64::NAN, 2.2, 2.5, None, &opts)?;
    let ns = curve
        .events
        .iter()
        .find(|e| e.kind == ModelEventKind::NeimarkSacker)
        .ok_or("no Neimark-Sacker point on the branch over 2.2 .. 2.5")?;
    let w_ns = ns.point.omega;
    let mut y0 = orbit_state(&ns.point.coeffs, 2, 16, w_ns);
    println!("Neimark-Sacker point at Omega = {w_ns:.6}; orbit (q0, q0') = ({:.5}, {:.5})", y0[0], y0[2]);
    y0[0] += 1e-3;
    let sim = SimOptions { rtol: 1e-10, atol: 1e-12, ..Default::default() };
    let mut csv = String::from("omega,k,q0,q1,dq0,dq1\n");
    let mut clouds = Vec::new();
    for d in BEYOND {
        let omega = w_ns + d;
        let section = poincare_section(&model, omega, &y0, 8000, 1000, sim)?;
        for (k, y) in section.points.iter().enumerate() {
            writeln!(csv, "{omega},{k},{},{},{},{}", y[0], y[1], y[2], y[3])?;
        }
        clouds.push((omega, section.points.iter().map(|y| (y[0], y[2])).collect::<Vec<_>>()));
    }
    std::fs::write(out.join("torus_section.csv"), csv)?;
    let labels: Vec<String> = clouds.iter().map(|(w, _)| format!("RK45 section, Omega = {w:.5}")).collect();
    let colours = [RGBColor(31, 119, 180), RGBColor(255, 127, 14)];
    let mut dots: Vec<Dots<'_>> = clouds
        .iter()
        .zip(&labels)
        .zip(colours)
        .map(|(((_, p), label), colour)| Dots { label, colour, points: p.clone(), size: 2 })
        .collect();
    let orbit_label = format!("IHBM orbit at the NS point (Omega = {w_ns:.5})");
    dots.push(Dots { label: &orbit_label, colour: RGBColor(0, 0, 0), points: vec![(y0[0] - 1e-3, y0[2])], size: 5 });
    let title = format!("Stroboscopic section beyond the Neimark-Sacker point (Omega_NS = {w_ns:.5})");
    let axes = Axes { title: &title, x: "q0(kT)", y: "q0'(kT)" };
    let svg = cloud_svg(&axes, &dots, &[])?;
    std::fs::write(out.join("torus_section.svg"), &svg)?;
    std::fs::write(out.join("torus_section.png"), png_from_svg(&svg)?)?;
    println!("wrote torus_section.csv, torus_section.svg, torus_section.png into {}", out.display());
    Ok(())
}

fn main() {
    let Some(out) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: neimark_sacker_torus OUT_DIR (the directory for the section CSV and figures)");
        std::process::exit(2);
    };
    if let Err(e) = run(&out) {
        eprintln!("neimark_sacker_torus: {e}");
        std::process::exit(1);
    }
}
