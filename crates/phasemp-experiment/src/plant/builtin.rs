//! The built-in plant kinds: one registration line each.

use super::{Plants, arm, ideal, putt};

impl Plants {
    /// The built-in kinds: `ideal`, `arm` and `putt`.
    pub fn builtin() -> Self {
        Self::none()
            .with("ideal", ideal::build)
            .with("arm", arm::build)
            .with_columns(&arm::SWEEP_COLUMNS)
            .with("putt", putt::build)
            .with_columns(&putt::SWEEP_COLUMNS)
    }
}

impl Default for Plants {
    fn default() -> Self {
        Self::builtin()
    }
}
