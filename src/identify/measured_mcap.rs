//! The MCAP side of measured runs: a `sensor_msgs/msg/JointState` channel (schema encoding
//! `ros2msg`, message encoding `cdr`), picked by topic, its joints picked and ordered by name.
//!
//! Time is the messages' header stamp (the measurement time), or their log time when the first
//! message's stamp is zero: chosen once per channel, so that one unstamped message cannot mix
//! two clocks (such a message is refused). The twin's own recordings (a `run` metadata record written by `upsps-twin`, no
//! decimation) hold each commanded force over the following period; that is flagged so that
//! the samples align forces with accelerations ([`super::measured::MeasuredRun::force_held`]).

use std::collections::BTreeMap;
use std::io::Read;
use std::ops::ControlFlow;

use mcap::records::{op, Record};
use nalgebra::Vector4;

use super::mcap_stream::for_each_record;
use super::run_memory::MemoryError;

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
    /// The run does not fit in memory ([`super::run_memory`]).
    #[error("{0}")]
    Memory(#[from] MemoryError),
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
    /// Where and why the file ended early, when it did after some samples.
    pub truncated: Option<String>,
}

/// The schema name accepted.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// Topics of a replay's MCAP (`upsps-twin replay`), which is not a measured run.
pub const REPLAY_PREFIX: &str = "/replay/";

/// What the first pass over the file finds: its channels, its metadata, and how many messages
/// each channel holds (to size the run before it is read).
#[derive(Default)]
struct FileHeader {
    /// Channel id -> (topic, a JointState channel in CDR).
    channels: BTreeMap<u16, (String, bool)>,
    /// The first metadata record of each name.
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Messages per channel id.
    messages: BTreeMap<u16, u64>,
    /// A summary section: the file was finished by its writer.
    summary: bool,
}

impl FileHeader {
    /// Reads everything but the messages' payloads. A damaged file is read up to the damage
    /// (a killed writer's file keeps its complete records), which is returned beside.
    fn scan<R: Read>(input: R) -> (Self, Option<String>) {
        let mut h = FileHeader::default();
        let mut schemas: BTreeMap<u16, bool> = BTreeMap::new();
        let damage = for_each_record(input, |opcode, data| {
            match opcode {
                op::MESSAGE => {
                    if let Some(id) = data.get(..2) {
                        *h.messages
                            .entry(u16::from_le_bytes([id[0], id[1]]))
                            .or_default() += 1;
                    }
                }
                op::SCHEMA | op::CHANNEL | op::METADATA | op::FOOTER => {
                    match mcap::parse_record(opcode, data) {
                        Ok(Record::Schema { header, .. }) => {
                            let js = header.name == JOINT_STATE && header.encoding == "ros2msg";
                            schemas.entry(header.id).or_insert(js);
                        }
                        Ok(Record::Channel(c)) => {
                            let js = c.message_encoding == "cdr"
                                && schemas.get(&c.schema_id).copied().unwrap_or(false);
                            h.channels.entry(c.id).or_insert((c.topic, js));
                        }
                        Ok(Record::Metadata(m)) => {
                            h.metadata.entry(m.name).or_insert(m.metadata);
                        }
                        Ok(Record::Footer(f)) => h.summary = f.summary_start != 0,
                        _ => {}
                    }
                }
                _ => {}
            }
            ControlFlow::Continue(())
        });
        (h, damage.err().map(|e| e.to_string()))
    }

    /// The JointState topics, sorted, each once.
    fn joint_state_topics(&self) -> Vec<String> {
        let mut topics: Vec<String> = self
            .channels
            .values()
            .filter(|(_, js)| *js)
            .map(|(t, _)| t.clone())
            .collect();
        topics.sort();
        topics.dedup();
        topics
    }
}

