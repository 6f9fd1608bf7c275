//! The MCAP side of measured runs: a `sensor_msgs/msg/JointState` channel (schema encoding
//! `ros2msg`, message encoding `cdr`), picked by topic, its joints picked and ordered by name.
//!
//! Time is the messages' header stamp (the measurement time), or their log time when the first
//! message's stamp is zero: chosen once per channel, so that one unstamped message cannot mix
//! two clocks (such a message is refused). The twin's own recordings (a `run` metadata record written by `upsps-twin`, no
//! decimation) hold each commanded force over the following period; that is flagged so that
//! the samples align forces with accelerations ([`super::measured::MeasuredRun::force_held`]).

use mcap::read::Options;
use nalgebra::Vector4;

use crate::config::{echo, number_text};

/// Why a JointState channel cannot be read; one line, without the file name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum McapReadError {
    #[error("has several {JOINT_STATE} channels {0:?}; pick one with --topic")]
    SeveralChannels(Vec<String>),
    #[error("not readable as MCAP: {0}")]
    Unreadable(String),
    #[error("{topic} message {index}: {error}")]
    Message {
        topic: String,
        index: usize,
        error: MessageError,
    },
    #[error("no {JOINT_STATE} channel on topic '{topic}'; JointState topics: {seen:?}")]
    NoSuchTopic { topic: String, seen: Vec<String> },
    #[error("has no {JOINT_STATE} channel (cdr) with messages")]
    NoChannel,
    #[error(
        "is the MCAP of a replay (its {REPLAY_PREFIX}* channels hold forces, not limb lengths); \
         give the measured run it was made from"
    )]
    Replay,
}

/// What is wrong with one JointState message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MessageError {
    #[error("{0}")]
    Cdr(#[from] CdrError),
    #[error("joint '{0}' is named twice; each joint must be named once")]
    DuplicateJoint(String),
    #[error(
        "joint '{want}' not among its names {names:?}; pick the four limbs with --joints a,b,c,d"
    )]
    MissingJoint { want: String, names: Vec<String> },
    #[error(
        "{values} {field} values for {names} names; every joint needs a {field} (limb length \
         and actuator force)"
    )]
    FieldCount {
        field: &'static str,
        values: usize,
        names: usize,
    },
    #[error("a position or effort is not finite")]
    NotFinite,
    #[error(
        "time {} s does not increase (previous {} s); time must increase strictly",
        number_text(*t),
        number_text(*last)
    )]
    NotIncreasing { t: f64, last: f64 },
    #[error(
        "{}; one time base per channel (the first message's {})",
        if *stamped { "header stamp is zero" } else { "has a header stamp" },
        if *stamped { "header stamp" } else { "log time: its stamp is zero" }
    )]
    MixedTimeBase {
        /// The channel's time base is the header stamp.
        stamped: bool,
    },
}

/// A malformed CDR message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    #[error("shorter than the CDR header")]
    NoHeader,
    #[error("CDR representation {0:#04x}; only CDR_LE/CDR_BE are read")]
    Representation(u8),
    #[error("truncated at byte {0} (CDR)")]
    Truncated(usize),
    #[error("sequence length {0} exceeds the message")]
    Length(usize),
    #[error("a string is not UTF-8")]
    NotUtf8,
    #[error("header.stamp.nanosec = {0}; must be below 1000000000, it is not a time")]
    Nanosec(u32),
    #[error("header.stamp.sec = {0}; must be >= 0, it is not a time")]
    NegativeSec(i32),
}

/// The four limbs' series as read from the channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointSeries {
    /// Seconds from the first message.
    pub t: Vec<f64>,
    pub q: Vec<Vector4<f64>>,
    pub tau: Vec<Vector4<f64>>,
    /// The twin's own recording: each force held over the following period.
    pub force_held: bool,
    /// The time (ns, in the channel's time base) of the first message: `t` is from here.
    pub start_ns: u64,
    /// The robot file the recording names (the twin's own attaches it): (name, TOML text).
    pub robot: Option<(String, String)>,
}

/// The schema name accepted.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// Topics of a replay's MCAP (`upsps-twin replay`), which is not a measured run.
pub const REPLAY_PREFIX: &str = "/replay/";

