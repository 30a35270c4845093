//! The generic path: point solve and whole curve for n = 1, 2, 3 coordinates at N = 11 and 32.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use gearmodel::{Element, Model, StiffnessHarmonic};
use ihbm::frc::CurveOptions;
use ihbm::mdof::{solve_model, ModelSolveOptions};
use ihbm::mdof_frc::trace_model;
use ihbm::{GearParams, ModelParam};

fn element(name: &str, w: Vec<f64>, gap: f64, eps: f64, phase: f64) -> Element {
    Element {
        name: name.into(),
        direction: w,
        stiffness: 1.0,
        gap,
        damping: 0.02,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps, phase }],
        ste: vec![],
    }
}

fn models() -> Vec<(usize, Model)> {
    let two = Model {
        mass: vec![vec![2.0 / 3.0, 1.0 / 3.0], vec![1.0 / 3.0, 2.0 / 3.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.6, 0.6],
        forcing: vec![],
        elements: vec![
            element("mesh1", vec![1.0, 0.0], 1.0, 0.1, 0.0),
            element("mesh2", vec![0.0, 1.0], 1.0, 0.1, 1.0),
        ],
        spur_mu: None,
    };
    let three = Model {
        mass: vec![vec![1.5, 0.0, 0.0], vec![0.0, 3.0, 0.0], vec![0.0, 0.0, 1.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.0, 0.0, 0.05],
        forcing: vec![],
        elements: vec![
            element("bearing_p", vec![1.0, 0.0, 0.0], 0.4, 0.0, 0.0),
            element("bearing_g", vec![0.0, 1.0, 0.0], 0.4, 0.0, 0.0),
            element("mesh", vec![1.0, -1.0, 1.0], 1.0, 0.1, 0.0),
        ],
        spur_mu: None,
    };
    vec![(1, GearParams::baseline().to_model()), (2, two), (3, three)]
}

fn bench(c: &mut Criterion) {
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

criterion_group!(benches, bench);
criterion_main!(benches);
