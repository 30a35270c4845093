//! AFT residual error against the exact closed form as the sample count K grows.
//!
//! `cargo run --release -p ihbm --example aft`
use ihbm::{solve_point, Assembly, GearHb, GearParams, HbSystem, SolveOptions};
fn main() {
    let p = GearParams::baseline();
    for n in [11usize, 64] {
        let a = solve_point(&p, 1.0, &SolveOptions { harmonics: n, ..Default::default() }).unwrap().solution.coeffs;
        let dim = 2 * n + 1;
        let mut r0 = vec![0.0; dim];
        GearHb::new(p.clone(), n, 1).unwrap().evaluate(&a, 1.0, &mut r0, None, None).unwrap();
        let mut prev: Option<f64> = None;
        for k in [64usize, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768] {
            let mut s = GearHb::new(p.clone(), n, 1).unwrap().with_assembly(Assembly::Aft { samples: k.max(2 * dim) });
            let mut r = vec![0.0; dim];
            s.evaluate(&a, 1.0, &mut r, None, None).unwrap();
            let e = r.iter().zip(&r0).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            let rate = prev.map(|p| (p / e).log2()).unwrap_or(f64::NAN);
            println!("N {n:>3} K {k:>6}: max |r_AFT - r_exact| = {e:.3e}   local order {rate:.2}");
            prev = Some(e);
        }
    }
}
