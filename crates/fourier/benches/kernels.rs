//! Root finding and interval-integral tables for N = 11, 64, 256.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fourier::roots::{RootFinder, RootOptions};
use fourier::{FourierSeries, TrigMoments};

fn series(n: usize) -> FourierSeries {
    // a gear-like response: mean 0.6, strong first harmonic, decaying spectrum
    let mut c = vec![0.0; 2 * n + 1];
    c[0] = 0.6;
    for k in 1..=n {
        c[k] = 1.5 / (k * k) as f64;
        c[n + k] = 0.4 / (k * k * k) as f64;
    }
    FourierSeries::from_coeffs(c).unwrap()
}

fn bench(c: &mut Criterion) {
    for n in [11usize, 64, 256] {
        let x = series(n);
        let mut finder = RootFinder::new(RootOptions::default());
        let mut out = Vec::new();
        c.bench_function(&format!("roots x = b, N = {n}"), |b| {
            b.iter(|| finder.find_into(black_box(x.view()), 1.0, &mut out))
        });
        c.bench_function(&format!("extrema, N = {n}"), |b| b.iter(|| black_box(x.view()).extrema()));
        let dim = 2 * n + 1;
        let mut m = TrigMoments::new(2 * n + 1);
        let mut gram = vec![0.0; dim * dim];
        let (mut cw, mut sw) = (vec![0.0; dim], vec![0.0; dim]);
        c.bench_function(&format!("moments + weighted Gram, 2 intervals, N = {n}"), |b| {
            b.iter(|| {
                m.clear();
                m.add_interval(0.3, 1.7, 1.0);
                m.add_interval(3.0, 5.9, 1.0);
                m.add_weighted_gram(0.05, 1, n, 1.0, &mut gram, dim, &mut cw, &mut sw);
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
