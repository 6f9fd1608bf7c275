//! [`WriterThread`]: the thread that owns the `mcap::Writer`. The loop's thread only encodes
//! messages into reused batches; the writer thread chunks, compresses and writes them in order,
//! so the file's bytes do not depend on timing and compression runs beside the simulation.
//!
//! A failed write (a full disk) stops the file where it failed: [`Guarded`] refuses every write
//! after the first error, so nothing (not even the `mcap::Writer`'s finish on drop) can add a
//! footer to a file with a hole in it. The file is left without its footer, which
//! `upsps-twin inspect` reports as unfinished, and the error names the file and the cause.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Writer};

use crate::run::recorder::RecordError;

/// Messages per batch handed to the writer thread (about 100 control periods).
const BATCH_MESSAGES: usize = 1024;
/// Batches in flight before the loop waits for the writer (bounds memory).
const BATCHES_IN_FLIGHT: usize = 16;

/// The MCAP writer of a run's file.
pub type McapFile = Writer<BufWriter<Guarded>>;

/// The run's file, refusing every write and seek after the first that failed.
pub struct Guarded {
    file: File,
    failed: bool,
}

impl Guarded {
    pub fn new(file: File) -> Self {
        Self {
            file,
            failed: false,
        }
    }

    fn guard<T>(&mut self, op: impl FnOnce(&mut File) -> std::io::Result<T>) -> std::io::Result<T> {
        if self.failed {
            return Err(std::io::Error::other(
                "an earlier write to this file failed",
            ));
        }
        let r = op(&mut self.file);
        self.failed = r.is_err();
        r
    }
}

impl Write for Guarded {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.guard(|f| f.write(buf))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.guard(|f| f.flush())
    }
}

impl std::io::Seek for Guarded {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.guard(|f| f.seek(pos))
    }
}

/// After a failed write: a file that got no byte at all is not left behind looking like an
/// output (one with bytes is kept, without its footer: unfinished).
pub fn discard_if_empty(path: &std::path::Path) {
    let empty = std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0);
    if empty {
        let _ = std::fs::remove_file(path);
    }
}

/// A write error naming the file.
pub fn werr(file: &str, e: impl std::fmt::Display) -> RecordError {
    RecordError::Write {
        file: file.to_string(),
        msg: e.to_string(),
    }
}

/// An MCAP error with its cause: the crate's I/O variant alone says only "I/O error".
pub fn mcap_msg(e: mcap::McapError) -> String {
    mcap_cause(&e)
}

fn mcap_cause(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => crate::config::outputs::io_text(io),
        other => other.to_string(),
    }
}

/// Why the writer thread stopped or cannot take a command; [`werr`] adds the file.
#[derive(Debug, thiserror::Error)]
pub enum WriterFault {
    #[error("{}", mcap_cause(.0))]
    Mcap(mcap::McapError),
    #[error("{}", crate::config::outputs::io_text(.0))]
    Flush(std::io::Error),
    #[error("cannot start the writer thread: {0}")]
    Spawn(std::io::Error),
    #[error("the writer thread panicked")]
    Panicked,
    #[error("the writer thread stopped early")]
    StoppedEarly,
    #[error("the file is already finished")]
    Finished,
}

/// Encoded messages, back to back in `data`; each entry's payload ends at its offset.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    msgs: Vec<(MessageHeader, usize)>,
}

