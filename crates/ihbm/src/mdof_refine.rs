//! Switching-time refinement of an orbit of the generic model (docs/theory.md
//! section 4.3.4.3).
//!
//! The multipliers of an impacting orbit depend on the orbit only through its
//! switching times, and those of a series truncated at `N` harmonics are off by
//! `O(N^-3)` (section 4.3.4.2). Between two switching times the contact set is
//! fixed and the equation of motion is linear in `y = (q, q')`:
//!
//! ```text
//! y' = A(t) y + [0; M^-1 r(t)],
//! r(t) = F(tau) + sum_e w_e [g_e(tau) a_e(tau) + c_e Omega s_e'(tau)],   tau = Omega t,
//! ```
//!
//! with `a_e = s_e + b_e` in drive contact, `s_e - b_e` in back contact, `s_e`
//! for a spring and `0` (no stiffness either) while separated; `A(t)` is the
//! matrix of the variational equation (section 4.2.4). Keeping the orbit's
//! sequence of contact sets, the unknowns `z = (y(t0), s_1 .. s_m)` solve
//!
//! ```text
//! y(t0 + T; z) - y(t0) = 0,    u_{e_k}(s_k; z) - sigma_k b_{e_k} = 0    (k = 1 .. m),
//! ```
//!
//! (`sigma_k = +1` at a drive-flank switch, `-1` at a back-flank one) by Newton
//! from the harmonic-balance orbit, `t0` the middle of the longest piece. The
//! flow of a piece is that of the augmented linear system of `(y, 1)` in
//! Magnus-4 steps (the steps of the monodromy), so the refined switching times
//! are those of the piecewise-linear orbit to the accuracy of those steps, and
//! the monodromy on them gives its multipliers. The orbit's mode sequence is
//! kept: where the refined times would reorder (a contact interval vanishing
//! at grazing) the refinement reports it instead of guessing.

use crate::dense::{DenseError, DenseLu};
use crate::floquet::MonodromyOptions;
use crate::mdof::ModelPoint;
use crate::mdof_floquet::{expm_into, floquet_from_monodromy, matmul_into, ModelFloquet, Tangent};
use backlash::{ContactInterval, ContactState};
use gearmodel::Model;
use serde::{Deserialize, Serialize};

/// Newton iterations before giving up.
const MAX_ITERATIONS: usize = 12;

/// Why an orbit's switching times could not be refined.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RefineError {
    #[error("element {element}: drive contact meets back contact directly at tau = {tau}")]
    DirectFlip { element: String, tau: f64 },
    #[error("the contact sequence changes: switching times {0} and {1} would reorder")]
    Sequence(usize, usize),
    #[error("refinement Newton step: {0}")]
    Linear(#[from] DenseError),
    #[error("no convergence after {iterations} Newton iterations (residual {residual:e})")]
    NoConvergence { iterations: usize, residual: f64 },
}

/// The refined orbit's switching times and the multipliers on them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwitchingRefinement {
    /// Floquet multipliers of the monodromy `Phi(T, 0)` on the refined switching times.
    pub floquet: ModelFloquet,
    /// Refined switching times of every element in slow time `tau_s = (Omega / nu) t`, ascending in `[0, 2 pi)`.
    pub switching_times: Vec<Vec<f64>>,
    /// Largest move of a switching time from the series' one, in slow time.
    pub max_shift: f64,
    /// Largest move of a component of `y(t0)` from the series' state.
    pub state_shift: f64,
    /// Largest multiplier change `max_k |lambda_k - lambda_k^series|` (both lists sorted).
    pub multiplier_change: f64,
    pub iterations: usize,
    /// Max-norm of the residual at the refined orbit.
    pub residual: f64,
}

/// One switching time: the element, `sigma_k b_e`, and the time of the series' orbit.
#[derive(Debug, Clone, Copy)]
struct Switch {
    element: usize,
    surface: f64,
    time: f64,
}

/// The fixed data of one refinement: start time, period, switches in time
/// order after `t0`, and the contact set of each of the `m + 1` pieces.
struct Plan {
    t0: f64,
    period: f64,
    switches: Vec<Switch>,
    states: Vec<Vec<ContactState>>,
}

