//! `upsps-twin inspect RUN.mcap`: what a run's file holds, from a terminal: channels with
//! message counts, duration, the run's metadata (scenario, robot, status) and summary metrics.
//!
//! Exit status: 0 for a finished, sound file (whatever the run's own status); 1 when the file
//! cannot be read or is not MCAP; [`EXIT_DAMAGED`] when a chunk, a length or a CRC is wrong;
//! [`EXIT_UNFINISHED`] when the file has no footer (killed, cut, or its disk filled). What
//! could be read is printed either way, and one line on stderr says what is wrong.

use std::path::PathBuf;

use std::io::Write;

use anyhow::{bail, Context, Result};

use upsps_twin::record::inspect::{format_time, read_run, RunReport};
use upsps_twin::record::integrity::Integrity;
use upsps_twin::run::outcome::{format_table, Summary};

#[derive(clap::Args)]
pub struct InspectArgs {
    /// The run's MCAP file.
    pub file: PathBuf,
    /// Print long metadata values (TOML files, JSON) in full.
    #[arg(long)]
    pub full: bool,
}

/// Metadata values longer than this many lines are abbreviated unless `--full`.
const SHORT_LINES: usize = 1;

/// Exit status of a file whose chunks, lengths or CRCs are wrong.
pub const EXIT_DAMAGED: i32 = 2;
/// Exit status of a file without its footer.
pub const EXIT_UNFINISHED: i32 = 3;

pub fn run(args: &InspectArgs) -> Result<()> {
    let path = &args.file;
    // A device or a pipe (`/dev/zero`) would be read without end.
    let meta =
        std::fs::metadata(path).with_context(|| format!("{}: cannot read", path.display()))?;
    if !meta.is_file() {
        bail!("{}: not a regular file", path.display());
    }
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let r = read_run(&bytes);
    let (code, verdict) = match &r.integrity {
        Integrity::Intact => (0, String::new()),
        Integrity::Unfinished(why) => (EXIT_UNFINISHED, why.to_string()),
        Integrity::Damaged(why) => (EXIT_DAMAGED, why.to_string()),
        Integrity::NotMcap(why) => bail!("{}: not a readable MCAP file: {why}", path.display()),
    };
    if bytes.is_empty() {
        bail!("{}: empty file, not a readable MCAP file", path.display());
    }
    // Written, not printed: a closed pipe (`| head`) ends the output quietly, not in a panic.
    let mut out = std::io::stdout().lock();
    let _ = write!(out, "{}", render(path, bytes.len(), &r, args.full)).and_then(|()| out.flush());
    if code != 0 {
        let what = if code == EXIT_DAMAGED {
            "damaged"
        } else {
            "unfinished"
        };
        eprintln!("error: {}: {what}: {verdict}", path.display());
        std::process::exit(code);
    }
    Ok(())
}

/// Whether the file is a run written by upsps-twin (its `run` metadata record says so).
fn is_twin_run(r: &RunReport) -> bool {
    r.metadata("run")
        .and_then(|m| m.get("software"))
        .is_some_and(|s| s.starts_with("upsps-twin"))
}

fn render(path: &std::path::Path, size: usize, r: &RunReport, full: bool) -> String {
    let mut out = format!(
        "file      {} ({:.2} MB)\n",
        path.display(),
        size as f64 / 1e6
    );
    out += &match &r.integrity {
        Integrity::Intact => format!(
            "finalised yes (summary section, {} chunks, every CRC checked)\n",
            r.chunks
        ),
        Integrity::Damaged(why) => format!(
            "finalised NO: DAMAGED: {why}; read up to there ({} sound chunks)\n",
            r.chunks
        ),
        _ => "finalised NO: the writer did not finish (killed? disk full?); `mcap recover` \
              repairs it\n"
            .into(),
    };
    if let (Some(t), Integrity::Unfinished(_)) = (&r.truncated, &r.integrity) {
        out += &format!("truncated {t}\n");
    }
    if let Some((a, b)) = r.time_range() {
        out += &format!(
            "duration  {:.3} s ({} .. {})\n",
            (b - a) as f64 * 1e-9,
            format_time(a),
            format_time(b)
        );
    }
    out += &format!(
        "messages  {}{}\n\n",
        r.message_count(),
        if r.non_monotonic > 0 {
            format!(" ({} with log time going backwards!)", r.non_monotonic)
        } else {
            String::new()
        }
    );

    channels(&mut out, r);
    if !r.attachments.is_empty() {
        out += "\nattachments\n";
        for a in &r.attachments {
            out += &format!("  {} ({}, {} B)\n", a.name, a.media_type, a.data.len());
        }
    }
    metadata(&mut out, r, full);
    summary(&mut out, r);
    out
}

/// The channel table, its columns as wide as their longest entry.
fn channels(out: &mut String, r: &RunReport) {
    let w_topic = r
        .channels
        .iter()
        .map(|c| c.topic.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let w_schema = r
        .channels
        .iter()
        .map(|c| c.schema_name.len())
        .max()
        .unwrap_or(6)
        .max(6);
    *out += &format!(
        "{:<w_topic$}  {:<w_schema$}  {:<18}  {:>8}\n",
        "topic", "schema", "encoding", "messages"
    );
    for c in &r.channels {
        let enc = format!("{}/{}", c.schema_encoding, c.message_encoding);
        *out += &format!(
            "{:<w_topic$}  {:<w_schema$}  {:<18}  {:>8}\n",
            c.topic, c.schema_name, enc, c.messages
        );
    }
}

/// The metadata records but the summary; long values only with `--full`.
fn metadata(out: &mut String, r: &RunReport, full: bool) {
    *out += "\nmetadata\n";
    for (name, kv) in &r.metadata {
        if name == "summary" {
            continue; // printed as a table below
        }
        *out += &format!("  [{name}]\n");
        for (k, v) in kv {
            let lines = v.lines().count();
            if !full && lines > SHORT_LINES {
                *out += &format!("    {k} = ({lines} lines; --full prints them)\n");
            } else if lines > 1 {
                *out += &format!("    {k} =\n");
                for l in v.lines() {
                    *out += &format!("      {l}\n");
                }
            } else {
                *out += &format!("    {k} = {v}\n");
            }
        }
    }
}

/// The run's summary as the table `simulate` prints.
fn summary(out: &mut String, r: &RunReport) {
    *out += "\nsummary\n";
    match r.metadata("summary").and_then(|m| m.get("json")) {
        // A file from another writer (a ROS 2 bag) has no run to summarise.
        None if !is_twin_run(r) => *out += "  (none: not a run of upsps-twin)\n",
        None => *out += "  (none: the run did not finish)\n",
        Some(json) => match serde_json::from_str::<Summary>(json) {
            Ok(s) => {
                for l in format_table(&s).lines() {
                    *out += &format!("  {l}\n");
                }
            }
            Err(_) => {
                for l in json.lines() {
                    *out += &format!("  {l}\n");
                }
            }
        },
    }
}