/// Reads a JointState channel of an MCAP file (the whole file in `bytes`): `topic` as
/// documented in the module, `joints` the names of q0..q3. Errors are one line, without the
/// file name.
pub fn read_mcap(
    bytes: &[u8],
    topic: Option<&str>,
    joints: &[String; 4],
) -> Result<JointSeries, McapReadError> {
    let summary = mcap::Summary::read(bytes).ok().flatten();
    if summary.as_ref().is_some_and(|sm| {
        sm.channels
            .values()
            .any(|c| c.topic.starts_with(REPLAY_PREFIX))
    }) {
        return Err(McapReadError::Replay);
    }
    let report = crate::record::inspect::read_run(bytes);
    let held = summary.is_some() && twin_recording(&report);
    let is_js = |ch: &mcap::Channel| {
        ch.message_encoding == "cdr"
            && ch
                .schema
                .as_ref()
                .is_some_and(|s| s.name == JOINT_STATE && s.encoding == "ros2msg")
    };
    // The topic: asked for; else /joint_states; else the only JointState channel.
    let mut target = topic.map(str::to_string);
    if target.is_none() {
        if let Some(sm) = &summary {
            let mut topics: Vec<String> = sm
                .channels
                .values()
                .filter(|c| is_js(c))
                .map(|c| c.topic.clone())
                .collect();
            topics.sort();
            topics.dedup();
            target = match topics.len() {
                0 => None,
                _ if topics.iter().any(|t| t == "/joint_states") => Some("/joint_states".into()),
                1 => topics.pop(),
                _ => return Err(McapReadError::SeveralChannels(topics)),
            };
        }
    }
    let stream = mcap::MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|e| McapReadError::Unreadable(e.to_string()))?;
    let mut topics_seen: Vec<String> = Vec::new();
    let mut chosen: Option<u16> = None;
    let mut run = JointSeries {
        force_held: held,
        robot: recorded_robot(&report),
        ..Default::default()
    };
    let mut index: Option<(Vec<String>, [usize; 4])> = None;
    // The channel's time base, chosen at its first message: (header stamps?, first time).
    let mut base: Option<(bool, u64)> = None;
    let mut count = 0usize;
    for msg in stream {
        let msg = match msg {
            Ok(m) => m,
            // A killed writer leaves a truncated tail: keep what was complete.
            Err(_) if !run.t.is_empty() => break,
            Err(e) => return Err(McapReadError::Unreadable(e.to_string())),
        };
        let ch = &msg.channel;
        if ch.topic.starts_with(REPLAY_PREFIX) {
            return Err(McapReadError::Replay);
        }
        if !is_js(ch) {
            continue;
        }
        if !topics_seen.contains(&ch.topic) {
            topics_seen.push(ch.topic.clone());
        }
        // Without a summary (a killed writer) the first JointState topic is taken.
        let target = target.get_or_insert_with(|| ch.topic.clone());
        if *target != ch.topic {
            continue;
        }
        chosen = Some(ch.id);
        count += 1;
        let fail = |error: MessageError| McapReadError::Message {
            topic: ch.topic.clone(),
            index: count,
            error,
        };
        let js = decode_joint_state(&msg.data).map_err(|e| fail(e.into()))?;
        if index.as_ref().is_none_or(|(names, _)| *names != js.name) {
            index = Some((
                js.name.clone(),
                joint_index(&js.name, joints).map_err(fail)?,
            ));
        }
        let idx = index.as_ref().map(|(_, i)| *i).unwrap_or_default();
        for (field, v) in [("position", &js.position), ("effort", &js.effort)] {
            if v.len() != js.name.len() {
                return Err(fail(MessageError::FieldCount {
                    field,
                    values: v.len(),
                    names: js.name.len(),
                }));
            }
        }
        let pick = |v: &[f64]| Vector4::new(v[idx[0]], v[idx[1]], v[idx[2]], v[idx[3]]);
        let (q, tau) = (pick(&js.position), pick(&js.effort));
        if q.iter().chain(tau.iter()).any(|v| !v.is_finite()) {
            return Err(fail(MessageError::NotFinite));
        }
        let stamped = js.stamp_ns > 0;
        let (base_stamped, t0) =
            *base.get_or_insert((stamped, if stamped { js.stamp_ns } else { msg.log_time }));
        if stamped != base_stamped {
            return Err(fail(MessageError::MixedTimeBase {
                stamped: base_stamped,
            }));
        }
        let stamp = if stamped { js.stamp_ns } else { msg.log_time };
        let t = (stamp as i128 - t0 as i128) as f64 * 1e-9;
        if let Some(&last) = run.t.last() {
            if t <= last {
                return Err(fail(MessageError::NotIncreasing { t, last }));
            }
        }
        run.start_ns = t0;
        run.t.push(t);
        run.q.push(q);
        run.tau.push(tau);
    }
    if chosen.is_none() {
        return Err(match topic {
            Some(t) if !topics_seen.is_empty() => McapReadError::NoSuchTopic {
                topic: echo(t),
                seen: topics_seen,
            },
            _ => McapReadError::NoChannel,
        });
    }
    Ok(run)
}

/// Where each of `joints` (q0..q3) is among a message's `names`; every name must be unique.
fn joint_index(names: &[String], joints: &[String; 4]) -> Result<[usize; 4], MessageError> {
    if let Some((_, n)) = names
        .iter()
        .enumerate()
        .find(|(i, n)| names[..*i].contains(n))
    {
        return Err(MessageError::DuplicateJoint(echo(n)));
    }
    let mut idx = [0; 4];
    for (i, want) in joints.iter().enumerate() {
        idx[i] =
            names
                .iter()
                .position(|n| n == want)
                .ok_or_else(|| MessageError::MissingJoint {
                    want: want.clone(),
                    names: names.to_vec(),
                })?;
    }
    Ok(idx)
}