/// Refine the switching times of `point` and return the multipliers on them.
/// An orbit without switching times is returned with its own multipliers.
pub fn refine_switching_times(
    model: &Model,
    point: &ModelPoint,
    opts: MonodromyOptions,
) -> Result<SwitchingRefinement, RefineError> {
    let ivs: Vec<&[ContactInterval]> = point.elements.iter().map(|e| e.intervals.as_slice()).collect();
    let w = point.omega / point.nu as f64;
    let plan = plan(model, w, &ivs)?;
    let n = model.dof();
    let y0 = series_state(&point.coeffs, n, point.harmonics, w, plan.t0);
    let mut flow = AffineFlow::new(model, point.omega, opts);
    let mut x: Vec<f64> = y0.iter().copied().chain(plan.switches.iter().map(|s| s.time)).collect();
    let iterations = newton(&mut flow, &plan, &mut x)?;
    let mut r = vec![0.0; x.len()];
    flow.residual(&plan, &x, &mut r, None)?;
    let residual = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let phi = flow.monodromy(&plan, &x)?;
    let floquet = floquet_from_monodromy(model, point.omega, point.nu, phi)?;
    let d = 2 * n;
    let mut switching_times = vec![Vec::new(); ivs.len()];
    for (s, t) in plan.switches.iter().zip(&x[d..]) {
        switching_times[s.element].push((w * t).rem_euclid(fourier::TWO_PI));
    }
    switching_times.iter_mut().for_each(|v| v.sort_by(f64::total_cmp));
    let max_abs = |it: &mut dyn Iterator<Item = f64>| it.fold(0.0f64, |m, v| m.max(v.abs()));
    let max_shift = max_abs(&mut plan.switches.iter().zip(&x[d..]).map(|(s, t)| w * (t - s.time)));
    let state_shift = max_abs(&mut y0.iter().zip(&x[..d]).map(|(a, b)| a - b));
    let old = &point.floquet.multipliers;
    let multiplier_change =
        max_abs(&mut old.iter().zip(&floquet.multipliers).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)));
    Ok(SwitchingRefinement {
        floquet,
        switching_times,
        max_shift,
        state_shift,
        multiplier_change,
        iterations,
        residual,
    })
}

/// `(q, q')` at time `t` of the stacked series `coeffs` (`[a_0, a_1..a_N, b_1..b_N]`
/// per coordinate, argument `w t`).
pub fn series_state(coeffs: &[f64], n: usize, harmonics: usize, w: f64, t: f64) -> Vec<f64> {
    let d1 = 2 * harmonics + 1;
    let mut y = vec![0.0; 2 * n];
    for i in 0..n {
        let c = &coeffs[i * d1..(i + 1) * d1];
        y[i] = c[0];
        for k in 1..=harmonics {
            let (sn, cs) = (k as f64 * w * t).sin_cos();
            y[i] += c[k] * cs + c[harmonics + k] * sn;
            y[n + i] += k as f64 * w * (c[harmonics + k] * cs - c[k] * sn);
        }
    }
    y
}

/// The switches of every element from its contact intervals (slow time, `w = Omega / nu`).
fn element_switches(model: &Model, w: f64, ivs: &[&[ContactInterval]]) -> Result<Vec<Switch>, RefineError> {
    let mut out = Vec::new();
    for (e, (el, list)) in model.elements.iter().zip(ivs).enumerate() {
        let list: Vec<&ContactInterval> = list.iter().filter(|iv| !iv.is_empty()).collect();
        if !el.has_gap() || list.len() < 2 {
            continue;
        }
        for (i, iv) in list.iter().enumerate() {
            let next = list[(i + 1) % list.len()];
            let sigma = match (iv.state, next.state) {
                (a, b) if a == b => continue,
                (ContactState::Drive, ContactState::Back) | (ContactState::Back, ContactState::Drive) => {
                    return Err(RefineError::DirectFlip { element: el.name.clone(), tau: iv.end });
                }
                (ContactState::Drive, _) | (_, ContactState::Drive) => 1.0,
                _ => -1.0,
            };
            let tau = iv.end.rem_euclid(fourier::TWO_PI);
            out.push(Switch { element: e, surface: sigma * el.gap, time: tau / w });
        }
    }
    Ok(out)
}

