//! The generic model's ODE, event-driven simulation, steady state and shooting:
//! against the spur-pair code for the spur pair, block by block for uncoupled
//! copies, Liouville for a 2-DOF model with contact loss in both elements, and
//! the variational equation against finite differences of the flow.

use backlash::ContactState;
use gearmodel::{Element, GearParams, Model, SteHarmonic, StiffnessHarmonic};
use gearsim::linalg::determinant;
use gearsim::model_ode::with_identity;
use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
use gearsim::sim::SimOptions;
use gearsim::{shoot_model, steady_state_model, GearOde, GearSim, ModelOde, ModelSim, OdeSystem};
use std::f64::consts::TAU;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1.0)
}

/// Distance from `z` to the nearest of `set`.
fn nearest(z: (f64, f64), set: &[(f64, f64)]) -> f64 {
    set.iter().map(|w| (z.0 - w.0).hypot(z.1 - w.1)).fold(f64::INFINITY, f64::min)
}

/// The right-hand sides agree at arbitrary states in every contact state.
#[test]
fn spur_pair_field_equals_gear_ode() {
    let p = GearParams::baseline();
    for omega in [0.5, 1.0, 1.6] {
        let mut a = GearOde::new(p.clone(), omega);
        let mut b = ModelOde::new(p.to_model(), omega).unwrap();
        a.variational = true;
        b.variational = true;
        for (k, x) in [-2.3, -1.0, -0.4, 0.0, 0.7, 1.0, 2.9].into_iter().enumerate() {
            let t = 0.37 * k as f64;
            let y = [x, 0.3 - 0.1 * k as f64, 1.0, -0.5, 0.25, 2.0];
            let (mut da, mut db) = ([0.0; 6], [0.0; 6]);
            a.rhs(t, &y, &mut da);
            b.rhs(t, &y, &mut db);
            for i in 0..6 {
                assert!(rel(da[i], db[i]) < 1e-14, "omega {omega} x {x} entry {i}: {da:?} vs {db:?}");
            }
        }
    }
}

/// (a) Five forcing periods from the static equilibrium with event restarts:
/// the same end state to 1e-12 relative, the same switches and extrema.
#[test]
fn spur_pair_simulation_equals_gear_sim() {
    let p = GearParams::baseline();
    for omega in [0.5, 1.0, 1.6] {
        let t1 = 5.0 * TAU / omega;
        let y0 = [p.backlash + p.f0, 0.0];
        let mut gs = GearSim::new(GearOde::new(p.clone(), omega), SimOptions::default()).unwrap();
        let a = gs.run(0.0, &y0, t1, 0.0, &[]).unwrap();
        let mut ms = ModelSim::new(ModelOde::new(p.to_model(), omega).unwrap(), SimOptions::default());
        let b = ms.run(0.0, &y0, t1, 0.0).unwrap();
        for i in 0..2 {
            assert!(rel(a.y[i], b.y[i]) < 1e-12, "omega {omega}: {:?} vs {:?}", a.y, b.y);
        }
        assert_eq!(a.switches, b.switches, "omega {omega}");
        assert!(rel(a.x_max, b.u_max[0]) < 1e-12 && rel(a.x_min, b.u_min[0]) < 1e-12, "omega {omega}");
        assert!(rel(a.x_max, b.q_max[0]) < 1e-12 && rel(a.x_min, b.q_min[0]) < 1e-12, "omega {omega}");
    }
    // the transient at 1.0 loses contact, so the comparison covers the switching
    let mut ms = ModelSim::new(ModelOde::new(p.to_model(), 1.0).unwrap(), SimOptions::default());
    assert!(ms.run(0.0, &[1.9, 0.0], 5.0 * TAU, 0.0).unwrap().switches > 0);
}