/// The robot a recording names: the `robot` metadata record of the twin's own files.
fn recorded_robot(report: &crate::record::inspect::RunReport) -> Option<(String, String)> {
    let m = report.metadata("robot")?;
    Some((m.get("name")?.clone(), m.get("toml")?.clone()))
}

/// True for the twin's own recording at full rate (its `run` metadata record).
fn twin_recording(report: &crate::record::inspect::RunReport) -> bool {
    report.metadata("run").is_some_and(|m| {
        m.get("software")
            .is_some_and(|s| s.starts_with("upsps-twin"))
            && m.get("decimation").is_none_or(|d| d == "1")
    })
}

/// The fields of a JointState the reader needs.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStateMsg {
    pub stamp_ns: u64,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// A bounds-checked CDR (XCDR1) reader; alignment from the byte after the 4-byte header.
struct Cdr<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
}

impl Cdr<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.pos += (N - self.pos % N) % N;
        let s = self
            .b
            .get(self.pos..self.pos + N)
            .ok_or(CdrError::Truncated(self.pos + 4))?;
        self.pos += N;
        Ok(s.try_into().expect("N bytes"))
    }

    fn u32(&mut self) -> Result<u32, CdrError> {
        let a = self.take::<4>()?;
        Ok(if self.le {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        })
    }

    fn f64(&mut self) -> Result<f64, CdrError> {
        let a = self.take::<8>()?;
        Ok(if self.le {
            f64::from_le_bytes(a)
        } else {
            f64::from_be_bytes(a)
        })
    }

    /// A sequence length, bounded by the bytes left (a corrupt length cannot allocate wildly).
    fn len(&mut self, elem: usize) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(elem) > self.b.len().saturating_sub(self.pos) {
            return Err(CdrError::Length(n));
        }
        Ok(n)
    }

    fn string(&mut self) -> Result<String, CdrError> {
        let n = self.len(1)?;
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        let s = s.strip_suffix(&[0]).unwrap_or(s);
        String::from_utf8(s.to_vec()).map_err(|_| CdrError::NotUtf8)
    }

    fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

/// Decodes a CDR `sensor_msgs/msg/JointState`.
pub fn decode_joint_state(data: &[u8]) -> Result<JointStateMsg, CdrError> {
    if data.len() < 4 {
        return Err(CdrError::NoHeader);
    }
    let le = match data[1] {
        0x01 => true,
        0x00 => false,
        k => return Err(CdrError::Representation(k)),
    };
    let mut c = Cdr {
        b: &data[4..],
        pos: 0,
        le,
    };
    let sec = c.u32()? as i32;
    let nsec = c.u32()?;
    if sec < 0 {
        return Err(CdrError::NegativeSec(sec));
    }
    if nsec >= 1_000_000_000 {
        return Err(CdrError::Nanosec(nsec));
    }
    let _frame = c.string()?;
    let n = c.len(4)?;
    let name = (0..n).map(|_| c.string()).collect::<Result<Vec<_>, _>>()?;
    let position = c.f64_seq()?;
    let velocity = c.f64_seq()?;
    let effort = c.f64_seq()?;
    let stamp_ns = sec as u64 * 1_000_000_000 + nsec as u64;
    Ok(JointStateMsg {
        stamp_ns,
        name,
        position,
        velocity,
        effort,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::cdr::encode_joint_state;

    fn joint_names() -> [String; 4] {
        crate::robot::names::JOINT_NAMES.map(String::from)
    }

    #[test]
    fn decodes_what_the_recorder_encodes() {
        let mut buf = Vec::new();
        encode_joint_state(
            2_250_000_000,
            "base",
            &["leg1", "central"],
            &[0.3, 0.31],
            &[0.0, 0.1],
            &[5.0, 60.0],
            &mut buf,
        );
        let m = decode_joint_state(&buf).unwrap();
        assert_eq!(m.stamp_ns, 2_250_000_000);
        assert_eq!(m.name, ["leg1", "central"]);
        assert_eq!(m.position, [0.3, 0.31]);
        assert_eq!(m.effort, [5.0, 60.0]);
        let e = decode_joint_state(&buf[..buf.len() - 3]).unwrap_err();
        assert!(matches!(e, CdrError::Truncated(_)), "{e}");
        // nanosec at bytes 8..12 (after the 4-byte header and sec).
        let mut bad = buf.clone();
        bad[8..12].copy_from_slice(&1_000_000_000u32.to_le_bytes());
        assert_eq!(
            decode_joint_state(&bad).unwrap_err(),
            CdrError::Nanosec(1_000_000_000)
        );
    }

    #[test]
    fn a_joint_named_twice_is_refused() {
        let names: Vec<String> = ["central", "leg1", "leg2", "leg3", "leg1"]
            .map(String::from)
            .to_vec();
        let joints = joint_names();
        let e = joint_index(&names, &joints).unwrap_err();
        assert!(
            matches!(e, MessageError::DuplicateJoint(ref n) if n == "leg1"),
            "{e}"
        );
        assert_eq!(joint_index(&names[..4], &joints).unwrap(), [0, 1, 2, 3]);
    }
}
