//! Errors of model construction and parameter access.

use thiserror::Error;

/// A model that cannot be used, naming the field (`element[1].direction`,
/// `mass[0][1]`) the way a configuration file spells it.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("{field}: {reason}")]
    Field { field: String, reason: String },
    #[error("unknown parameter `{name}`: {reason}")]
    UnknownParameter { name: String, reason: String },
    /// The spur pair's own checks (the messages the spur-pair solvers always gave).
    #[error("non-finite coefficient or parameter: {0}")]
    NonFinite(String),
    #[error("invalid parameter value: {0}")]
    InvalidParameter(String),
}

impl ModelError {
    pub fn field(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ModelError::Field { field: field.into(), reason: reason.into() }
    }

    /// The same error with `prefix.` in front of the field name
    /// (`model.general.` when the model came from a config file).
    pub fn prefixed(self, prefix: &str) -> Self {
        match self {
            ModelError::Field { field, reason } => ModelError::Field { field: format!("{prefix}.{field}"), reason },
            other => other,
        }
    }
}
