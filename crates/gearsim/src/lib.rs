//! Time-domain simulation of the spur-gear pair: the independent check on IHBM.
//!
//! * [`dopri`]: a generic adaptive Dormand-Prince 5(4) integrator (FSAL, PI
//!   control, dense output, Hairer's `dopri5.f` step for step).
//! * [`model`]: the gear ODE from [`ihbm::GearParams`], with the variational equation.
//! * [`sim`]: event-driven runs that restart at the switching surfaces `x = ±b`
//!   and locate the extrema of `x` on the dense output.
//! * [`periodic`]: steady state by transient integration (period-`k` detection),
//!   and shooting for stable and unstable orbits with Floquet multipliers.
//! * [`sweep`]: brute-force frequency sweeps up and down (bifurcation diagrams).
//! * [`reference`]: reference problems with published solutions (Arenstorf orbit).
//!
//! # Example
//!
//! ```
//! use gearsim::periodic::{shoot, ShootingOptions};
//! use ihbm::{solve_point, GearParams, SolveOptions};
//! let p = GearParams::baseline();
//! let hb = solve_point(&p, 0.5, &SolveOptions { harmonics: 32, ..Default::default() }).unwrap();
//! let orbit = shoot(&p, 0.5, 1, hb.solution.state_at(0.0), &ShootingOptions::default()).unwrap();
//! assert!((orbit.x_max - hb.solution.x_max()).abs() < 1e-6);
//! ```

pub mod dopri;
pub mod model;
pub mod periodic;
pub mod reference;
pub mod sim;
pub mod sweep;

pub use dopri::{Dopri5, Dopri5Options, OdeError, OdeSystem, Stats};
pub use model::GearOde;
pub use periodic::{shoot, steady_state, PeriodicError, ShootingOptions, ShootingResult, SteadyOptions, SteadyState};
pub use sim::{GearSim, RunResult, SimOptions};
