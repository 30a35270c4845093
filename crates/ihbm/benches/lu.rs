//! `DenseLu` (its own unblocked LU up to `dense::SMALL_ORDER`, faer's above)
//! against faer's partial-pivot LU called directly, factor and solve of one
//! right-hand side, at orders the harmonic-balance systems have: below
//! `SMALL_ORDER` the two factorisations side by side, above it `DenseLu`'s
//! checks on top of faer (BENCHMARKS.md, fourteenth pass, has the unblocked
//! LU beyond `SMALL_ORDER` too, from a timing loop that is not kept).
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{MatMut, MatRef, Par};
use ihbm::dense::DenseLu;

/// A random `n x n` matrix (column-major), diagonally dominant enough to be
/// well conditioned at every order here: entries in `[-0.5, 0.5)` plus
/// `3 + sqrt(n)` on the diagonal.
fn matrix(n: usize) -> Vec<f64> {
    let mut state = 11u64;
    (0..n * n)
        .map(|k| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                + if k % (n + 1) == 0 { 3.0 + (n as f64).sqrt() } else { 0.0 }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for n in [24usize, 47, 70, 80, 93, 140] {
        let a = matrix(n);
        let mut lu = DenseLu::new(n);
        let mut x = vec![1.0; n];
        c.bench_function(&format!("DenseLu factor + solve, order {n}"), |b| {
            b.iter(|| {
                x.iter_mut().for_each(|v| *v = 1.0);
                lu.solve(black_box(&a), &mut x, 1e-15).unwrap();
            })
        });
        let (mut f, mut perm, mut perm_inv) = (a.clone(), vec![0usize; n], vec![0usize; n]);
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        let mut mem = MemBuffer::new(req);
        c.bench_function(&format!("faer LU factor + solve, order {n}"), |b| {
            b.iter(|| {
                f.copy_from_slice(black_box(&a));
                let m = MatMut::from_column_major_slice_mut(&mut f, n, n);
                factor::lu_in_place(m, &mut perm, &mut perm_inv, Par::Seq, MemStack::new(&mut mem), Default::default());
                x.iter_mut().for_each(|v| *v = 1.0);
                let l = MatRef::from_column_major_slice(&f, n, n);
                let p = PermRef::new_checked(&perm, &perm_inv, n);
                let xm = MatMut::from_column_major_slice_mut(&mut x, n, 1);
                solve::solve_in_place(l, l, p, xm, Par::Seq, MemStack::new(&mut mem));
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
