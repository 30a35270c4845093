//! One evaluation (closed form vs AFT), one Newton iteration, one converged solve, Floquet.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ihbm::{floquet_multipliers, solve_point, Assembly, GearHb, GearParams, HbSystem, MonodromyOptions, SolveOptions};

fn bench(c: &mut Criterion) {
    let p = GearParams::baseline();
    for n in [11usize, 64] {
        let sol = solve_point(&p, 1.0, &SolveOptions { harmonics: n, ..Default::default() }).unwrap().solution;
        let dim = 2 * n + 1;
        let (mut r, mut jac) = (vec![0.0; dim], vec![0.0; dim * dim]);
        let mut exact = GearHb::new(p.clone(), n, 1).unwrap();
        c.bench_function(&format!("closed-form residual + Jacobian, N = {n}"), |b| {
            b.iter(|| exact.evaluate(black_box(&sol.coeffs), 1.0, &mut r, Some(&mut jac), None).unwrap())
        });
        let mut aft = GearHb::new(p.clone(), n, 1).unwrap().with_assembly(Assembly::Aft { samples: 16384 });
        c.bench_function(&format!("AFT (K = 16384, equal 1e-8 accuracy) residual + Jacobian, N = {n}"), |b| {
            b.iter(|| aft.evaluate(black_box(&sol.coeffs), 1.0, &mut r, Some(&mut jac), None).unwrap())
        });
        let mut lu = ihbm::dense::DenseLu::new(dim);
        c.bench_function(&format!("one Newton iteration (evaluate + LU), N = {n}"), |b| {
            b.iter(|| {
                exact.evaluate(black_box(&sol.coeffs), 1.0, &mut r, Some(&mut jac), None).unwrap();
                lu.solve(&jac, &mut r, 1e-14).unwrap();
            })
        });
        // the evaluation at a fixed point leaves r = residual, jac = Jacobian (finite)
        exact.evaluate(&sol.coeffs, 1.0, &mut r, Some(&mut jac), None).unwrap();
        let rhs = r.clone();
        c.bench_function(&format!("bare {dim}x{dim} LU solve"), |b| {
            b.iter(|| {
                r.copy_from_slice(&rhs);
                lu.solve(black_box(&jac), &mut r, 1e-14).unwrap()
            })
        });
        c.bench_function(&format!("converged solve from the linear guess, N = {n}"), |b| {
            b.iter(|| solve_point(&p, black_box(1.0), &SolveOptions { harmonics: n, ..Default::default() }).unwrap())
        });
        c.bench_function(&format!("Floquet multipliers (monodromy), N = {n}"), |b| {
            b.iter(|| floquet_multipliers(&p, 1.0, 1, black_box(&sol.intervals), MonodromyOptions::default()))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
