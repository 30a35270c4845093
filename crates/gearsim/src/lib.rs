//! Time-domain simulation of the gear models: the independent check on IHBM
//! (this crate does not link the harmonic-balance code it checks).
//!
//! * [`dopri`]: a generic adaptive Dormand-Prince 5(4) integrator (FSAL, PI
//!   control, dense output, Hairer's `dopri5.f` step for step) with event location.
//! * [`model`]: the spur-pair ODE from [`gearmodel::GearParams`], with the variational equation.
//! * [`sim`]: event-driven runs of the spur pair that restart at the switching
//!   surfaces `x = ±b` and locate the extrema of `x` on the dense output.
//! * [`periodic`]: steady state of the spur pair by transient integration
//!   (period-`k` detection), and shooting for stable and unstable orbits with
//!   Floquet multipliers.
//! * [`model_ode`], [`model_sim`], [`model_periodic`]: the same three for the
//!   generic `n`-coordinate model [`gearmodel::Model`] (ODE with the `2n x 2n`
//!   variational equation, events at every element surface `u_e = ±b_e`,
//!   steady state, shooting with all `2n` multipliers).
//! * [`floquet`], [`linalg`]: eigenvalues of monodromy matrices, small dense solves.
//! * [`sweep`]: brute-force frequency sweeps up and down (bifurcation diagrams).
//! * [`reference`]: reference problems with published solutions (Arenstorf orbit).
//! * Beyond periodic orbits (docs/theory.md 8): [`lyapunov`] (Benettin's
//!   exponents with block error bars, for the model and for any ODE),
//!   [`bifurcation`] (stroboscopic sweeps up and down, classified periodic /
//!   quasi-periodic / chaotic), [`spectrum`] (Poincare sections, phase
//!   portraits, FFT amplitude spectra), [`basins`] (basins of attraction on a
//!   grid of initial states, clustered into attractors).
//!
//! # Example
//!
//! ```
//! use gearmodel::GearParams;
//! use gearsim::periodic::{shoot, steady_state, ShootingOptions, SteadyOptions};
//! let p = GearParams::baseline();
//! let st = steady_state(&p, 1.5, [p.backlash + p.f0, 0.0], &SteadyOptions::default()).unwrap();
//! let orbit = shoot(&p, 1.5, 1, st.y, &ShootingOptions::default()).unwrap();
//! assert!((orbit.x_max - st.x_max).abs() < 1e-6);
//! assert!(orbit.multipliers[0].0.hypot(orbit.multipliers[0].1) < 1.0);
//! ```

pub mod basins;
pub mod bifurcation;
pub mod dopri;
pub mod floquet;
pub mod linalg;
pub mod lyapunov;
pub mod model;
pub mod model_ode;
pub mod model_periodic;
pub mod model_sim;
pub mod periodic;
pub mod reference;
pub mod sim;
pub mod spectrum;
pub mod sweep;

pub use dopri::{Dopri5, Dopri5Options, OdeError, OdeSystem, Stats};
pub use model::GearOde;
pub use model_ode::{ModelOde, ModelOdeError};
pub use model_periodic::{
    shoot_model, steady_state_model, steady_state_model_observed, ModelOrbit, ModelPeriodicError, ModelSteadyState,
};
pub use model_sim::{ModelRun, ModelSim};
pub use periodic::{
    shoot, steady_state, steady_state_observed, PeriodicError, ShootingOptions, ShootingResult, SteadyOptions,
    SteadyState,
};
pub use sim::{GearSim, RunResult, SimOptions};
