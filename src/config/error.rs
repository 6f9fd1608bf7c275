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
    #[error("{file}: field `{field}` {msg}")]
    Invalid {
        file: String,
        field: String,
        msg: String,
    },
}

/// Reads a configuration file; the error names it.
pub fn read_config(path: &std::path::Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: path.display().to_string(),
        source: e,
    })
}

impl ConfigError {
    pub fn parse(file: &str, e: &toml::de::Error) -> Self {
        // toml's message spans several lines (a source excerpt); keep it on one line.
        let msg = e.message().trim().replace('\n', "; ");
        let at = e
            .span()
            .map(|s| format!(" (at byte {})", s.start))
            .unwrap_or_default();
        ConfigError::Parse {
            file: file.to_string(),
            msg: format!("malformed TOML: {msg}{at}"),
        }
    }
}
