//! Named signals: what a plant measured on an execution besides the joint
//! positions and the crossings (the motors' energy, a ball's roll), for the
//! tasks that reward them and the outputs that report them.
//!
//! A signal is a type implementing [`Signal`]; its name is what a plant
//! lists in [`crate::plant::Plant::signals`] and what an error names when a
//! task needs a signal the plant does not report.

use std::any::Any;
use std::sync::Arc;

/// A value a plant can report on an execution, known by its name.
pub trait Signal: Any + Send + Sync {
    /// The signal's name (e.g. `"motor_energy"`).
    const NAME: &'static str;
    /// What it is, for messages: "the motors' energy".
    const DESCRIPTION: &'static str;
}

/// The signals of one execution, each at most once.
#[derive(Clone, Default)]
pub struct Signals(Vec<(&'static str, Arc<dyn Any + Send + Sync>)>);

impl Signals {
    /// These signals and `signal` (replacing one of its name).
    pub fn with<S: Signal>(mut self, signal: S) -> Self {
        self.0.retain(|(name, _)| *name != S::NAME);
        self.0.push((S::NAME, Arc::new(signal)));
        self
    }

    /// The signal of type `S`, if the plant reported it.
    pub fn get<S: Signal>(&self) -> Option<&S> {
        self.0.iter().find(|(name, _)| *name == S::NAME).and_then(|(_, s)| s.downcast_ref())
    }

    /// The names of the signals present.
    pub fn names(&self) -> Vec<&'static str> {
        self.0.iter().map(|(name, _)| *name).collect()
    }
}

impl std::fmt::Debug for Signals {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Signals").field(&self.names()).finish()
    }
}

/// What the motors spent over an execution, per joint: the signal the
/// energy term rewards (docs/arm.md §5).
#[derive(Debug, Clone, PartialEq)]
pub struct MotorEnergy {
    /// Positive mechanical work `sum max(tau thetadot, 0) dt` of each motor, J.
    pub positive_work: Vec<f64>,
    /// Torque effort `sum tau^2 dt` of each motor, N^2 m^2 s.
    pub torque_squared: Vec<f64>,
}

impl MotorEnergy {
    /// The positive work of all motors, J.
    pub fn total_positive_work(&self) -> f64 {
        self.positive_work.iter().sum()
    }

    /// The torque effort of all motors, N^2 m^2 s.
    pub fn total_torque_squared(&self) -> f64 {
        self.torque_squared.iter().sum()
    }
}

impl Signal for MotorEnergy {
    const NAME: &'static str = "motor_energy";
    const DESCRIPTION: &'static str = "the motors' torques and work";
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Other(u8);
    impl Signal for Other {
        const NAME: &'static str = "other";
        const DESCRIPTION: &'static str = "a test signal";
    }

    #[test]
    fn a_signal_is_found_by_its_type_and_replaced_by_one_of_its_name() {
        let energy = MotorEnergy { positive_work: vec![1.0, 2.0], torque_squared: vec![3.0, 4.0] };
        let signals = Signals::default().with(Other(1)).with(energy.clone()).with(Other(2));
        assert_eq!(signals.get::<MotorEnergy>(), Some(&energy));
        assert_eq!(signals.get::<Other>().map(|o| o.0), Some(2));
        assert_eq!(signals.names(), ["motor_energy", "other"]);
        assert!(Signals::default().get::<MotorEnergy>().is_none());
        assert_eq!(energy.total_positive_work(), 3.0);
        assert_eq!(energy.total_torque_squared(), 7.0);
    }
}