/// Start in the middle of the longest gap between switching times; put the
/// switches in time order after it and fix each piece's contact set.
fn plan(model: &Model, w: f64, ivs: &[&[ContactInterval]]) -> Result<Plan, RefineError> {
    let period = fourier::TWO_PI / w;
    let mut switches = element_switches(model, w, ivs)?;
    switches.sort_by(|a, b| a.time.total_cmp(&b.time));
    let t0 = match switches.len() {
        0 => 0.5 * period,
        m => {
            let gap = |k: usize| {
                let next = if k + 1 < m { switches[k + 1].time } else { switches[0].time + period };
                next - switches[k].time
            };
            let k = (0..m).max_by(|&a, &b| gap(a).total_cmp(&gap(b))).unwrap_or(0);
            (switches[k].time + 0.5 * gap(k)).rem_euclid(period)
        }
    };
    for s in &mut switches {
        if s.time <= t0 {
            s.time += period;
        }
    }
    switches.sort_by(|a, b| a.time.total_cmp(&b.time));
    let mut cuts = vec![t0];
    cuts.extend(switches.iter().map(|s| s.time));
    cuts.push(t0 + period);
    let states = cuts
        .windows(2)
        .map(|c| {
            let tau = (0.5 * (c[0] + c[1]) * w).rem_euclid(fourier::TWO_PI);
            ivs.iter().map(|list| state_at(list, tau)).collect()
        })
        .collect();
    Ok(Plan { t0, period, switches, states })
}

/// The contact state of an element at slow time `tau` (drive for a spring).
fn state_at(intervals: &[ContactInterval], tau: f64) -> ContactState {
    intervals.iter().find(|iv| iv.start <= tau && tau < iv.end).map_or(ContactState::Drive, |iv| iv.state)
}