/// What the loop's thread asks the writer thread to do, in order.
enum Cmd {
    Messages(Batch),
    Metadata(Metadata),
    Attachment(Attachment<'static>),
    Finish,
}

/// The writer thread: applies the commands in order, returns emptied batches for reuse.
fn writer_loop(mut w: McapFile, rx: Receiver<Cmd>, back: Sender<Batch>) -> Result<(), WriterFault> {
    for cmd in rx {
        match cmd {
            Cmd::Messages(mut b) => {
                let mut start = 0;
                for (header, end) in &b.msgs {
                    w.write_to_known_channel(header, &b.data[start..*end])
                        .map_err(WriterFault::Mcap)?;
                    start = *end;
                }
                b.data.clear();
                b.msgs.clear();
                let _ = back.send(b); // the recorder may be gone already: then drop it
            }
            Cmd::Metadata(m) => w.write_metadata(&m).map_err(WriterFault::Mcap)?,
            Cmd::Attachment(a) => w.attach(&a).map_err(WriterFault::Mcap)?,
            Cmd::Finish => break,
        }
    }
    w.finish().map_err(WriterFault::Mcap)?;
    w.into_inner().flush().map_err(WriterFault::Flush)
}

/// The loop's handle on the writer thread: queues messages (with per-channel sequence numbers),
/// metadata and attachments, and finishes the file.
pub struct WriterThread {
    tx: Option<SyncSender<Cmd>>,
    back: Receiver<Batch>,
    thread: Option<JoinHandle<Result<(), WriterFault>>>,
    batch: Batch,
    /// Last sequence number per channel id.
    seq: Vec<u32>,
    file: String,
    path: std::path::PathBuf,
}

impl WriterThread {
    /// Hands `w` (schemas and channels registered, ids up to `max_channel`) to a new thread.
    pub fn spawn(
        w: McapFile,
        path: &std::path::Path,
        max_channel: u16,
    ) -> Result<Self, RecordError> {
        let file = path.display().to_string();
        let (tx, rx) = sync_channel(BATCHES_IN_FLIGHT);
        let (back_tx, back) = channel();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || writer_loop(w, rx, back_tx))
            .map_err(|er| werr(&file, WriterFault::Spawn(er)))?;
        Ok(Self {
            tx: Some(tx),
            back,
            thread: Some(thread),
            batch: Batch::default(),
            seq: vec![0; usize::from(max_channel) + 1],
            file,
            path: path.to_path_buf(),
        })
    }

    fn discard_if_empty(&self) {
        discard_if_empty(&self.path);
    }

    /// The file being written.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// False once the file is finished (or the writer failed and was reported).
    pub fn is_open(&self) -> bool {
        self.tx.is_some()
    }

    /// Queues one message (its payload is copied into the current batch).
    pub fn write(&mut self, channel: u16, stamp: u64, data: &[u8]) -> Result<(), RecordError> {
        let seq = &mut self.seq[usize::from(channel)];
        *seq += 1;
        let header = MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: stamp,
            publish_time: stamp,
        };
        self.batch.data.extend_from_slice(data);
        self.batch.msgs.push((header, self.batch.data.len()));
        if self.batch.msgs.len() >= BATCH_MESSAGES {
            self.send_batch()?;
        }
        Ok(())
    }

    /// Queues a metadata record (after the messages queued so far).
    pub fn metadata(&mut self, m: Metadata) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(Cmd::Metadata(m))
    }

    /// Queues an attachment (after the messages queued so far).
    pub fn attachment(&mut self, a: Attachment<'static>) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(Cmd::Attachment(a))
    }

    /// Writes the summary section, closes the file and waits for the thread.
    pub fn finish(&mut self) -> Result<(), RecordError> {
        self.send_batch()?;
        self.send(Cmd::Finish)?;
        self.tx = None;
        match self.thread.take().map(|h| h.join()) {
            Some(Ok(Ok(()))) | None => Ok(()),
            Some(Ok(Err(e))) => {
                self.discard_if_empty();
                Err(werr(&self.file, e))
            }
            Some(Err(_)) => Err(werr(&self.file, WriterFault::Panicked)),
        }
    }

    /// Hands the current batch to the writer thread and takes an emptied one back.
    fn send_batch(&mut self) -> Result<(), RecordError> {
        if self.batch.msgs.is_empty() {
            return Ok(());
        }
        let next = self.back.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Cmd::Messages(full))
    }

    fn send(&mut self, cmd: Cmd) -> Result<(), RecordError> {
        let sent = match &self.tx {
            Some(tx) => tx.send(cmd).is_ok(),
            None => return Err(werr(&self.file, WriterFault::Finished)),
        };
        if sent {
            Ok(())
        } else {
            Err(self.join())
        }
    }

    /// Waits for the writer thread; the error it stopped with, if any.
    fn join(&mut self) -> RecordError {
        self.tx = None;
        let outcome = match self.thread.take() {
            Some(h) => match h.join() {
                Ok(Ok(())) => return werr(&self.file, WriterFault::StoppedEarly),
                Ok(Err(e)) => e,
                Err(_) => WriterFault::Panicked,
            },
            None => WriterFault::Finished,
        };
        self.discard_if_empty();
        werr(&self.file, outcome)
    }
}