/// (a) Shooting through the generic model gives the spur pair's orbit,
/// extrema and multipliers to 1e-9.
#[test]
fn spur_pair_shooting_equals_gear_shooting() {
    let p = GearParams::baseline();
    let so = ShootingOptions::default();
    for omega in [0.5, 1.0, 1.6] {
        let st = steady_state(&p, omega, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).unwrap();
        let a = shoot(&p, omega, 1, st.y, &so).unwrap();
        let b = shoot_model(&p.to_model(), omega, 1, &st.y, &so).unwrap();
        assert!((a.x_max - b.u_max[0]).abs() < 1e-9 && (a.x_min - b.u_min[0]).abs() < 1e-9, "omega {omega}");
        assert!((a.x_max - b.q_max[0]).abs() < 1e-9 && (a.x_min - b.q_min[0]).abs() < 1e-9, "omega {omega}");
        assert_eq!(b.multipliers.len(), 2);
        for (x, y) in a.multipliers.iter().zip(&b.multipliers) {
            assert!((x.0 - y.0).hypot(x.1 - y.1) < 1e-9, "omega {omega}: {:?} vs {:?}", a.multipliers, b.multipliers);
        }
        assert!(b.liouville_error < 1e-9, "omega {omega}: {}", b.liouville_error);
    }
}

/// Two spur pairs side by side: `q = (x1, x2)`, `M = I`, diagonal damping,
/// `mesh1` on `x1`, `mesh2` on `x2`.
fn two_copies(p1: &GearParams, p2: &GearParams) -> Model {
    let (a, b) = (p1.to_model(), p2.to_model());
    let mut el1 = a.elements[0].clone();
    let mut el2 = b.elements[0].clone();
    el1.name = "mesh1".into();
    el2.name = "mesh2".into();
    el1.direction = vec![1.0, 0.0];
    el2.direction = vec![0.0, 1.0];
    let h = p1.ste.len().max(p2.ste.len());
    let forcing = (1..=h)
        .map(|j| {
            let u = |p: &GearParams| -((j * j) as f64) * p.ste.get(j - 1).copied().unwrap_or(0.0);
            gearmodel::Forcing {
                harmonic: j,
                cos: vec![],
                sin: vec![],
                omega2_cos: vec![u(p1), u(p2)],
                omega2_sin: vec![],
            }
        })
        .collect();
    Model {
        mass: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        damping: vec![vec![p1.damping(), 0.0], vec![0.0, p2.damping()]],
        stiffness: vec![],
        load: vec![p1.f0, p2.f0],
        forcing,
        elements: vec![el1, el2],
        spur_mu: None,
    }
}

/// (b) Uncoupled copies (the baseline and a lighter-loaded, more damped pair
/// with another STE) in one 2-DOF model give each block's orbit, extrema and
/// multipliers (the four multipliers are the union of the blocks' pairs).
#[test]
fn uncoupled_copies_give_each_blocks_numbers() {
    let p1 = GearParams::baseline();
    let p2 = GearParams { mu: 0.35, f0: 0.6, ste: vec![0.03, 0.04], ..GearParams::baseline() };
    let so = ShootingOptions::default();
    let omega = 1.0;
    let blocks: Vec<_> = [&p1, &p2]
        .iter()
        .map(|p| {
            let st = steady_state(p, omega, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).unwrap();
            shoot(p, omega, 1, st.y, &so).unwrap()
        })
        .collect();
    let y0 = [blocks[0].y0[0], blocks[1].y0[0], blocks[0].y0[1], blocks[1].y0[1]];
    let m = two_copies(&p1, &p2);
    let orbit = shoot_model(&m, omega, 1, &y0, &so).unwrap();
    for (e, b) in blocks.iter().enumerate() {
        assert!((orbit.u_max[e] - b.x_max).abs() < 1e-8, "block {e}: {} vs {}", orbit.u_max[e], b.x_max);
        assert!((orbit.u_min[e] - b.x_min).abs() < 1e-8, "block {e}: {} vs {}", orbit.u_min[e], b.x_min);
        assert!((orbit.y0[e] - b.y0[0]).abs() < 1e-8 && (orbit.y0[2 + e] - b.y0[1]).abs() < 1e-8);
        for z in b.multipliers {
            assert!(nearest(z, &orbit.multipliers) < 1e-8, "block {e}: {z:?} not in {:?}", orbit.multipliers);
        }
    }
    // contact is lost in the baseline block at 1.0, so the blocks' switches interleave
    assert!(blocks[0].x_min < p1.backlash);
    // and the block-diagonal steady state finds the same orbit
    let st = steady_state_model(&m, omega, &[1.9, 1.6, 0.0, 0.0], &SteadyOptions::default()).unwrap();
    assert_eq!(st.order, 1);
    for (e, b) in blocks.iter().enumerate() {
        assert!((st.u_max[e] - b.x_max).abs() < 1e-7 && (st.u_min[e] - b.x_min).abs() < 1e-7, "block {e}");
    }
}

