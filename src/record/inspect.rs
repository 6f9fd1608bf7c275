//! Reads a run's MCAP back for `upsps-twin inspect`: channels and message counts, time range,
//! metadata records and attachments, and whether the file is whole ([`super::integrity`]).
//! Works on a finalised file, on one whose writer was killed and on a damaged one: only the
//! records before the first incomplete or damaged one are read, so everything up to there is
//! reported.

use std::collections::BTreeMap;

use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;

use super::integrity::{check, Fault, Integrity};

/// One channel of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelReport {
    pub id: u16,
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
    pub messages: u64,
    /// Log times of the first and last message (ns).
    pub first_ns: Option<u64>,
    pub last_ns: Option<u64>,
}

/// An attachment's name, media type and size.
#[derive(Debug, Clone, PartialEq)]
pub struct AttachmentReport {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// What [`read_run`] found.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    pub channels: Vec<ChannelReport>,
    /// Metadata records in file order (name, key/values).
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub attachments: Vec<AttachmentReport>,
    pub chunks: u64,
    /// True when the file is finished and sound: [`Integrity::Intact`].
    pub finalised: bool,
    /// Where and why reading stopped before the end of the data, if it did.
    pub truncated: Option<String>,
    /// The verdict of [`super::integrity::check`].
    pub integrity: Integrity,
    /// Messages whose log time went backwards on their channel.
    pub non_monotonic: u64,
}

impl RunReport {
    pub fn message_count(&self) -> u64 {
        self.channels.iter().map(|c| c.messages).sum()
    }

    /// Earliest and latest log time over every channel (ns).
    pub fn time_range(&self) -> Option<(u64, u64)> {
        let first = self.channels.iter().filter_map(|c| c.first_ns).min()?;
        let last = self.channels.iter().filter_map(|c| c.last_ns).max()?;
        Some((first, last))
    }

    /// The key/values of the first metadata record called `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }

    pub fn channel(&self, topic: &str) -> Option<&ChannelReport> {
        self.channels.iter().find(|c| c.topic == topic)
    }
}

impl Default for Integrity {
    fn default() -> Self {
        Integrity::NotMcap(Fault::NotRead)
    }
}

/// Scans `bytes` (a whole MCAP file). Never fails nor panics: a file that is not MCAP at all is
/// reported as truncated at byte 0.
pub fn read_run(bytes: &[u8]) -> RunReport {
    let checked = check(bytes);
    let mut report = RunReport {
        finalised: checked.integrity == Integrity::Intact,
        chunks: checked.chunks,
        truncated: match &checked.integrity {
            Integrity::Intact => None,
            Integrity::Unfinished(why) | Integrity::Damaged(why) | Integrity::NotMcap(why) => {
                Some(why.to_string())
            }
        },
        integrity: checked.integrity,
        ..Default::default()
    };
    if matches!(report.integrity, Integrity::NotMcap(_)) {
        return report;
    }
    // Only the sound records are handed on: nothing past the damage is decoded.
    let bytes = &bytes[..checked.sound_until];
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut index: BTreeMap<u16, usize> = BTreeMap::new();
    let reader = match ChunkFlattener::new_with_options(bytes, Options::IgnoreEndMagic.into()) {
        Ok(r) => r,
        Err(e) => {
            report.truncated = Some(format!("not readable as MCAP: {e}"));
            return report;
        }
    };
    for rec in reader {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                // The first fault found is the one reported; this one may follow from it.
                if report.finalised {
                    report.integrity = Integrity::Damaged(Fault::Reader {
                        reason: e.to_string(),
                    });
                    report.finalised = false;
                    report.truncated = Some(format!("{e}"));
                }
                break;
            }
        };
        match rec {
            Record::Schema { header, .. } => {
                schemas.insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                if index.contains_key(&c.id) {
                    continue;
                }
                let (schema_name, schema_encoding) =
                    schemas.get(&c.schema_id).cloned().unwrap_or_default();
                index.insert(c.id, report.channels.len());
                report.channels.push(ChannelReport {
                    id: c.id,
                    topic: c.topic,
                    schema_name,
                    schema_encoding,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                    messages: 0,
                    first_ns: None,
                    last_ns: None,
                });
            }
            Record::Message { header, .. } => {
                if let Some(&i) = index.get(&header.channel_id) {
                    let c = &mut report.channels[i];
                    c.messages += 1;
                    if c.last_ns.is_some_and(|l| header.log_time < l) {
                        report.non_monotonic += 1;
                    }
                    c.first_ns.get_or_insert(header.log_time);
                    c.last_ns = Some(header.log_time);
                }
            }
            Record::ChunkIndex(_) => {}
            Record::Metadata(m) => report.metadata.push((m.name, m.metadata)),
            Record::Attachment { header, data, .. } => report.attachments.push(AttachmentReport {
                name: header.name,
                media_type: header.media_type,
                data: data.into_owned(),
            }),
            // The summary section repeats schemas and channels: the data section ends here.
            Record::DataEnd(_) => break,
            _ => {}
        }
    }
    report
}

/// Formats nanoseconds since the Unix epoch as an RFC 3339 UTC time.
pub fn format_time(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let frac = ns % 1_000_000_000;
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{frac:09}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_the_run_epoch() {
        assert_eq!(
            format_time(crate::record::mcap::RUN_EPOCH_NS + 1_500_000_000),
            "2024-06-01T00:00:01.500000000Z"
        );
        assert_eq!(format_time(0), "1970-01-01T00:00:00.000000000Z");
    }

    #[test]
    fn garbage_is_reported_not_panicked_on() {
        let r = read_run(b"not an mcap file");
        assert!(!r.finalised);
        assert!(r.truncated.is_some());
        assert!(r.channels.is_empty());
        assert!(matches!(r.integrity, Integrity::NotMcap(_)));
        let r = read_run(b"\x89MCAP0");
        assert!(
            matches!(r.integrity, Integrity::Unfinished(_)),
            "{:?}",
            r.integrity
        );
    }
}
