//! Whether a run's MCAP is whole: every record's length inside the file, every chunk's CRC and
//! lengths right, the data and summary sections' CRCs right, the footer and closing magic in
//! place. [`check`] walks the top-level records itself (so it can say which chunk is bad, by
//! index and byte offset) and hands each chunk, then the whole file, to the `mcap` crate's
//! [`LinearReader`] with CRC validation on. Every record's inner lengths (strings, maps, data)
//! are checked to fit in the record before the crate parses it.
//!
//! Allocation is bounded by the file: a length read from the file is checked against the bytes
//! left before anything is read, and the reader's record limit ([`allocation_limit`]) caps what
//! a chunk may claim to decompress to.

use mcap::records::op;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::mcap::CHUNK_SIZE;

/// The MCAP magic, at the start and at the end of a finished file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Opcode (1 byte) and length (8 bytes) before every record.
const RECORD_HEAD: usize = 9;

/// What [`check`] concluded.
#[derive(Debug, Clone, PartialEq)]
pub enum Integrity {
    /// Finished and sound.
    Intact,
    /// Not finished (no footer: the writer was killed, the disk filled, the file was cut); what
    /// is there is sound.
    Unfinished(Fault),
    /// Something present is wrong: a CRC, a length, an opcode.
    Damaged(Fault),
    /// Not an MCAP file at all (no magic).
    NotMcap(Fault),
}

/// What is wrong with a file, and where (byte offsets from the file's start).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Fault {
    #[error("the file ends inside the opening magic ({len} bytes)")]
    InMagic { len: usize },
    #[error("no MCAP magic at the start")]
    NoMagic,
    /// Not read at all (a report before [`check`]).
    #[error("not read")]
    NotRead,
    #[error("the file ends after {chunks} chunks without its footer")]
    NoFooter { chunks: u64 },
    #[error("the file ends inside a record header at offset {offset}")]
    InHeader { offset: usize },
    #[error("{at} was never completed (length unset)")]
    Incomplete { at: RecordAt },
    #[error("{at} claims {length} bytes; the file has {left} left")]
    PastEnd {
        at: RecordAt,
        length: u64,
        left: u64,
    },
    #[error("{at}: not a record opcode")]
    Opcode { at: RecordAt },
    #[error("{at}: {field}")]
    Field { at: RecordAt, field: FieldPastEnd },
    #[error("{at}: {read}")]
    Chunk { at: RecordAt, read: ReadFault },
    #[error("{at}: the footer is not followed by the magic")]
    Footer { at: RecordAt },
    /// The data or summary section, read through by the `mcap` crate.
    #[error(transparent)]
    Sections(ReadFault),
    #[error("the summary section cannot be read")]
    Summary,
    /// The `mcap` crate's reader, past the checks here (its message).
    #[error("{reason}")]
    Reader { reason: String },
}

/// A top-level record: a chunk by its index, any other by its opcode; and its offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordAt {
    Chunk { index: u64, offset: usize },
    Record { opcode: u8, offset: usize },
}

impl std::fmt::Display for RecordAt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordAt::Chunk { index, offset } => write!(f, "chunk {index} at offset {offset}"),
            RecordAt::Record { opcode, offset } => {
                write!(f, "record 0x{opcode:02x} at offset {offset}")
            }
        }
    }
}

/// A length inside a record that runs past the record's end (offset within the record).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a field at byte {at} claims {claims} bytes; {left} are left")]
pub struct FieldPastEnd {
    pub at: usize,
    pub claims: u64,
    pub left: u64,
}

/// What the `mcap` crate's reader found, or a record it yielded whose fields do not fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadFault {
    /// The crate's message (a CRC, a length, an opcode).
    #[error("{reason}")]
    Mcap { reason: String },
    #[error("a record 0x{opcode:02x} inside: {field}")]
    Inside { opcode: u8, field: FieldPastEnd },
}

/// The verdict, the number of chunk records seen, and how far the data can be trusted.
#[derive(Debug, Clone)]
pub struct Check {
    pub integrity: Integrity,
    pub chunks: u64,
    /// Bytes from the start that are whole records, all sound: what a reader may use.
    pub sound_until: usize,
}

