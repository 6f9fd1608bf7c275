//! Reading back what an identification report (`upsps-twin identify --json`) hands on to other
//! commands: four-per-limb figures such as `limb_coulomb_n` or `noise_std_n`.

/// An identification report whose figures cannot be read; names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum ReportFileError {
    #[error("{origin}: not JSON: {source}")]
    NotJson {
        origin: String,
        source: serde_json::Error,
    },
    #[error("{origin}: no `{key}` (an array of four numbers)")]
    Missing { origin: String, key: &'static str },
    #[error("{origin}: `{key}` must be four finite numbers >= 0")]
    NotFour { origin: String, key: &'static str },
}

/// A report's JSON, read past a byte-order mark as the CSV reader does.
pub struct ReportFile<'a> {
    value: serde_json::Value,
    origin: &'a str,
}

impl<'a> ReportFile<'a> {
    pub fn parse(text: &str, origin: &'a str) -> Result<Self, ReportFileError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let value = serde_json::from_str(text).map_err(|source| ReportFileError::NotJson {
            origin: origin.to_string(),
            source,
        })?;
        Ok(Self { value, origin })
    }

    /// The four finite, non-negative numbers under `key`.
    pub fn four(&self, key: &'static str) -> Result<[f64; 4], ReportFileError> {
        let a = self
            .value
            .get(key)
            .and_then(|a| a.as_array())
            .ok_or_else(|| ReportFileError::Missing {
                origin: self.origin.to_string(),
                key,
            })?;
        let n: Vec<f64> = a.iter().filter_map(|x| x.as_f64()).collect();
        if n.len() != 4 || a.len() != 4 || !n.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err(ReportFileError::NotFour {
                origin: self.origin.to_string(),
                key,
            });
        }
        Ok([n[0], n[1], n[2], n[3]])
    }
}
