//! The error type that names the file, the key and the allowed range, so that a user can act on
//! the one-line message the CLI prints; reading a config file.

use thiserror::Error;

/// A configuration file (robot, scenario, study) that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {msg}")]
    Parse { file: String, msg: String },
    /// A check across several keys (the trajectory against the robot, a run's size).
    #[error("{file}: {msg}")]
    Refused { file: String, msg: String },
    #[error("{file}: field `{field}` {msg}")]
    Invalid {
        file: String,
        field: String,
        msg: String,
    },
}

/// Reads a configuration file; the error names it.
pub fn read_config(path: &std::path::Path) -> Result<String, ConfigError> {
    use std::io::Read;
    let file = path.display().to_string();
    let io = |e| ConfigError::Io {
        file: file.clone(),
        source: e,
    };
    if std::fs::metadata(path).map_err(io)?.is_dir() {
        return Err(ConfigError::Refused {
            file,
            msg: "is a directory, not a config file".into(),
        });
    }
    // Bounded even for devices and pipes (`/dev/zero` would otherwise be read forever).
    let mut text = String::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_CONFIG_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_CONFIG_BYTES {
        return Err(ConfigError::Refused {
            file,
            msg: format!(
                "is larger than {MAX_CONFIG_BYTES} bytes, the most a config file may hold"
            ),
        });
    }
    Ok(text)
}

/// The largest config file read (16 MiB): far above any real one, small enough to hold.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

impl ConfigError {
    /// A TOML syntax or type error in `text` (the file's contents), on one line, located by
    /// line and column (1-based) as an editor shows them.
    pub fn parse(file: &str, text: &str, e: &toml::de::Error) -> Self {
        // toml's message spans several lines (a source excerpt); keep it on one line.
        let msg = e.message().trim().replace('\n', "; ");
        let at = e
            .span()
            .map(|s| {
                let (line, column) = line_column(text, s.start);
                format!(" (at line {line}, column {column})")
            })
            .unwrap_or_default();
        ConfigError::Parse {
            file: file.to_string(),
            msg: format!("malformed TOML: {msg}{at}"),
        }
    }
}

/// The 1-based line and column (in characters) of byte `offset` of `text`; an offset past the
/// end or inside a character counts as the end or that character.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_lines_and_characters() {
        assert_eq!(line_column("abc", 0), (1, 1));
        assert_eq!(line_column("a\nbc\nd", 4), (2, 3));
        assert_eq!(line_column("a\n\u{e9}x", 4), (2, 2));
        assert_eq!(line_column("ab", 99), (1, 3));
        let text = "a = 1\n\nb = 2x\n";
        let e = toml::from_str::<toml::Table>(text).unwrap_err();
        let m = ConfigError::parse("s.toml", text, &e).to_string();
        assert!(
            m.starts_with("s.toml: malformed TOML") && m.contains("(at line 3, column "),
            "{m}"
        );
        assert!(!m.contains("byte") && !m.contains('\n'), "{m}");
    }
}