/// The most a record, or a chunk once decompressed, may claim: 64 times the file (a zstd chunk
/// of this project's data compresses far less), and never under a few chunk sizes.
pub fn allocation_limit(file_len: usize) -> usize {
    file_len.saturating_mul(64).max(4 * CHUNK_SIZE as usize)
}

/// Feeds `bytes` to a [`LinearReader`] and drains it, checking the fields of every record it
/// yields ([`fields_fit`]); the first error, if any.
fn read_through(bytes: &[u8], options: LinearReaderOptions) -> Result<(), ReadFault> {
    let mut reader = LinearReader::new_with_options(options);
    let mut fed = 0;
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| ReadFault::Mcap {
            reason: e.to_string(),
        })? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data } => {
                fields_fit(opcode, data).map_err(|field| ReadFault::Inside { opcode, field })?
            }
        }
    }
    Ok(())
}

/// The fields of a record, in order, as far as their lengths go.
#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// A u32 length, then that many bytes (a string, a schema's data, an int map).
    Len32,
    /// A u64 length, then that many bytes (an attachment's data).
    Len64,
    /// A u32 byte length, then string pairs.
    StringMap,
}

/// The layout of each record that is parsed with strings or maps (the MCAP specification).
fn layout(opcode: u8) -> &'static [Field] {
    use Field::*;
    match opcode {
        op::HEADER => &[Len32, Len32],
        op::SCHEMA => &[Fixed(2), Len32, Len32, Len32],
        op::CHANNEL => &[Fixed(4), Len32, Len32, StringMap],
        op::MESSAGE => &[Fixed(22)],
        op::MESSAGE_INDEX => &[Fixed(2), Len32],
        op::CHUNK_INDEX => &[Fixed(32), Len32, Fixed(8), Len32, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Len32, Len32, Len64, Fixed(4)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Len32, Len32],
        op::STATISTICS => &[Fixed(42), Len32],
        op::METADATA => &[Len32, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Len32],
        _ => &[],
    }
}

/// Checks that every length inside a record fits in it, before the `mcap` crate allocates
/// what a length says (a string's length is allocated as read).
fn fields_fit(opcode: u8, data: &[u8]) -> Result<(), FieldPastEnd> {
    let mut at = 0usize;
    for f in layout(opcode) {
        at = field_end(data, at, *f)?;
    }
    Ok(())
}

/// Where field `f` starting at `at` ends, if it fits in `data`.
fn field_end(data: &[u8], at: usize, f: Field) -> Result<usize, FieldPastEnd> {
    let take = |at: usize, n: u64| -> Result<usize, FieldPastEnd> {
        let left = (data.len() - at) as u64;
        if n > left {
            Err(FieldPastEnd {
                at,
                claims: n,
                left,
            })
        } else {
            Ok(at + n as usize)
        }
    };
    let len = |at: usize, w: usize| -> Result<(usize, u64), FieldPastEnd> {
        let body = take(at, w as u64)?;
        let mut b = [0u8; 8];
        b[..w].copy_from_slice(&data[at..body]);
        Ok((body, u64::from_le_bytes(b)))
    };
    match f {
        Field::Fixed(n) => take(at, n as u64),
        Field::Len32 | Field::Len64 => {
            let (body, n) = len(at, if matches!(f, Field::Len32) { 4 } else { 8 })?;
            take(body, n)
        }
        Field::StringMap => {
            let (body, n) = len(at, 4)?;
            let end = take(body, n)?;
            let map = &data[..end];
            let mut p = body;
            while p < end {
                p = field_end(map, p, Field::Len32)?;
                p = field_end(map, p, Field::Len32)?;
            }
            Ok(end)
        }
    }
}

fn options(limit: usize) -> LinearReaderOptions {
    LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(limit)
}

/// Checks a whole MCAP file (see the module documentation). Never panics, whatever the bytes.
pub fn check(bytes: &[u8]) -> Check {
    let len = bytes.len();
    let limit = allocation_limit(len);
    let mut out = Check {
        integrity: Integrity::Intact,
        chunks: 0,
        sound_until: 0,
    };
    let walked = opening_magic(bytes)
        .and_then(|()| walk_records(bytes, limit, &mut out))
        .and_then(|()| sections(bytes, limit).map_err(Integrity::Damaged));
    match walked {
        Ok(()) => out.sound_until = len,
        Err(integrity) => out.integrity = integrity,
    }
    out
}