/// A 2-DOF model with two clearance elements: `mesh1` on `q0`, `mesh2` on
/// `q1 - q0` with its own damper, stiffness harmonics with a phase, and STE in both.
fn two_mesh() -> Model {
    let el = |name: &str, w: Vec<f64>, k: f64, b: f64, c: f64, eps: f64, phase: f64, ste: SteHarmonic| Element {
        name: name.into(),
        direction: w,
        stiffness: k,
        gap: b,
        damping: c,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps, phase }],
        ste: vec![ste],
    };
    Model {
        mass: vec![vec![1.0, 0.0], vec![0.0, 1.5]],
        damping: vec![vec![0.04, 0.0], vec![0.0, 0.04]],
        stiffness: vec![],
        load: vec![0.3, 0.5],
        forcing: vec![],
        elements: vec![
            el("mesh1", vec![1.0, 0.0], 1.0, 1.0, 0.0, 0.1, 0.0, SteHarmonic { harmonic: 1, cos: 0.3, sin: 0.0 }),
            el("mesh2", vec![-1.0, 1.0], 1.2, 0.5, 0.02, 0.08, 0.7, SteHarmonic { harmonic: 1, cos: 0.0, sin: 0.2 }),
        ],
        spur_mu: None,
    }
}

/// (c) At Omega = 1.4 both elements of the 2-DOF model lose contact (and hit
/// their back flanks): shooting converges, the orbit is periodic, and
/// `det Phi(T) = exp(-trace(M^-1 C_total) T)` with the trace worked out by hand:
/// `C_total = 0.04 I + 0.02 [[1, -1], [-1, 1]]`, `M = diag(1, 1.5)`, trace `0.06 + 0.06 / 1.5 = 0.1`.
#[test]
fn two_mesh_contact_loss_shooting_and_liouville() {
    let m = two_mesh();
    let omega = 1.4;
    let st = steady_state_model(&m, omega, &[1.8, 2.3, 0.0, 0.0], &SteadyOptions::default()).unwrap();
    assert_eq!(st.order, 1);
    let orbit = shoot_model(&m, omega, 1, &st.y, &ShootingOptions::default()).unwrap();
    assert!(orbit.residual < 1e-11);
    for (e, el) in m.elements.iter().enumerate() {
        assert!(
            orbit.u_min[e] < -el.gap && orbit.u_max[e] > el.gap,
            "{}: {} .. {}",
            el.name,
            orbit.u_min[e],
            orbit.u_max[e]
        );
        assert!((orbit.u_max[e] - st.u_max[e]).abs() < 1e-6 && (orbit.u_min[e] - st.u_min[e]).abs() < 1e-6);
    }
    let t = TAU / omega;
    let want = (-0.1 * t).exp();
    let det = determinant(&orbit.monodromy, 4);
    assert!((det - want).abs() < 1e-8 * want, "det {det} vs {want}");
    assert!(orbit.liouville_error < 1e-8);
    // the multipliers' product is the determinant, and the orbit is stable
    let prod = orbit.multipliers.iter().fold((1.0, 0.0), |(a, b), &(c, d)| (a * c - b * d, a * d + b * c));
    assert!((prod.0 - det).abs() < 1e-10 && prod.1.abs() < 1e-10, "{prod:?} vs {det}");
    assert_eq!(orbit.multipliers.len(), 4);
    let moduli: Vec<f64> = orbit.multipliers.iter().map(|z| z.0.hypot(z.1)).collect();
    assert!(moduli.windows(2).all(|w| w[0] >= w[1]) && moduli[0] < 1.0, "{moduli:?}");
    // one more period from the orbit's start returns to it
    let mut sim = ModelSim::new(ModelOde::new(m.clone(), omega).unwrap(), ShootingOptions::default().sim);
    let r = sim.run(0.0, &orbit.y0, t, f64::INFINITY).unwrap();
    assert!(r.switches >= 4, "switches {}", r.switches);
    for i in 0..4 {
        assert!((r.y[i] - orbit.y0[i]).abs() < 1e-9, "{:?} vs {:?}", r.y, orbit.y0);
    }
}

