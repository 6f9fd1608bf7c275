//! [`McapRecorder`]: writes a run as a viewer-ready MCAP file, incrementally (zstd chunks), with
//! a summary section, metadata and attachments. Its channels are the rows of
//! [`super::channels::CHANNELS`], registered and written in table order.
//!
//! - Time: every message's log time, publish time and `timestamp` field is
//!   `RunInfo::start_ns` + the simulated time. The start is a fixed epoch
//!   ([`super::RUN_EPOCH_NS`]), never the wall clock, so the same inputs give the same bytes.
//! - Threads: the loop's thread only encodes messages; a writer thread
//!   ([`super::writer::WriterThread`]) owns the `mcap::Writer`.
//! - Finalisation: [`Recorder::finish`] writes the summary metrics and the run's status and
//!   closes the file; [`McapRecorder::abort`] does the same for a run that never started; if
//!   neither was called (a panic, an early return), dropping the recorder finalises the file with
//!   status `incomplete`. A killed process leaves a file readable up to its last finished chunk
//!   (`upsps-twin inspect` reads it; `mcap recover` or `rerun mcap convert --recover` repair it).
//! - Faults: the file is written in place, streaming, so a killed run stays readable under its
//!   name. A write that fails (a full disk) stops the run with the error, naming the file and
//!   the cause; the file keeps what was written, without its footer: `inspect` reports it
//!   unfinished. (A failed *run* is different: its file is finalised and says why.)

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::WriteOptions;

use super::channels::{acted, Cadence, CHANNELS};
use super::encoder::Encoder;
use super::metadata::{described, status_record, summary_records, write_opening, Status};
use super::run_info::RunInfo;
use super::writer::{discard_if_empty, mcap_msg, werr, Guarded, WriterThread};
use crate::plant::payload::schedule;
use crate::run::outcome::Summary;
use crate::run::recorder::{RecordError, Recorder, StepSample};

/// Target uncompressed chunk size (bytes): about 300 control periods per chunk, so a killed
/// run loses at most that much.
pub const CHUNK_SIZE: u64 = 512 * 1024;

const N: usize = CHANNELS.len();

/// Records a run into an MCAP file. See the module documentation.
pub struct McapRecorder {
    out: WriterThread,
    /// The channel id of each row of [`CHANNELS`].
    ids: [u16; N],
    /// Whether row k's channel is in the file.
    registered: [bool; N],
    /// For rows with a minimum interval: the earliest log time of their next message.
    next_ns: [u64; N],
    enc: Encoder,
    buf: Vec<u8>,
    start_ns: u64,
    last_ns: u64,
    recorded: u64,
    /// The scenario's plant events: log time of the step each takes effect, and the fields of
    /// its `/events` message; `next_event` is the first not yet written.
    events: Vec<(u64, [f64; 5])>,
    next_event: usize,
}

impl McapRecorder {
    /// Creates `path` and writes the schemas, channels, the run's metadata and attachments, and
    /// the messages sent once (the URDF).
    pub fn create(path: &Path, info: RunInfo) -> Result<Self, RecordError> {
        Self::open(path, info).inspect_err(|_| discard_if_empty(path))
    }

    fn open(path: &Path, info: RunInfo) -> Result<Self, RecordError> {
        let file = path.display().to_string();
        let enc = Encoder::new(&info).map_err(|e| werr(&file, e))?;
        let f = File::create(path).map_err(|e| werr(&file, format!("cannot create: {e}")))?;
        let opts = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0) // single-threaded: deterministic, and the run is the hot path
            .chunk_size(Some(CHUNK_SIZE))
            .compression_level(1) // zstd "fast": recording must cost less than the physics
            .library(format!("upsps-twin {}", env!("CARGO_PKG_VERSION")));
        let mut w = opts
            .create(BufWriter::with_capacity(256 * 1024, Guarded::new(f)))
            .map_err(|e| werr(&file, mcap_msg(e)))?;
        let e = |err: mcap::McapError| werr(&file, mcap_msg(err));

        let mut ids = [0u16; N];
        let mut registered = [true; N];
        for ((id, on), ch) in ids.iter_mut().zip(&mut registered).zip(&CHANNELS) {
            // The estimate's channels exist in a run with an estimator only: the file of a run
            // without one is what it always was.
            if ch.cadence == Cadence::Estimate && info.scenario.estimator.is_none() {
                *on = false;
                continue;
            }
            let s = &ch.schema;
            let schema = w
                .add_schema(&s.name(), s.encoding(), &s.data())
                .map_err(e)?;
            *id = w
                .add_channel(schema, ch.topic, ch.encoding, &described(ch.description))
                .map_err(e)?;
        }
        write_opening(&mut w, &info).map_err(e)?;