/// Reads a JointState channel of an MCAP file, streamed in two passes over what `open` opens
/// (the channels and metadata, then the messages): memory holds the run's samples, not the
/// file. `topic` as documented in the module, `joints` the names of q0..q3; `fits` is asked
/// with the run's sample count before the messages are read. Errors are one line, without the
/// file name.
pub fn read_mcap<R: Read>(
    mut open: impl FnMut() -> std::io::Result<R>,
    topic: Option<&str>,
    joints: &[String; 4],
    fits: impl FnOnce(u64) -> Result<(), MemoryError>,
) -> Result<JointSeries, McapReadError> {
    let unreadable = |e: std::io::Error| McapReadError::Unreadable(e.to_string());
    let (header, damage) = FileHeader::scan(open().map_err(unreadable)?);
    if header
        .channels
        .values()
        .any(|(t, _)| t.starts_with(REPLAY_PREFIX))
    {
        return Err(McapReadError::Replay);
    }
    let held = header.summary && twin_recording(header.metadata.get("run"));
    // The topic: asked for; else /joint_states; else the only JointState channel.
    let mut topics = header.joint_state_topics();
    if let (true, Some(e)) = (topics.is_empty(), &damage) {
        return Err(McapReadError::Unreadable(e.clone()));
    }
    let target = match topic {
        Some(t) => t.to_string(),
        None if topics.iter().any(|t| t == "/joint_states") => "/joint_states".into(),
        None if topics.len() == 1 => topics.pop().expect("one topic"),
        None if topics.is_empty() => return Err(McapReadError::NoChannel),
        None => return Err(McapReadError::SeveralChannels(topics)),
    };
    let ids: Vec<u16> = header
        .channels
        .iter()
        .filter(|(_, (t, js))| *js && *t == target)
        .map(|(id, _)| *id)
        .collect();
    let count: u64 = ids
        .iter()
        .map(|id| header.messages.get(id).copied().unwrap_or(0))
        .sum();
    if count == 0 {
        return Err(match topic {
            Some(t) if !topics.is_empty() => McapReadError::NoSuchTopic {
                topic: echo(t),
                seen: topics,
            },
            _ => McapReadError::NoChannel,
        });
    }
    fits(count)?;
    let mut reader = SeriesReader {
        joints,
        run: JointSeries {
            force_held: held,
            robot: recorded_robot(header.metadata.get("robot")),
            ..Default::default()
        },
        index: None,
        base: None,
        count: 0,
    };
    reader.reserve(count);
    let mut failed = None;
    let streamed = for_each_record(open().map_err(unreadable)?, |opcode, data| {
        if opcode != op::MESSAGE {
            return ControlFlow::Continue(());
        }
        let Ok(Record::Message { header: m, data }) = mcap::parse_record(opcode, data) else {
            return ControlFlow::Continue(());
        };
        if !ids.contains(&m.channel_id) {
            return ControlFlow::Continue(());
        }
        match reader.push(&data, m.log_time) {
            Ok(()) => ControlFlow::Continue(()),
            Err(error) => {
                failed = Some(McapReadError::Message {
                    topic: target.clone(),
                    index: reader.count,
                    error,
                });
                ControlFlow::Break(())
            }
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    match streamed {
        // A killed writer leaves a truncated tail: keep what was complete, and say so.
        Err(e) if !reader.run.t.is_empty() => {
            let last = reader.run.t.last().copied().unwrap_or_default();
            reader.run.truncated = Some(format!(
                "ends early after t = {last:.3} s ({e}): an unfinished or damaged file; its {} complete \
                 samples are the run",
                reader.run.t.len()
            ));
        }
        Err(e) => return Err(McapReadError::Unreadable(e.to_string())),
        Ok(()) => {}
    }
    Ok(reader.run)
}

/// The chosen channel's messages turned into the series, one at a time.
struct SeriesReader<'a> {
    joints: &'a [String; 4],
    run: JointSeries,
    /// The joint names of the last message and where q0..q3 are among them.
    index: Option<(Vec<String>, [usize; 4])>,
    /// The channel's time base, chosen at its first message: (header stamps?, first time).
    base: Option<(bool, u64)>,
    /// Messages read (1-based index of the last).
    count: usize,
}

impl SeriesReader<'_> {
    /// Room for `n` samples, once: the compact arrays are all the run holds.
    fn reserve(&mut self, n: u64) {
        let n = usize::try_from(n).unwrap_or(usize::MAX);
        self.run.t.reserve_exact(n);
        self.run.q.reserve_exact(n);
        self.run.tau.reserve_exact(n);
    }

    fn push(&mut self, data: &[u8], log_time: u64) -> Result<(), MessageError> {
        self.count += 1;
        let js = decode_joint_state(data)?;
        if self
            .index
            .as_ref()
            .is_none_or(|(names, _)| *names != js.name)
        {
            self.index = Some((js.name.clone(), joint_index(&js.name, self.joints)?));
        }
        let idx = self.index.as_ref().map(|(_, i)| *i).unwrap_or_default();
        for (field, v) in [("position", &js.position), ("effort", &js.effort)] {
            if v.len() != js.name.len() {
                return Err(MessageError::FieldCount {
                    field,
                    values: v.len(),
                    names: js.name.len(),
                });
            }
        }
        let pick = |v: &[f64]| Vector4::new(v[idx[0]], v[idx[1]], v[idx[2]], v[idx[3]]);
        let (q, tau) = (pick(&js.position), pick(&js.effort));
        if q.iter().chain(tau.iter()).any(|v| !v.is_finite()) {
            return Err(MessageError::NotFinite);
        }
        let stamped = js.stamp_ns > 0;
        let (base_stamped, t0) = *self
            .base
            .get_or_insert((stamped, if stamped { js.stamp_ns } else { log_time }));
        if stamped != base_stamped {
            return Err(MessageError::MixedTimeBase {
                stamped: base_stamped,
            });
        }
        let stamp = if stamped { js.stamp_ns } else { log_time };
        let t = (stamp as i128 - t0 as i128) as f64 * 1e-9;
        if let Some(&last) = self.run.t.last() {
            if t <= last {
                return Err(MessageError::NotIncreasing { t, last });
            }
        }
        self.run.start_ns = t0;
        self.run.t.push(t);
        self.run.q.push(q);
        self.run.tau.push(tau);
        Ok(())
    }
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
fn recorded_robot(robot: Option<&BTreeMap<String, String>>) -> Option<(String, String)> {
    let m = robot?;
    Some((m.get("name")?.clone(), m.get("toml")?.clone()))
}

/// True for the twin's own recording at full rate (its `run` metadata record).
fn twin_recording(run: Option<&BTreeMap<String, String>>) -> bool {
    run.is_some_and(|m| {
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
