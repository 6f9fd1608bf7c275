//! Timed plant events (docs/model.md, Plant events): from an event's time on, the platform
//! carries the event's point payload, rigidly fixed at a position in the platform frame. Each
//! event replaces the payload before it (`payload_mass = 0` puts it down). Only the plant
//! changes; the controller is not told.
//!
//! **When.** An event takes effect at the first control step whose start time k dt is at or
//! after the event's time ([`first_step`]), on both plants and in the oracle controller, so
//! that they switch on the same step; within 1e-9 of a period counts as at, so 4.0 s at 1 ms
//! is step 4000 whatever the rounding of 4.0 / 1e-3.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::{Checker, ConfigError};
use crate::robot::params::MAX_MASS;
use crate::robot::RobotParams;

/// Largest |payload_position| per axis (m, platform frame): about the platform's size.
pub const MAX_PAYLOAD_POSITION: f64 = 0.5;

/// One `[[event]]` of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadEvent {
    /// When the payload changes (s), inside the run (0, duration).
    pub time: f64,
    /// The point mass fixed to the platform from then on (kg, >= 0).
    pub payload_mass: f64,
    /// Where it sits (platform frame, relative to A0, m); default A0.
    #[serde(default)]
    pub payload_position: [f64; 3],
}

impl PayloadEvent {
    /// The event's point mass.
    pub fn payload(&self) -> Payload {
        Payload {
            mass: self.payload_mass,
            position: Vector3::from(self.payload_position),
        }
    }
}

/// A point mass fixed to the platform (platform frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    pub mass: f64,
    pub position: Vector3<f64>,
}

/// Something that takes effect at a control step (a plant model, a controller model).
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled<T> {
    /// The control step at whose start it takes effect ([`first_step`]).
    pub step: usize,
    pub value: T,
}

impl<T> Scheduled<T> {
    /// The start time of its step (s) at control period `dt`.
    pub fn start(&self, dt: f64) -> f64 {
        self.step as f64 * dt
    }

    /// The same step with `f` of the value.
    pub fn map<U>(self, f: impl FnOnce(T) -> U) -> Scheduled<U> {
        Scheduled {
            step: self.step,
            value: f(self.value),
        }
    }
}

/// The first control step whose start time k dt is at or after `time` (module doc, When).
pub fn first_step(time: f64, dt: f64) -> usize {
    (time / dt - 1e-9).ceil().max(0.0) as usize
}

/// The events of a scenario as steps of period `dt`, each with what `f` makes of it.
pub fn schedule<T>(
    events: &[PayloadEvent],
    dt: f64,
    mut f: impl FnMut(&PayloadEvent) -> T,
) -> Vec<Scheduled<T>> {
    events
        .iter()
        .map(|e| Scheduled {
            step: first_step(e.time, dt),
            value: f(e),
        })
        .collect()
}

/// Which of `schedule`'s entries is in force at `step`, advancing `current` (None: none yet).
/// No allocation; two events on one step leave the later one in force.
#[inline]
pub fn advance<T>(schedule: &[Scheduled<T>], next: &mut usize, step: usize) -> Option<usize> {
    let before = *next;
    while *next < schedule.len() && schedule[*next].step <= step {
        *next += 1;
    }
    (*next != before).then(|| *next - 1)
}

/// A value that changes at scheduled steps: the first in force from the start, each event's
/// from its step on (module doc, When). Built before the run, so a step only moves an index.
#[derive(Debug, Clone)]
pub struct Timeline<T> {
    /// The first value, then one per event.
    values: Vec<T>,
    /// The step at which each event's value takes over (`values[i + 1]`).
    switches: Vec<Scheduled<usize>>,
    next: usize,
    active: usize,
}

impl<T> Timeline<T> {
    pub fn new(first: T) -> Self {
        Self {
            values: vec![first],
            switches: Vec::new(),
            next: 0,
            active: 0,
        }
    }

    /// Adds an event's value, in force from its step on (events in time order).
    pub fn push(&mut self, e: Scheduled<T>) {
        self.switches.push(Scheduled {
            step: e.step,
            value: self.values.len(),
        });
        self.values.push(e.value);
    }

    /// Moves to the value in force at `step` (steps not decreasing between calls).
    #[inline]
    pub fn advance_to(&mut self, step: usize) {
        if let Some(i) = advance(&self.switches, &mut self.next, step) {
            self.active = self.switches[i].value;
        }
    }

    /// The value in force.
    pub fn current(&self) -> &T {
        &self.values[self.active]
    }

    pub fn current_mut(&mut self) -> &mut T {
        &mut self.values[self.active]
    }
}

