//! The gear model every solver works on: the generic piecewise-linear form of
//! docs/theory.md section 7 ([`Model`]), its validation with errors naming the
//! field ([`ModelError`]), scalar parameters addressable by name
//! ([`ModelParam`]), and the seed's spur pair ([`GearParams`]) as one instance.
//!
//! Both the harmonic-balance crate and the time-domain crate build on this
//! crate, so the independent check never links the code it checks.
//!
//! # Example
//!
//! ```
//! use gearmodel::{GearParams, Model, ModelParam};
//! let mut m = GearParams::baseline().to_model().validated().unwrap();
//! let p = ModelParam::parse("mesh.gap", &m).unwrap();
//! assert_eq!(m.get(p), 1.0);
//! m.set(ModelParam::parse("mu", &m).unwrap(), 0.1);
//! assert!((m.damping[0][0] - 2.0 * 0.05 * 0.1).abs() < 1e-16);
//! ```

mod check;
pub mod error;
pub mod model;
pub mod named;
pub mod params;
pub mod phasors;
pub mod reference;
pub mod spur;

pub use error::ModelError;
pub use model::{Element, Forcing, Model, SteHarmonic, StiffnessHarmonic};
pub use named::{GearedRotor, IdlerSet, Mapping, SteTerm};
pub use params::{ElementField, ForcingPart, ModelParam, SpurAlias};
pub use phasors::Phasors;
pub use spur::{resolve_parameter, GearParams, Parameter};
