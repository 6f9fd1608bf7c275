//! [`Encoder`]: turns a row of the channel table and a sample into the row's message bytes,
//! with every buffer and message reused, so that recording a period allocates nothing.

use foxglove::messages::SceneUpdate;

use super::channels::{Channel, Content, Schema};
use super::run_info::RunInfo;
use crate::record::cdr;
use crate::record::scene::scene_update;
use crate::record::tf::{timestamp, TfError, TfTree};
use crate::robot::names::ROOT_LINK;
use crate::run::recorder::StepSample;

/// A message that cannot be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// The run's URDF gives no `/tf` tree.
    #[error(transparent)]
    Tf(#[from] TfError),
    #[error(transparent)]
    Protobuf(#[from] prost::EncodeError),
    #[error("{topic}: a flat content needs a flat schema")]
    NotFlat { topic: &'static str },
}

/// The reused state of the channels' encoders.
pub struct Encoder {
    urdf: String,
    scene: SceneUpdate,
    tf: TfTree,
    values: Vec<f64>,
}

impl Encoder {
    /// Encoders for the run `info` (its URDF gives the `/tf` tree).
    pub fn new(info: &RunInfo) -> Result<Self, EncodeError> {
        Ok(Self {
            urdf: info.urdf.clone(),
            scene: scene_update(&info.robot, info.start_ns),
            tf: TfTree::new(&info.urdf, &info.robot)?,
            values: Vec::with_capacity(16),
        })
    }

    /// Writes the message of `ch` for `sample` (`None`: the file's start) at `stamp` into `buf`
    /// (cleared first). False when there is nothing to write (no link poses, no sample).
    pub fn encode(
        &mut self,
        ch: &Channel,
        sample: Option<&StepSample>,
        stamp: u64,
        buf: &mut Vec<u8>,
    ) -> Result<bool, EncodeError> {
        buf.clear();
        match (ch.content, sample) {
            (Content::Urdf, _) => cdr::encode_string(&self.urdf, buf),
            (Content::Scene, _) => {
                let ts = timestamp(stamp);
                for e in &mut self.scene.entities {
                    e.timestamp = Some(ts);
                }
                foxglove::Encode::encode(&self.scene, buf)?;
            }
            // Always present for this recorder (it keeps `wants_link_poses() == true`).
            (Content::Tf, Some(s)) => {
                let Some(poses) = &s.link_poses else {
                    return Ok(false);
                };
                self.tf.update(stamp, poses);
                prost::Message::encode(&self.tf.msg, buf)?;
            }
            (Content::JointState { names, fill }, Some(s)) => {
                let [p, v, e] = fill(s);
                cdr::encode_joint_state(
                    stamp,
                    ROOT_LINK,
                    names,
                    p.as_slice(),
                    v.as_slice(),
                    e.as_slice(),
                    buf,
                );
            }
            (Content::Flat(fill), Some(s)) => {
                let Schema::Flat(msg) = ch.schema else {
                    return Err(EncodeError::NotFlat { topic: ch.topic });
                };
                self.values.clear();
                fill(s, &mut self.values);
                msg.encode(stamp, &self.values, buf);
            }
            (Content::Event, _) | (_, None) => return Ok(false),
        }
        Ok(true)
    }

    /// Writes the [`Content::Event`] message of `ch` with `values` (its fields) into `buf`.
    pub fn encode_event(
        &mut self,
        ch: &Channel,
        stamp: u64,
        values: &[f64],
        buf: &mut Vec<u8>,
    ) -> Result<(), EncodeError> {
        buf.clear();
        let Schema::Flat(msg) = ch.schema else {
            return Err(EncodeError::NotFlat { topic: ch.topic });
        };
        msg.encode(stamp, values, buf);
        Ok(())
    }
}