/// Newton on `x = (y(t0), s_1 .. s_m)` with a central-difference Jacobian;
/// returns the number of iterations.
fn newton(flow: &mut AffineFlow, plan: &Plan, x: &mut [f64]) -> Result<usize, RefineError> {
    let (dim, d) = (x.len(), 2 * flow.n);
    let scale = |x: &[f64], lo: usize, hi: usize| x[lo..hi].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
    let (q_scale, v_scale) = (scale(x, 0, flow.n), scale(x, flow.n, d));
    let mut lu = DenseLu::new(dim);
    let (mut r, mut rp, mut rm) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    let mut jac = vec![0.0; dim * dim];
    let mut residual = f64::INFINITY;
    for it in 1..=MAX_ITERATIONS {
        flow.residual(plan, x, &mut r, None)?;
        residual = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let shortest = shortest_piece(plan, x, d);
        for j in 0..dim {
            let h = if j < flow.n {
                1e-6 * q_scale
            } else if j < d {
                1e-6 * v_scale
            } else {
                (1e-6 * plan.period).min(0.25 * shortest)
            };
            let keep = x[j];
            x[j] = keep + h;
            flow.residual(plan, x, &mut rp, None)?;
            x[j] = keep - h;
            flow.residual(plan, x, &mut rm, None)?;
            x[j] = keep;
            // column-major for the LU
            for i in 0..dim {
                jac[j * dim + i] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        lu.factor(&jac, 1e-14)?;
        r.iter_mut().for_each(|v| *v = -*v);
        lu.solve_factored(&mut r, false)?;
        x.iter_mut().zip(&r).for_each(|(x, dx)| *x += dx);
        let step_y = (0..d).map(|i| r[i].abs() / if i < flow.n { q_scale } else { v_scale }).fold(0.0, f64::max);
        let step_s = r[d..].iter().fold(0.0f64, |m, v| m.max(v.abs())) / plan.period;
        if step_y < 1e-12 && step_s < 1e-13 {
            return Ok(it);
        }
    }
    Err(RefineError::NoConvergence { iterations: MAX_ITERATIONS, residual })
}

/// The shortest piece between consecutive cuts `t0, s_1 .. s_m, t0 + T`.
fn shortest_piece(plan: &Plan, x: &[f64], d: usize) -> f64 {
    let mut prev = plan.t0;
    let mut min = f64::INFINITY;
    for &t in x[d..].iter().chain(std::iter::once(&(plan.t0 + plan.period))) {
        min = min.min(t - prev);
        prev = t;
    }
    min
}

/// The flow of the augmented system `(y, 1)` over pieces of fixed contact set.
struct AffineFlow<'a> {
    model: &'a Model,
    tangent: Tangent<'a>,
    omega: f64,
    n: usize,
    /// `M^-1`, row-major `n x n`.
    minv: Vec<f64>,
    max_step: f64,
    a: Vec<f64>,
    b1: Vec<f64>,
    b2: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    om: Vec<f64>,
    e: Vec<f64>,
    exp: [Vec<f64>; 4],
    force: Vec<f64>,
    z: Vec<f64>,
}

impl<'a> AffineFlow<'a> {
    fn new(model: &'a Model, omega: f64, opts: MonodromyOptions) -> Self {
        let n = model.dof();
        let (d, big) = (2 * n, 2 * n + 1);
        let m: Vec<f64> = model.mass.iter().flatten().copied().collect();
        let z = |k: usize| vec![0.0; k];
        AffineFlow {
            model,
            tangent: Tangent::new(model, omega),
            omega,
            n,
            minv: crate::mdof_floquet::inverse(&m, n),
            max_step: opts.max_step,
            a: z(d * d),
            b1: z(big * big),
            b2: z(big * big),
            p: z(big * big),
            q: z(big * big),
            om: z(big * big),
            e: z(big * big),
            exp: std::array::from_fn(|_| z(big * big)),
            force: z(n),
            z: z(big),
        }
    }

    /// `[[A(t), (0; M^-1 r(t))], [0, 0]]` for the contact set `states` into `out`.
    fn augmented_into(&mut self, t: f64, states: &[ContactState], out_second: bool) {
        let (n, d, big) = (self.n, 2 * self.n, 2 * self.n + 1);
        let active: Vec<bool> =
            self.model.elements.iter().zip(states).map(|(e, s)| !e.has_gap() || s.in_contact()).collect();
        self.tangent.matrix_into(t, &active, &mut self.a);
        let tau = self.omega * t;
        self.model.forcing_at(self.omega, tau, &mut self.force);
        for (el, s) in self.model.elements.iter().zip(states) {
            let (ste, dste) = el.ste_at(tau);
            let offset = match (el.has_gap(), s) {
                (false, _) => ste,
                (true, ContactState::Drive) => ste + el.gap,
                (true, ContactState::Back) => ste - el.gap,
                (true, ContactState::Separated) => f64::NAN,
            };
            let stiff = if offset.is_nan() { 0.0 } else { el.stiffness_at(tau) * offset };
            let load = stiff + el.damping * self.omega * dste;
            self.force.iter_mut().zip(&el.direction).for_each(|(f, w)| *f += w * load);
        }
        let out = if out_second { &mut self.b2 } else { &mut self.b1 };
        out.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..d {
            out[i * big..i * big + d].copy_from_slice(&self.a[i * d..(i + 1) * d]);
        }
        for i in 0..n {
            out[(n + i) * big + d] = (0..n).map(|j| self.minv[i * n + j] * self.force[j]).sum();
        }
    }

    /// Advance `y` (length `2n + 1`, last entry 1) from `t0` to `t1` with the
    /// contact set `states`; multiply `phi` (order `2n + 1`) by the step flows when given.
    fn advance(&mut self, t0: f64, t1: f64, states: &[ContactState], y: &mut [f64], mut phi: Option<&mut [f64]>) {
        let big = 2 * self.n + 1;
        let len = t1 - t0;
        let steps = (len / self.max_step).ceil().max(1.0) as usize;
        let h = len / steps as f64;
        let g = 3f64.sqrt() / 6.0;
        let f = 3f64.sqrt() / 12.0 * h * h;
        for s in 0..steps {
            let ts = t0 + h * s as f64;
            self.augmented_into(ts + (0.5 - g) * h, states, false);
            self.augmented_into(ts + (0.5 + g) * h, states, true);
            matmul_into(&self.b2, &self.b1, big, &mut self.p);
            matmul_into(&self.b1, &self.b2, big, &mut self.q);
            // Magnus-4: Omega = h/2 (B1 + B2) + sqrt(3)/12 h^2 [B2, B1]
            for k in 0..big * big {
                self.om[k] = 0.5 * h * (self.b1[k] + self.b2[k]) + f * (self.p[k] - self.q[k]);
            }
            expm_into(&self.om, big, &mut self.e, &mut self.exp);
            for (zi, row) in self.z.iter_mut().zip(self.e.chunks_exact(big)) {
                *zi = row.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
            }
            y.copy_from_slice(&self.z);
            if let Some(phi) = phi.as_deref_mut() {
                matmul_into(&self.e, phi, big, &mut self.p);
                phi.copy_from_slice(&self.p);
            }
        }
    }

    /// `u_e - sigma b_e` of a switch at time `t` and state `y`.
    fn surface_residual(&self, s: &Switch, t: f64, y: &[f64]) -> f64 {
        let el = &self.model.elements[s.element];
        let u = el.direction.iter().zip(&y[..self.n]).map(|(w, q)| w * q).sum::<f64>() - el.ste_at(self.omega * t).0;
        u - s.surface
    }

    /// Checks that the switching times of `x` keep their order inside `(t0, t0 + T)`.
    fn check_order(plan: &Plan, x: &[f64], d: usize) -> Result<(), RefineError> {
        let s = &x[d..];
        let end = plan.t0 + plan.period;
        match s.first() {
            Some(&first) if first <= plan.t0 => return Err(RefineError::Sequence(0, 0)),
            _ => {}
        }
        if let Some(k) = s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(RefineError::Sequence(k, k + 1));
        }
        match s.last() {
            Some(&last) if last >= end => Err(RefineError::Sequence(s.len() - 1, s.len() - 1)),
            _ => Ok(()),
        }
    }

    /// The residual of the refinement at `x = (y(t0), s_1 .. s_m)` into `r`.
    /// With `split` the flow from `t0` to `split` goes into `split_phi.0` and the rest into `.1`.
    fn residual(
        &mut self,
        plan: &Plan,
        x: &[f64],
        r: &mut [f64],
        split: Option<(f64, &mut [f64], &mut [f64])>,
    ) -> Result<(), RefineError> {
        let d = 2 * self.n;
        Self::check_order(plan, x, d)?;
        let mut y: Vec<f64> = x[..d].iter().copied().chain(std::iter::once(1.0)).collect();
        let mut cuts = vec![plan.t0];
        cuts.extend_from_slice(&x[d..]);
        cuts.push(plan.t0 + plan.period);
        let (at, mut first, mut second) = match split {
            Some((t, a, b)) => (t, Some(a), Some(b)),
            None => (f64::NAN, None, None),
        };
        for (k, c) in cuts.windows(2).enumerate() {
            let states = &plan.states[k];
            if c[0] < at && at < c[1] {
                self.advance(c[0], at, states, &mut y, first.as_deref_mut());
                self.advance(at, c[1], states, &mut y, second.as_deref_mut());
            } else {
                let phi = if c[1] <= at { first.as_deref_mut() } else { second.as_deref_mut() };
                self.advance(c[0], c[1], states, &mut y, phi);
            }
            if let Some(s) = plan.switches.get(k) {
                r[d + k] = self.surface_residual(s, c[1], &y);
            }
        }
        r[..d].iter_mut().zip(y.iter().zip(&x[..d])).for_each(|(r, (a, b))| *r = a - b);
        Ok(())
    }

    /// `Phi(T, 0)` (row-major `2n x 2n`) of the orbit `x`: with `P1 = Phi(T, t0)`,
    /// `P2 = Phi(t0 + T, T) = Phi(t0, 0)`, `Phi(T, 0) = P1 P2`.
    fn monodromy(&mut self, plan: &Plan, x: &[f64]) -> Result<Vec<f64>, RefineError> {
        let (d, big) = (2 * self.n, 2 * self.n + 1);
        let identity = || (0..big * big).map(|k| f64::from(u8::from(k % (big + 1) == 0))).collect::<Vec<f64>>();
        let (mut p1, mut p2) = (identity(), identity());
        let mut r = vec![0.0; x.len()];
        self.residual(plan, x, &mut r, Some((plan.period, &mut p1, &mut p2)))?;
        let mut prod = vec![0.0; big * big];
        matmul_into(&p1, &p2, big, &mut prod);
        Ok((0..d * d).map(|k| prod[(k / d) * big + k % d]).collect())
    }
}
