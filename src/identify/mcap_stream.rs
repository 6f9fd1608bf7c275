//! An MCAP file read record by record from a reader, one chunk decompressed at a time: memory
//! bounded by the largest record ([`MAX_RECORD_BYTES`]), never by the file.

use std::io::Read;
use std::ops::ControlFlow;

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// The largest record (a chunk, decompressed) read: beyond any JointState recording's chunks
/// (the twin writes chunks of a few hundred KB), a bound on what a corrupt length can claim.
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// Why a stream stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    #[error("{0}")]
    Mcap(#[from] mcap::McapError),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// Hands every record of `input` (opcode, body; chunks opened) to `each` in file order, until
/// `each` breaks or the file ends. An unreadable or damaged file stops with its error, after
/// the records before the damage were handed on.
pub fn for_each_record<R: Read>(
    mut input: R,
    mut each: impl FnMut(u8, &[u8]) -> ControlFlow<()>,
) -> Result<(), StreamError> {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(MAX_RECORD_BYTES),
    );
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = read_some(&mut input, reader.insert(need))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if each(opcode, data).is_break() {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}

/// One read, retried when interrupted.
fn read_some<R: Read>(input: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}
