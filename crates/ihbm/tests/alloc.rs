//! The two kernels of a Newton iteration do not allocate once warm: a counting
//! global allocator around ten repetitions of the system evaluation (residual,
//! Jacobian and parameter derivative into caller buffers) followed by the dense
//! LU solve. Only these two calls are measured: `NewtonSolver::solve` as a
//! whole, a continuation step and the `fold.rs` extended system are not, and
//! this test says nothing about them.

use ihbm::{GearHb, GearParams, HbSystem, NewtonOptions, NewtonSolver, Parameter};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn warm_evaluation_and_lu_solve_do_not_allocate() {
    let p = GearParams::baseline();
    for (param, lambda) in [(Parameter::Omega, 1.0), (Parameter::Mu, 0.2), (Parameter::Eps, 0.05)] {
        let n = 11;
        let dim = 2 * n + 1;
        let mut sys = GearHb::new(p.clone(), n, 1).unwrap();
        sys.set_parameter(param, 1.0);
        let mut a = ihbm::linear_guess(&p, 1.0, n, 1).unwrap();
        let mut newton = NewtonSolver::new(dim, NewtonOptions::default());
        newton.solve(&mut sys, &mut a, lambda).unwrap(); // warm-up: the system's scratch buffers grow here
        let (mut r, mut jac, mut dl) = (vec![0.0; dim], vec![0.0; dim * dim], vec![0.0; dim]);
        let mut lu = ihbm::dense::DenseLu::new(dim);
        sys.evaluate(&a, lambda, &mut r, Some(&mut jac), Some(&mut dl)).unwrap();
        let before = ALLOCS.load(Ordering::Relaxed);
        for _ in 0..10 {
            sys.evaluate(&a, lambda, &mut r, Some(&mut jac), Some(&mut dl)).unwrap();
            lu.solve(&jac, &mut r, 1e-14).unwrap();
        }
        let during = ALLOCS.load(Ordering::Relaxed) - before;
        assert_eq!(during, 0, "{param:?}: {during} allocations in 10 warm evaluations + LU solves");
    }
}