/// (d) The variational equation against central differences of the flow over
/// one forcing period with switches in both elements, from the orbit and from
/// a state off it.
#[test]
fn variational_equation_matches_finite_differences() {
    let m = two_mesh();
    let omega = 1.4;
    let opts = SimOptions { rtol: 1e-13, atol: 1e-14, ..SimOptions::default() };
    let t = TAU / omega;
    let st = steady_state_model(&m, omega, &[1.8, 2.3, 0.0, 0.0], &SteadyOptions::default()).unwrap();
    let off: Vec<f64> = st.y.iter().zip([0.2, -0.3, 0.1, 0.4]).map(|(a, b)| a + b).collect();
    for y0 in [st.y.clone(), off] {
        let y0: [f64; 4] = [y0[0], y0[1], y0[2], y0[3]];
        let mut ode = ModelOde::new(m.clone(), omega).unwrap();
        ode.variational = true;
        let mut sim = ModelSim::new(ode, opts);
        let run = sim.run(0.0, &with_identity(&y0), t, 0.0).unwrap();
        assert!(run.switches >= 4, "switches {}", run.switches);
        let phi = &run.y[4..];
        let mut flow = ModelSim::new(ModelOde::new(m.clone(), omega).unwrap(), opts);
        let h = 1e-6;
        for j in 0..4 {
            let (mut yp, mut ym) = (y0, y0);
            yp[j] += h;
            ym[j] -= h;
            let rp = flow.run(0.0, &yp, t, f64::INFINITY).unwrap();
            let rm = flow.run(0.0, &ym, t, f64::INFINITY).unwrap();
            for i in 0..4 {
                let fd = (rp.y[i] - rm.y[i]) / (2.0 * h);
                assert!(
                    (fd - phi[4 * j + i]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "Phi[{i}][{j}]: {} vs FD {fd}",
                    phi[4 * j + i]
                );
            }
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let m = two_mesh();
    assert!(matches!(ModelOde::new(m.clone(), 0.0), Err(gearsim::ModelOdeError::Omega(_))));
    let mut bad = m.clone();
    bad.mass[1][1] = -1.0;
    assert!(matches!(ModelOde::new(bad, 1.0), Err(gearsim::ModelOdeError::Model(_))));
    let short = shoot_model(&m, 1.0, 1, &[1.0, 2.0], &ShootingOptions::default());
    assert!(matches!(
        short,
        Err(gearsim::ModelPeriodicError::Model(gearsim::ModelOdeError::StateLength { got: 2, want: 4 }))
    ));
    let so = SteadyOptions { max_periods: 3, ..Default::default() };
    let np = steady_state_model(&m, 1.4, &[1.8, 2.3, 0.0, 0.0], &so);
    assert!(matches!(np, Err(gearsim::ModelPeriodicError::NotPeriodic { .. })));
    let mut sim = ModelSim::new(ModelOde::new(m, 1.0).unwrap(), SimOptions::default());
    assert!(sim.run(0.0, &[1.0], 1.0, 0.0).is_err());
}

/// A model of `n` coordinates and `ne` elements from `seed`: a diagonally
/// dominant mass, stiffness harmonics with phases, STE, forcing with `Omega^2`
/// parts, gaps of 0 (always in contact) and > 0 (dead zone).
fn random_model(n: usize, ne: usize, seed: u64) -> Model {
    let mut state = seed;
    let mut r = move || {
        // splitmix64 to a uniform value in [-1, 1)
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let mut square = |diag: f64, off: f64| -> Vec<Vec<f64>> {
        let mut m = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..=i {
                let v = if i == j { diag + 0.5 * r() } else { off * r() };
                (m[i][j], m[j][i]) = (v, v);
            }
        }
        m
    };
    let (mass, damping, stiffness) = (square(2.0, 0.3), square(0.1, 0.02), square(0.5, 0.1));
    let elements = (0..ne)
        .map(|e| Element {
            name: format!("e{e}"),
            direction: (0..n).map(|_| r()).collect(),
            stiffness: 1.0 + 0.5 * r(),
            gap: if e == 0 { 0.0 } else { 0.5 + 0.4 * r() },
            damping: 0.05 + 0.02 * r(),
            stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1 + e, eps: 0.1 * r().abs(), phase: 3.0 * r() }],
            ste: vec![SteHarmonic { harmonic: 1, cos: 0.05 * r(), sin: 0.03 * r() }],
        })
        .collect();
    let forcing = vec![gearmodel::Forcing {
        harmonic: 2,
        cos: (0..n).map(|_| 0.2 * r()).collect(),
        sin: vec![],
        omega2_cos: vec![],
        omega2_sin: (0..n).map(|_| 0.1 * r()).collect(),
    }];
    let load = (0..n).map(|_| 0.3 * r()).collect();
    Model { mass, damping, stiffness, load, forcing, elements, spur_mu: None }.validated().expect("a valid model")
}

/// The equation of motion evaluated straight from the model's own functions
/// (`stiffness_at`, `ste_at`, `forcing_at`), the accelerations by a linear
/// solve with `M`, and `tangents` columns of the variational equation after
/// the state: the reference for [`ModelOde`]'s field.
fn direct_field(
    model: &Model,
    omega: f64,
    t: f64,
    y: &[f64],
    piece: Option<&[ContactState]>,
    tangents: usize,
) -> Vec<f64> {
    let n = model.dof();
    let tau = omega * t;
    let (q, v) = (&y[..n], &y[n..2 * n]);
    let c = model.total_damping();
    let mass_cols: Vec<f64> = (0..n * n).map(|k| model.mass[k % n][k / n]).collect();
    let mut r = vec![0.0; n];
    model.forcing_at(omega, tau, &mut r);
    let mut k_eff: Vec<f64> = model.stiffness.iter().flatten().copied().collect();
    for i in 0..n {
        for j in 0..n {
            r[i] -= c[i * n + j] * v[j] + model.stiffness[i][j] * q[j];
        }
    }
    for (e, el) in model.elements.iter().enumerate() {
        let (s, ds) = el.ste_at(tau);
        let u: f64 = el.direction.iter().zip(q).map(|(w, x)| w * x).sum::<f64>() - s;
        let state = piece.map_or(gearsim::model_ode::contact_state(u, el.gap), |p| p[e]);
        let (f, h) = match (el.has_gap(), state) {
            (false, _) => (u, 1.0),
            (true, ContactState::Drive) => (u - el.gap, 1.0),
            (true, ContactState::Back) => (u + el.gap, 1.0),
            (true, ContactState::Separated) => (0.0, 0.0),
        };
        let g = el.stiffness_at(tau);
        for i in 0..n {
            r[i] -= el.direction[i] * (g * f - el.damping * omega * ds);
            for j in 0..n {
                k_eff[i * n + j] += g * h * el.direction[i] * el.direction[j];
            }
        }
    }
    let mut dy: Vec<f64> = v.to_vec();
    dy.extend(gearsim::linalg::solve(&mass_cols, &r, n).expect("a regular mass"));
    for col in 0..tangents {
        let z = &y[2 * n * (col + 1)..2 * n * (col + 2)];
        let (p, pv) = (&z[..n], &z[n..]);
        let force: Vec<f64> =
            (0..n).map(|i| -(0..n).map(|j| k_eff[i * n + j] * p[j] + c[i * n + j] * pv[j]).sum::<f64>()).collect();
        dy.extend_from_slice(pv);
        dy.extend(gearsim::linalg::solve(&mass_cols, &force, n).expect("a regular mass"));
    }
    dy
}

/// Every case the field tests evaluate `ode` at (`seed` varies them): the
/// state alone, one and three tangent vectors, the variational equation;
/// the piecewise law, every element in drive contact, and a locked mix of
/// drive, separated and back contact; six times and states whose
/// deflections pass a few gaps either way. `check(ode, t, y)` on each.
fn field_cases(
    ode: &mut ModelOde,
    seed: u64,
    mut check: impl FnMut(&mut ModelOde, f64, &[f64]) -> Result<(), proptest::test_runner::TestCaseError>,
) -> Result<(), proptest::test_runner::TestCaseError> {
    use ContactState::{Back, Drive, Separated};
    let ne = ode.model().elements.len();
    let pieces = [None, Some(vec![Drive; ne]), Some((0..ne).map(|e| [Drive, Separated, Back][e % 3]).collect())];
    for (tangents, variational) in [(0, false), (1, false), (3, false), (0, true)] {
        (ode.tangents, ode.variational) = (tangents, variational);
        for piece in &pieces {
            ode.piece = piece.clone();
            let dim = ode.dim();
            for k in 0..6 {
                let t = 0.31 + 4.7 * k as f64 + (seed % 13) as f64;
                let y: Vec<f64> = (0..dim).map(|i| 2.5 * ((i * 7 + k * 3 + seed as usize % 11) as f64).sin()).collect();
                check(ode, t, &y)?;
            }
        }
    }
    Ok(())
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The field of one to four coordinates (unrolled builds) equals the
    /// field of any number bit for bit, in every case of [`field_cases`].
    #[test]
    fn unrolled_fields_equal_the_field_of_any_size(n in 1usize..=4, ne in 1usize..=3, seed in proptest::prelude::any::<u64>()) {
        let mut ode = ModelOde::new(random_model(n, ne, seed), 0.7 + (seed % 97) as f64 / 50.0).unwrap();
        field_cases(&mut ode, seed, |ode, t, y| {
            let (mut fixed, mut any) = (vec![0.0; y.len()], vec![0.0; y.len()]);
            ode.rhs(t, y, &mut fixed);
            ode.rhs_any(t, y, &mut any);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(bits(&fixed), bits(&any), "n {} tangents {} variational {}", n, ode.tangents, ode.variational);
            Ok(())
        })?;
    }

    /// The field of one to five coordinates (the unrolled builds of one to
    /// four and the one of any size) equals the equation of motion evaluated
    /// directly from the model to 1e-12, in every case of [`field_cases`].
    #[test]
    fn the_field_is_the_equation_of_motion(n in 1usize..=5, ne in 1usize..=3, seed in proptest::prelude::any::<u64>()) {
        let model = random_model(n, ne, seed);
        let omega = 0.7 + (seed % 97) as f64 / 50.0;
        let mut ode = ModelOde::new(model.clone(), omega).unwrap();
        field_cases(&mut ode, seed, |ode, t, y| {
            let mut dy = vec![0.0; y.len()];
            ode.rhs(t, y, &mut dy);
            let want = direct_field(&model, omega, t, y, ode.piece.as_deref(), ode.tangent_columns());
            let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            let err = dy.iter().zip(&want).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            proptest::prop_assert!(err <= 1e-12 * scale, "n {} tangents {} variational {}: {:e}", n, ode.tangents, ode.variational, err);
            Ok(())
        })?;
    }
}