        let max_channel = ids.iter().copied().max().unwrap_or(0);
        let start = info.start_ns;
        let mut rec = Self {
            out: WriterThread::spawn(w, path, max_channel)?,
            ids,
            registered,
            next_ns: [start; N],
            enc,
            buf: Vec::with_capacity(4096),
            start_ns: start,
            last_ns: start,
            recorded: 0,
            events: event_messages(&info),
            next_event: 0,
        };
        for (k, ch) in CHANNELS.iter().enumerate() {
            if ch.cadence == Cadence::Once {
                rec.emit(k, None, start)?;
            }
        }
        Ok(rec)
    }

    /// Encodes row `k`'s message and queues it.
    fn emit(&mut self, k: usize, s: Option<&StepSample>, stamp: u64) -> Result<(), RecordError> {
        let written = self
            .enc
            .encode(&CHANNELS[k], s, stamp, &mut self.buf)
            .map_err(|e| werr(self.out.file(), e))?;
        if written {
            self.out.write(self.ids[k], stamp, &self.buf)?;
        }
        Ok(())
    }

    /// Writes the `/events` message of every event that took effect by `stamp` (before the
    /// sample's messages, so the file stays in time order).
    fn emit_events(&mut self, stamp: u64) -> Result<(), RecordError> {
        if self.next_event == self.events.len() {
            return Ok(());
        }
        let Some(k) = CHANNELS.iter().position(|c| c.cadence == Cadence::Event) else {
            return Ok(());
        };
        while let Some(&(at, values)) = self.events.get(self.next_event) {
            if at > stamp {
                break;
            }
            self.enc
                .encode_event(&CHANNELS[k], at, &values, &mut self.buf)
                .map_err(|e| werr(self.out.file(), e))?;
            self.out.write(self.ids[k], at, &self.buf)?;
            self.next_event += 1;
        }
        Ok(())
    }

    /// Periods recorded so far.
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// Writes the closing metadata records and the summary section, and waits for the writer.
    fn close(
        &mut self,
        status: &str,
        error: Option<&str>,
        summary: Option<&Summary>,
    ) -> Result<(), RecordError> {
        if !self.out.is_open() {
            return Ok(()); // already closed (or the writer failed and was reported)
        }
        let end = self.last_ns;
        if let Some(s) = summary {
            let (m, a) = summary_records(s, end).map_err(|er| werr(self.out.file(), er))?;
            self.out.metadata(m)?;
            self.out.attachment(a)?;
        }
        self.out.metadata(status_record(&Status {
            status,
            error,
            recorded_periods: self.recorded,
            simulated_time_s: summary
                .map_or((end - self.start_ns) as f64 * 1e-9, |s| s.simulated_time),
            steps: summary.map(|s| s.steps),
        }))?;
        self.out.finish()
    }

    /// Finalises the file of a run that could not start (or stopped outside the loop), with
    /// status `failed` and the error.
    pub fn abort(&mut self, error: &str) -> Result<(), RecordError> {
        self.close("failed", Some(error), None)
    }
}

impl Recorder for McapRecorder {
    fn record(&mut self, s: &StepSample) -> Result<(), RecordError> {
        let stamp = self.start_ns + (s.t * 1e9).round() as u64;
        self.last_ns = self.last_ns.max(stamp);
        self.emit_events(stamp)?;
        let control = acted(&s.control);
        for (k, ch) in CHANNELS.iter().enumerate() {
            let due = match ch.cadence {
                Cadence::Once | Cadence::Event => false,
                Cadence::Period => true,
                Cadence::Control => control,
                Cadence::Estimate => s.estimate.is_some(),
                Cadence::Every(period) | Cadence::ControlEvery(period) => {
                    let due = stamp >= self.next_ns[k]
                        && (control || matches!(ch.cadence, Cadence::Every(_)));
                    if due {
                        self.next_ns[k] = stamp + period;
                    }
                    due
                }
            };
            if due && self.registered[k] {
                self.emit(k, Some(s), stamp)?;
            }
        }
        self.recorded += 1;
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), RecordError> {
        let status = if summary.completed() {
            "completed"
        } else {
            "failed"
        };
        self.close(status, summary.error(), Some(summary))
    }
}

/// The `/events` messages of the run `info`: log time of each event's step and its fields.
fn event_messages(info: &RunInfo) -> Vec<(u64, [f64; 5])> {
    let s = &info.scenario;
    let dt = s.control_period;
    schedule(&s.events, dt, |e| *e)
        .into_iter()
        .map(|ev| {
            let at = info.start_ns + (ev.start(dt) * 1e9).round() as u64;
            let [x, y, z] = ev.value.payload_position;
            (at, [ev.value.time, ev.value.payload_mass, x, y, z])
        })
        .collect()
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // A panic or an early return: still leave a finalised file that says so.
        let _ = self.close(
            "incomplete",
            Some("the recorder was dropped before the run finished (panic or early exit)"),
            None,
        );
    }
}
