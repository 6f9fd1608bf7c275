//! The size of a run's MCAP before it is written: each row of [`CHANNELS`] encoded once by the
//! recorder's own [`Encoder`], times its message count over the run from its cadence, plus the
//! MCAP record and index overhead of every message. Before compression, so an upper bound of the
//! file (zstd typically shrinks it several times). [`crate::run::budget`] bounds it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector4};

use super::channels::{Cadence, Content, CHANNELS};
use super::encoder::{EncodeError, Encoder};
use super::run_info::RunInfo;
use crate::control::ControlOutput;
use crate::run::estimator::sample::EstimateSample;
use crate::run::recorder::StepSample;
use crate::run::scenario::Scenario;

/// Bytes of one message besides its payload: the Message record (opcode, length, channel id,
/// sequence, log and publish time: 31) and its message-index entry (16).
const MESSAGE_OVERHEAD: f64 = 47.0;

/// The estimated bytes of the run's MCAP before compression (payloads and per-message
/// overhead; the schemas, metadata and attachments are counted once as encoded).
pub fn estimate_mcap_bytes(info: &RunInfo, scenario: &Scenario) -> Result<f64, EncodeError> {
    let mut enc = Encoder::new(info)?;
    let mut buf = Vec::new();
    // Every field non-zero, so that no encoder can drop a default value and undercount.
    let v = Vector4::new(0.1, -0.2, 0.3, -0.4);
    let pose = Isometry3::from_parts(
        Translation3::new(0.1, 0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let sample = StepSample {
        t: 1.0,
        reference: crate::trajectory::Reference {
            x: v,
            xd: v,
            xdd: v,
        },
        state: crate::robot::State { x: v, xd: v },
        error: v,
        error_rate: v,
        control: ControlOutput {
            tau: v,
            kp: v,
            kd: v,
            jacobian_condition: 2.0,
            saturated: true,
        },
        telemetry: Default::default(),
        link_poses: Some([pose; 10]),
        estimate: Some(EstimateSample {
            mass: 0.1,
            mass_std: 0.1,
            com: [0.1; 3],
            com_std: [0.1; 3],
            coulomb: [0.1; 4],
            coulomb_std: [0.1; 4],
            viscous: [0.1; 4],
            viscous_std: [0.1; 4],
            residual: [0.1; 4],
            handed_on: true,
            started_at: Some(0.1),
            changes: 1,
            last_change_at: Some(0.1),
        }),
    };
    let steps = (scenario.duration / scenario.control_period).round();
    let control = (steps / scenario.record.decimation as f64).ceil();
    let periods = control + 1.0;
    let every = |ns: u64| (scenario.duration * 1e9 / ns as f64).floor() + 1.0;
    // The URDF is attached besides being published; the input files are attached.
    let mut total =
        (info.urdf.len() + info.robot_source.text.len() + info.scenario_source.text.len()) as f64;
    for ch in &CHANNELS {
        let count = match ch.cadence {
            Cadence::Once => 1.0,
            Cadence::Period => periods,
            Cadence::Control => control,
            Cadence::Every(ns) => every(ns).min(periods),
            Cadence::ControlEvery(ns) => every(ns).min(control),
            Cadence::Event => scenario.events.len() as f64,
            Cadence::Estimate if scenario.estimator.is_some() => periods,
            Cadence::Estimate => continue, // not in the file
        };
        let stamp = info.start_ns + 1_000_000_000;
        match ch.content {
            Content::Event => enc.encode_event(ch, stamp, &[1.0; 5], &mut buf)?,
            _ => {
                enc.encode(ch, Some(&sample), stamp, &mut buf)?;
            }
        }
        total += count * (buf.len() as f64 + MESSAGE_OVERHEAD) + ch.schema.data().len() as f64;
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::McapRecorder;
    use crate::robot::RobotParams;
    use crate::run::build::run_scenario;

    #[test]
    fn the_estimate_bounds_a_real_file_and_scales_with_the_run() {
        let robot = RobotParams::default();
        let mut s = Scenario {
            duration: 0.5,
            ..Default::default()
        };
        let info = RunInfo::new(&s, &robot);
        let est = estimate_mcap_bytes(&info, &s).unwrap();
        let dir = std::env::temp_dir().join(format!("upsps-size-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.mcap");
        let mut rec = McapRecorder::create(&path, info.clone()).unwrap();
        assert!(run_scenario(&s, &robot, &mut rec).unwrap().completed());
        drop(rec);
        let real = std::fs::metadata(&path).unwrap().len() as f64;
        std::fs::remove_dir_all(&dir).unwrap();
        // An upper bound, and not a wild one: compression shrinks it, but by less than 20 x.
        assert!(
            est >= real && est < 20.0 * real,
            "estimate {est}, file {real}"
        );
        s.duration = 5.0;
        let ten = estimate_mcap_bytes(&info, &s).unwrap();
        assert!(ten > 8.0 * est && ten < 10.5 * est, "{ten} vs {est}");
    }
}
