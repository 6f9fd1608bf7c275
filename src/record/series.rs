//! The one in-memory recorder: every recorded control period as a [`SeriesSample`] in a vector
//! (plots, comparisons, the bench's accuracy and replay, tests). Sized once with
//! [`SeriesRecorder::with_capacity`], recording does not allocate inside the loop; a
//! [`Default`] recorder grows as it goes.

use nalgebra::Vector4;

use crate::robot::State;
use crate::run::estimator::sample::EstimateSample;
use crate::run::outcome::Summary;
use crate::run::recorder::{RecordError, Recorder, StepSample};
use crate::trajectory::Reference;

/// One recorded control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeriesSample {
    pub t: f64,
    /// Desired x = [z, phi_x, phi_y, phi_z] (m, rad), its rate and acceleration.
    pub x_d: [f64; 4],
    pub xd_d: [f64; 4],
    pub xdd_d: [f64; 4],
    /// Measured x and its rate.
    pub x: [f64; 4],
    pub xd: [f64; 4],
    /// e = x_d - x and its rate.
    pub e: [f64; 4],
    pub e_dot: [f64; 4],
    /// Gains in force (zero at the final, unactuated sample).
    pub kp: [f64; 4],
    pub kd: [f64; 4],
    /// Actuator forces (N).
    pub tau: [f64; 4],
    /// The online estimate, in a run with an `[estimator]`.
    pub estimate: Option<EstimateSample>,
}

impl SeriesSample {
    /// The reference of this period.
    pub fn reference(&self) -> Reference {
        Reference {
            x: self.x_d.into(),
            xd: self.xd_d.into(),
            xdd: self.xdd_d.into(),
        }
    }

    /// The measured state of this period.
    pub fn state(&self) -> State {
        State {
            x: self.x.into(),
            xd: self.xd.into(),
        }
    }

    /// The tracking error e = x_d - x.
    pub fn error(&self) -> Vector4<f64> {
        self.e.into()
    }
}

/// Collects every recorded period, and the summary at the end.
#[derive(Debug, Clone, Default)]
pub struct SeriesRecorder {
    pub samples: Vec<SeriesSample>,
    pub summary: Option<Summary>,
}

impl SeriesRecorder {
    /// Room for `capacity` samples (a run of n steps records n / decimation + 1).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: Vec::with_capacity(capacity),
            summary: None,
        }
    }
}

impl Recorder for SeriesRecorder {
    fn wants_link_poses(&self) -> bool {
        false
    }

    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        self.samples.push(SeriesSample {
            t: s.t,
            x_d: s.reference.x.into(),
            xd_d: s.reference.xd.into(),
            xdd_d: s.reference.xdd.into(),
            x: s.state.x.into(),
            xd: s.state.xd.into(),
            e: s.error.into(),
            e_dot: s.error_rate.into(),
            kp: s.control.kp.into(),
            kd: s.control.kd.into(),
            tau: s.control.tau.into(),
            estimate: s.estimate,
        });
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        self.summary = Some(summary.clone());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_gives_back_its_reference_and_state() {
        let s = SeriesSample {
            x_d: [1.0, 2.0, 3.0, 4.0],
            xd_d: [5.0, 6.0, 7.0, 8.0],
            xdd_d: [9.0, 10.0, 11.0, 12.0],
            x: [0.5, 0.6, 0.7, 0.8],
            xd: [0.1, 0.2, 0.3, 0.4],
            e: [0.5, 1.4, 2.3, 3.2],
            ..Default::default()
        };
        let r = s.reference();
        assert_eq!((r.x[3], r.xd[0], r.xdd[2]), (4.0, 5.0, 11.0));
        let st = s.state();
        assert_eq!((st.x[1], st.xd[3]), (0.6, 0.4));
        assert_eq!(s.error()[1], 1.4);
    }
}
