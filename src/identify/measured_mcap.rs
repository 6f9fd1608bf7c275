//! The MCAP side of measured runs: a `sensor_msgs/msg/JointState` channel (schema encoding
//! `ros2msg`, message encoding `cdr`), picked by topic, its joints picked and ordered by name.
//!
//! Time is the message's header stamp (the measurement time), or its log time when the stamp
//! is zero. The twin's own recordings (a `run` metadata record written by `upsps-twin`, no
//! decimation) hold each commanded force over the following period; that is flagged so that
//! the samples align forces with accelerations ([`super::measured::MeasuredRun::force_held`]).

use mcap::read::Options;
use nalgebra::Vector4;

/// The four limbs' series as read from the channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointSeries {
    /// Seconds from the first message.
    pub t: Vec<f64>,
    pub q: Vec<Vector4<f64>>,
    pub tau: Vec<Vector4<f64>>,
    /// The twin's own recording: each force held over the following period.
    pub force_held: bool,
}

/// The schema name accepted.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// Reads a JointState channel of an MCAP file (the whole file in `bytes`): `topic` as
/// documented in the module, `joints` the names of q0..q3. Errors are one line, without the
/// file name.
pub fn read_mcap(
    bytes: &[u8],
    topic: Option<&str>,
    joints: &[String; 4],
) -> Result<JointSeries, String> {
    let err = |m: String| m;
    let summary = mcap::Summary::read(bytes).ok().flatten();
    let held = summary.is_some() && twin_recording(bytes);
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
                _ => {
                    return Err(err(format!(
                        "has several {JOINT_STATE} channels {topics:?}; pick one with --topic"
                    )))
                }
            };
        }
    }
    let stream = mcap::MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into())
        .map_err(|e| err(format!("not readable as MCAP: {e}")))?;
    let mut topics_seen: Vec<String> = Vec::new();
    let mut chosen: Option<u16> = None;
    let mut run = JointSeries {
        force_held: held,
        ..Default::default()
    };
    let mut index: Option<(Vec<String>, [usize; 4])> = None;
    let mut t0: Option<u64> = None;
    let mut count = 0usize;
    for msg in stream {
        let msg = match msg {
            Ok(m) => m,
            // A killed writer leaves a truncated tail: keep what was complete.
            Err(_) if !run.t.is_empty() => break,
            Err(e) => return Err(err(format!("not readable as MCAP: {e}"))),
        };
        let ch = &msg.channel;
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
        let js = decode_joint_state(&msg.data)
            .map_err(|m| err(format!("{} message {count}: {m}", ch.topic)))?;
        if index.as_ref().is_none_or(|(names, _)| *names != js.name) {
            let mut idx = [0; 4];
            for (i, want) in joints.iter().enumerate() {
                idx[i] = js.name.iter().position(|n| n == want).ok_or_else(|| {
                    err(format!(
                        "{} message {count}: joint '{want}' not among its names {:?}; pick the \
                         four limbs with --joints a,b,c,d",
                        ch.topic, js.name
                    ))
                })?;
            }
            index = Some((js.name.clone(), idx));
        }
        let idx = index.as_ref().map(|(_, i)| *i).unwrap_or_default();
        for (field, v) in [("position", &js.position), ("effort", &js.effort)] {
            if v.len() != js.name.len() {
                return Err(err(format!(
                    "{} message {count}: {} {field} values for {} names; every joint needs a \
                     {field} (limb length and actuator force)",
                    ch.topic,
                    v.len(),
                    js.name.len()
                )));
            }
        }
        let pick = |v: &[f64]| Vector4::new(v[idx[0]], v[idx[1]], v[idx[2]], v[idx[3]]);
        let (q, tau) = (pick(&js.position), pick(&js.effort));
        if q.iter().chain(tau.iter()).any(|v| !v.is_finite()) {
            return Err(err(format!(
                "{} message {count}: a position or effort is not finite",
                ch.topic
            )));
        }
        let stamp = if js.stamp_ns > 0 {
            js.stamp_ns
        } else {
            msg.log_time
        };
        let t = (stamp as i128 - *t0.get_or_insert(stamp) as i128) as f64 * 1e-9;
        if let Some(&last) = run.t.last() {
            if t <= last {
                return Err(err(format!(
                    "{} message {count}: time {t} s does not increase (previous {last} s); time \
                     must increase strictly",
                    ch.topic
                )));
            }
        }
        run.t.push(t);
        run.q.push(q);
        run.tau.push(tau);
    }
    if chosen.is_none() {
        return Err(err(match topic {
            Some(t) if !topics_seen.is_empty() => format!(
                "no {JOINT_STATE} channel on topic '{t}'; JointState topics: {topics_seen:?}"
            ),
            _ => format!("has no {JOINT_STATE} channel (cdr) with messages"),
        }));
    }
    Ok(run)
}

/// True for the twin's own recording at full rate (its `run` metadata record).
fn twin_recording(bytes: &[u8]) -> bool {
    let report = crate::record::inspect::read_run(bytes);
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
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        self.pos += (N - self.pos % N) % N;
        let s = self
            .b
            .get(self.pos..self.pos + N)
            .ok_or_else(|| format!("truncated at byte {} (CDR)", self.pos + 4))?;
        self.pos += N;
        Ok(s.try_into().expect("N bytes"))
    }

    fn u32(&mut self) -> Result<u32, String> {
        let a = self.take::<4>()?;
        Ok(if self.le {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        })
    }

    fn f64(&mut self) -> Result<f64, String> {
        let a = self.take::<8>()?;
        Ok(if self.le {
            f64::from_le_bytes(a)
        } else {
            f64::from_be_bytes(a)
        })
    }

    /// A sequence length, bounded by the bytes left (a corrupt length cannot allocate wildly).
    fn len(&mut self, elem: usize) -> Result<usize, String> {
        let n = self.u32()? as usize;
        if n.saturating_mul(elem) > self.b.len().saturating_sub(self.pos) {
            return Err(format!("sequence length {n} exceeds the message"));
        }
        Ok(n)
    }

    fn string(&mut self) -> Result<String, String> {
        let n = self.len(1)?;
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        let s = s.strip_suffix(&[0]).unwrap_or(s);
        String::from_utf8(s.to_vec()).map_err(|_| "a string is not UTF-8".to_string())
    }

    fn f64_seq(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

/// Decodes a CDR `sensor_msgs/msg/JointState`.
pub fn decode_joint_state(data: &[u8]) -> Result<JointStateMsg, String> {
    if data.len() < 4 {
        return Err("shorter than the CDR header".into());
    }
    let le = match data[1] {
        0x01 => true,
        0x00 => false,
        k => {
            return Err(format!(
                "CDR representation {k:#04x}; only CDR_LE/CDR_BE are read"
            ))
        }
    };
    let mut c = Cdr {
        b: &data[4..],
        pos: 0,
        le,
    };
    let sec = c.u32()? as i32;
    let nsec = c.u32()?;
    let _frame = c.string()?;
    let n = c.len(4)?;
    let name = (0..n).map(|_| c.string()).collect::<Result<Vec<_>, _>>()?;
    let position = c.f64_seq()?;
    let velocity = c.f64_seq()?;
    let effort = c.f64_seq()?;
    let stamp_ns = (sec.max(0) as u64) * 1_000_000_000 + nsec as u64;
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
        assert!(e.contains("truncated"), "{e}");
    }
}
