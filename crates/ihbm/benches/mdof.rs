//! The generic path: point solve and whole curve for n = 1, 2, 3 coordinates at
//! N = 11 and 32 (group `generic`), and the issue 19 items (group `issue19`):
//! the baseline spur curve through the generic path, the 3-DOF curve at N = 32,
//! and the kernels of one continuation point (evaluation, bare LU of the
//! bordered system, Floquet multipliers, element extrema).
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use gearmodel::Model;
use ihbm::dense::DenseLu;
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ModelHb, ModelSolveOptions};
use ihbm::mdof_floquet::floquet_multipliers;
use ihbm::mdof_frc::trace_model;
use ihbm::{GearParams, HbSystem, ModelParam, MonodromyOptions};

fn models() -> Vec<(usize, Model)> {
    let (two, three) = (gearmodel::reference::idler_2dof(), gearmodel::reference::rotor_3dof());
    vec![(1, GearParams::baseline().to_model()), (2, two), (3, three)]
}

fn generic(c: &mut Criterion) {
    let mut g = c.benchmark_group("generic");
    g.sample_size(10);
    for (n, m) in models() {
        for nh in [11usize, 32] {
            let so = ModelSolveOptions { harmonics: nh, ..Default::default() };
            g.bench_function(format!("point solve n = {n}, N = {nh}"), |b| {
                b.iter(|| solve_model(&m, black_box(1.5), None, &so))
            });
            let co = CurveOptions { harmonics: nh, ..Default::default() };
            g.bench_function(format!("curve Omega 0.5 .. 2.0, n = {n}, N = {nh}"), |b| {
                b.iter(|| trace_model(&m, ModelParam::Omega, f64::NAN, black_box(0.5), 2.0, None, &co).unwrap())
            });
        }
    }
    g.finish();
}

/// Kernels of one continuation point of `model` at `omega` (a point with contact loss).
fn kernels(c: &mut Criterion, label: &str, model: &Model, nh: usize, omega: f64) {
    let so = ModelSolveOptions { harmonics: nh, ..Default::default() };
    let point = solve_model(model, omega, None, &so).unwrap();
    let mut sys = ModelHb::new(model.clone(), nh, 1).unwrap();
    let dim = sys.dim();
    // two nearby iterates taken in turn, so no evaluation repeats the previous one
    let a0 = point.coeffs.clone();
    let a1: Vec<f64> = a0.iter().map(|v| v * (1.0 + 1e-9)).collect();
    let (mut r, mut jac, mut rl) = (vec![0.0; dim], vec![0.0; dim * dim], vec![0.0; dim]);
    let mut flip = false;
    c.bench_function(&format!("{label}: residual + Jacobian + dr/dOmega"), |b| {
        b.iter(|| {
            flip = !flip;
            let a = if flip { &a0 } else { &a1 };
            sys.evaluate(black_box(a), omega, &mut r, Some(&mut jac), Some(&mut rl)).unwrap()
        })
    });
    // the bordered system of the continuation corrector, order dim + 1
    let m = dim + 1;
    let mut big = vec![0.0; m * m];
    for j in 0..dim {
        big[j * m..j * m + dim].copy_from_slice(&jac[j * dim..(j + 1) * dim]);
        big[j * m + dim] = 1.0 / (1.0 + j as f64);
    }
    big[dim * m..dim * m + dim].copy_from_slice(&rl);
    big[dim * m + dim] = 1.0;
    let mut lu = DenseLu::new(m);
    let rhs: Vec<f64> = (0..m).map(|i| 1.0 + i as f64).collect();
    let mut x = rhs.clone();
    c.bench_function(&format!("{label}: bare LU solve, order {m}"), |b| {
        b.iter(|| {
            x.copy_from_slice(&rhs);
            lu.solve(black_box(&big), &mut x, 1e-15).unwrap()
        })
    });
    let model = &model.clone().validated().unwrap();
    let ivs: Vec<&[backlash::ContactInterval]> = point.elements.iter().map(|e| e.intervals.as_slice()).collect();
    c.bench_function(&format!("{label}: Floquet multipliers"), |b| {
        b.iter(|| floquet_multipliers(model, black_box(omega), 1, &ivs, MonodromyOptions::default()).unwrap())
    });
    // the roots of element 0 at both levels: the certified finder on every
    // call, against tracking between two iterates 1e-9 apart (docs/theory.md 3.9.8)
    let e0 = &point.elements[0];
    let gap = model.elements[0].gap;
    let u0 = e0.deflection.clone();
    let u1: Vec<f64> = u0.iter().map(|v| v * (1.0 + 1e-9)).collect();
    let mut finder = fourier::roots::RootFinder::default();
    let mut roots = Vec::new();
    c.bench_function(&format!("{label}: roots of u_0 = +-b, certified finder"), |b| {
        b.iter(|| {
            flip = !flip;
            let u = fourier::SeriesView::new(if flip { &u0 } else { &u1 }).unwrap();
            finder.find_into(black_box(u), gap, &mut roots);
            finder.find_into(black_box(u), -gap, &mut roots);
        })
    });
    let mut trackers = [fourier::roots::RootTracker::default(), fourier::roots::RootTracker::default()];
    c.bench_function(&format!("{label}: roots of u_0 = +-b, tracked"), |b| {
        b.iter(|| {
            flip = !flip;
            let u = fourier::SeriesView::new(if flip { &u0 } else { &u1 }).unwrap();
            trackers[0].find_into(black_box(u), gap, &mut roots);
            trackers[1].find_into(black_box(u), -gap, &mut roots);
        })
    });
    let tracked: u64 = trackers.iter().map(|t| t.stats.tracked).sum();
    let certified: u64 = trackers.iter().map(|t| t.stats.certified).sum();
    if tracked + certified > 0 {
        println!("{label}: tracked {tracked} of {} root calls", tracked + certified);
    }
    c.bench_function(&format!("{label}: element extrema"), |b| {
        b.iter(|| {
            point
                .elements
                .iter()
                .map(|e| fourier::SeriesView::new(black_box(&e.deflection)).unwrap().extrema().max)
                .sum::<f64>()
        })
    });
}

fn issue19(c: &mut Criterion) {
    let spur = GearParams::baseline().to_model();
    let rotor = models().remove(2).1;
    kernels(c, "spur pair N = 11", &spur, 11, 1.0);
    kernels(c, "3-DOF N = 32", &rotor, 32, 1.3);
    let mut g = c.benchmark_group("issue19");
    g.sample_size(10);
    let co = CurveOptions::default();
    g.bench_function("baseline curve Omega 0.2 .. 2.0, spur pair as a generic model, N = 11", |b| {
        b.iter(|| trace_model(&spur, ModelParam::Omega, f64::NAN, black_box(0.2), 2.0, None, &co).unwrap())
    });
    let co = CurveOptions { harmonics: 32, ..Default::default() };
    g.bench_function("3-DOF curve Omega 0.5 .. 2.0, N = 32", |b| {
        b.iter(|| trace_model(&rotor, ModelParam::Omega, f64::NAN, black_box(0.5), 2.0, None, &co).unwrap())
    });
    g.finish();
}

criterion_group!(benches, generic, issue19);
criterion_main!(benches);
