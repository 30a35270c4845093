//! One forcing period of the gear ODE with event restarts, and shooting.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use gearmodel::GearParams;
use gearsim::{GearOde, GearSim, SimOptions};

fn bench(c: &mut Criterion) {
    let p = GearParams::baseline();
    let omega = 1.0;
    let t = std::f64::consts::TAU / omega;
    for rtol in [1e-8, 1e-12] {
        let mut sim =
            GearSim::new(GearOde::new(p.clone(), omega), SimOptions { rtol, atol: rtol, ..Default::default() })
                .unwrap();
        c.bench_function(&format!("RK45 one period with event restarts, rtol {rtol:e}"), |b| {
            b.iter(|| sim.run(0.0, black_box(&[3.09, 0.0]), t, 0.0, &[]).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