/// The opening magic, whole.
fn opening_magic(bytes: &[u8]) -> Result<(), Integrity> {
    let len = bytes.len();
    if len < MAGIC.len() {
        return Err(if MAGIC.starts_with(bytes) {
            Integrity::Unfinished(Fault::InMagic { len })
        } else {
            Integrity::NotMcap(Fault::NoMagic)
        });
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(Integrity::NotMcap(Fault::NoMagic));
    }
    Ok(())
}

/// The top-level records from the opening magic to the footer, each chunk read through;
/// counts the chunks and advances `sound_until` past every sound record.
fn walk_records(bytes: &[u8], limit: usize, out: &mut Check) -> Result<(), Integrity> {
    let len = bytes.len();
    // A file that ends with the magic was finished: a record running past the end is then a
    // damaged length, not a cut.
    let closed = len >= 2 * MAGIC.len() + RECORD_HEAD && bytes.ends_with(MAGIC);
    let past_end = |fault: Fault| {
        if closed {
            Integrity::Damaged(fault)
        } else {
            Integrity::Unfinished(fault)
        }
    };
    let mut pos = MAGIC.len();
    out.sound_until = pos;
    loop {
        let left = len - pos;
        if left == 0 {
            return Err(Integrity::Unfinished(Fault::NoFooter {
                chunks: out.chunks,
            }));
        }
        if left < RECORD_HEAD {
            return Err(past_end(Fault::InHeader { offset: pos }));
        }
        let opcode = bytes[pos];
        let rlen = u64::from_le_bytes(bytes[pos + 1..pos + RECORD_HEAD].try_into().unwrap());
        let avail = (left - RECORD_HEAD) as u64;
        let at = if opcode == op::CHUNK {
            RecordAt::Chunk {
                index: out.chunks,
                offset: pos,
            }
        } else {
            RecordAt::Record {
                opcode,
                offset: pos,
            }
        };
        if rlen == u64::MAX && opcode == op::CHUNK {
            // The writer's placeholder until the chunk is complete: the writer stopped inside it.
            return Err(past_end(Fault::Incomplete { at }));
        }
        if rlen > avail {
            return Err(past_end(Fault::PastEnd {
                at,
                length: rlen,
                left: avail,
            }));
        }
        let end = pos + RECORD_HEAD + rlen as usize;
        record(bytes, pos, end, at, limit).map_err(Integrity::Damaged)?;
        if opcode == op::CHUNK {
            out.chunks += 1;
        }
        if opcode == op::FOOTER {
            if end + MAGIC.len() != len || !closed {
                return Err(Integrity::Damaged(Fault::Footer { at }));
            }
            return Ok(());
        }
        pos = end;
        out.sound_until = pos;
    }
}

/// One whole top-level record `bytes[pos..end]`: a known opcode, fields that fit, and a chunk
/// that reads through with its CRC.
fn record(bytes: &[u8], pos: usize, end: usize, at: RecordAt, limit: usize) -> Result<(), Fault> {
    let opcode = bytes[pos];
    if opcode == 0 || (op::DATA_END < opcode && opcode < 0x80) {
        return Err(Fault::Opcode { at });
    }
    fields_fit(opcode, &bytes[pos + RECORD_HEAD..end])
        .map_err(|field| Fault::Field { at, field })?;
    if opcode == op::CHUNK {
        let one = options(limit)
            .with_skip_start_magic(true)
            .with_skip_end_magic(true);
        read_through(&bytes[pos..end], one).map_err(|read| Fault::Chunk { at, read })?;
    }
    Ok(())
}

/// Every chunk is sound: now the section CRCs and the summary, through the crate.
fn sections(bytes: &[u8], limit: usize) -> Result<(), Fault> {
    let whole = options(limit)
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_check_finishes_after_end_magic(true);
    read_through(bytes, whole).map_err(Fault::Sections)?;
    if !matches!(mcap::Summary::read(bytes), Ok(Some(_))) {
        return Err(Fault::Summary);
    }
    Ok(())
}
