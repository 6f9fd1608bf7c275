//! The oracle: CTC (Eq. 43) on the plant's true model, a yardstick for controllers that must
//! learn it. Its model switches with the plant's events (`plant::payload`): one [`CtcLaw`] per
//! stretch of the run, built before it, so a period only picks one. What it is given is the
//! caller's to say (`run::build::build_oracle`: the mismatched robot, each event's payload,
//! the plant's limb friction).

use nalgebra::Vector4;

use super::ctc::{CtcLaw, Gains};
use super::{ControlOutput, Controller};
use crate::plant::payload::{Scheduled, Timeline};
use crate::robot::{ModelError, State};
use crate::trajectory::Reference;

pub struct Oracle {
    /// The law of each stretch: before the first event, then one per event.
    laws: Timeline<CtcLaw>,
    /// Control period (s): `compute`'s time gives the step.
    dt: f64,
    kp: Vector4<f64>,
    kd: Vector4<f64>,
}

impl Oracle {
    /// The oracle with `first` in force from the start and each entry of `events` from its
    /// step on.
    pub fn new(first: CtcLaw, events: Vec<Scheduled<CtcLaw>>, gains: Gains, dt: f64) -> Self {
        let mut laws = Timeline::new(first);
        for e in events {
            laws.push(e);
        }
        Self {
            laws,
            dt,
            kp: Vector4::from(gains.kp),
            kd: Vector4::from(gains.kd),
        }
    }

    /// The law in force.
    pub fn law(&self) -> &CtcLaw {
        self.laws.current()
    }
}

impl Controller for Oracle {
    fn name(&self) -> &'static str {
        "oracle"
    }

    fn compute(
        &mut self,
        t: f64,
        reference: &Reference,
        measured: &State,
    ) -> Result<ControlOutput, ModelError> {
        // The loop calls at t = k dt: the step the plant is about to take.
        let step = (t / self.dt).round().max(0.0) as usize;
        self.laws.advance_to(step);
        let law = self.laws.current_mut();
        let cond = law.prepare(measured)?;
        law.output(reference, measured, &self.kp, &self.kd, cond)
    }
}