/// `params` with a point mass `p` added to the platform: mass, centre of mass, and inertia about
/// the new centre of mass by the parallel-axis theorem.
pub fn with_point_mass(params: &RobotParams, p: &Payload) -> RobotParams {
    let mut out = params.clone();
    if p.mass == 0.0 {
        return out; // exactly the platform, whatever the rounding of the combination
    }
    let pl = &mut out.platform;
    let (m0, c0) = (pl.mass, Vector3::from(pl.com));
    let mut inertia = Matrix3::from_fn(|r, c| pl.inertia[r][c]);
    let m = m0 + p.mass;
    let com = (c0 * m0 + p.position * p.mass) / m;
    let shift =
        |mass: f64, d: Vector3<f64>| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass;
    inertia += shift(m0, c0 - com) + shift(p.mass, p.position - com);
    pl.mass = m;
    pl.com = com.into();
    pl.inertia = std::array::from_fn(|r| std::array::from_fn(|c| inertia[(r, c)]));
    out
}

/// The `[[event]]` list of a run of `steps` periods `dt`: each time after the one before (the
/// first after 0) and at most the last step's start (so that the plant reaches it), each mass
/// in [0, MAX_MASS], each position coordinate within [`MAX_PAYLOAD_POSITION`].
pub fn check_events(
    c: &Checker,
    events: &[PayloadEvent],
    steps: usize,
    dt: f64,
) -> Result<(), ConfigError> {
    let mut last = 0.0;
    let last_start = steps.saturating_sub(1) as f64 * dt;
    for (i, e) in events.iter().enumerate() {
        let key = |k: &str| format!("event[{i}].{k}");
        let note = match i {
            0 => "s, inside the run: after 0, at most the last control step's start",
            _ => "s, after the previous event, at most the last control step's start",
        };
        c.range_open_closed(&key("time"), e.time, last, last_start)
            .map_err(|err| err.noted(note))?;
        last = e.time;
        c.range_closed(&key("payload_mass"), e.payload_mass, 0.0, MAX_MASS)?;
        let lim = MAX_PAYLOAD_POSITION;
        c.each(&key("payload_position"), &e.payload_position, |c, k, v| {
            c.range_closed(k, v, -lim, lim)
        })?;
    }
    Ok(())
}

/// Each event's plant robot (`params`, the plant's robot before any event, with the event's
/// payload) must be a robot; the error names the event's `payload_mass`.
pub fn check_event_robots(
    c: &Checker,
    events: &[PayloadEvent],
    params: &RobotParams,
) -> Result<(), ConfigError> {
    for (i, e) in events.iter().enumerate() {
        if let Err(err) = with_point_mass(params, &e.payload()).validate("the plant's robot") {
            let why = match err {
                ConfigError::Invalid { field, msg, .. } => format!("`{field}` {msg}"),
                other => other.to_string(),
            };
            return Err(c.invalid(
                &format!("event[{i}].payload_mass"),
                format!("makes the plant's robot impossible: {why}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_takes_effect_at_the_first_step_at_or_after_its_time() {
        assert_eq!(first_step(4.0, 1e-3), 4000);
        assert_eq!(first_step(4.0005, 1e-3), 4001);
        assert_eq!(first_step(0.0999999, 1e-3), 100);
        assert_eq!(first_step(0.3, 0.1), 3);
        let s = schedule(
            &[
                PayloadEvent {
                    time: 0.25,
                    payload_mass: 1.0,
                    payload_position: [0.0; 3],
                },
                PayloadEvent {
                    time: 0.5,
                    payload_mass: 0.0,
                    payload_position: [0.0; 3],
                },
            ],
            0.1,
            |e| e.payload_mass,
        );
        let mut next = 0;
        let got: Vec<Option<usize>> = (0..8).map(|k| advance(&s, &mut next, k)).collect();
        assert_eq!(got, [None, None, None, Some(0), None, Some(1), None, None]);
    }

    #[test]
    fn a_point_mass_conserves_mass_moves_the_com_and_shifts_the_inertia() {
        let p0 = RobotParams::default();
        let p = with_point_mass(
            &p0,
            &Payload {
                mass: 1.0,
                position: Vector3::new(0.1, 0.0, 0.0),
            },
        );
        let m0 = p0.platform.mass;
        assert!((p.platform.mass - m0 - 1.0).abs() < 1e-12);
        let cx = (p0.platform.com[0] * m0 + 0.1) / (m0 + 1.0);
        assert!((p.platform.com[0] - cx).abs() < 1e-12);
        // About z: the two bodies' parallel-axis terms, m |d_xy|^2 each, d from the new COM.
        let com = Vector3::from(p.platform.com);
        let xy = |d: Vector3<f64>| d.x * d.x + d.y * d.y;
        let dz = p.platform.inertia[2][2] - p0.platform.inertia[2][2];
        let want =
            m0 * xy(Vector3::from(p0.platform.com) - com) + xy(Vector3::new(0.1, 0.0, 0.0) - com);
        assert!(want > 1e-3 && (dz - want).abs() < 1e-12, "{dz} vs {want}");
        assert!(p.validate("test").is_ok());
        let none = Payload {
            mass: 0.0,
            position: Vector3::zeros(),
        };
        assert_eq!(with_point_mass(&p0, &none), p0);
    }
}
