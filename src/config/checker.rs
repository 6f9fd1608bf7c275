//! The range checker every config file's validation uses.

use super::ConfigError;

/// The range checks of every config file's validation: each failure is a
/// [`ConfigError::Invalid`] naming the file, the key and the allowed range, e.g.
/// `s.toml: field `duration` is -1; allowed range (0, 3600]`. Bounds print as written in the
/// interval; an infinite bound (or `f64::MAX`, `usize::MAX`) prints as `inf`, and an interval
/// open at `inf` refuses infinity. NaN is outside every range.
#[derive(Debug, Clone, Copy)]
pub struct Checker<'a> {
    file: &'a str,
    /// Prepended with a dot to every key (`controller.ga` for `[controller.ga]`), or empty.
    prefix: &'a str,
}

impl<'a> Checker<'a> {
    /// Checks for the file (or source) `file`; keys are full dotted paths.
    pub fn new(file: &'a str) -> Self {
        Self { file, prefix: "" }
    }

    /// Checks of one section: every key is `section.key`.
    pub fn section(file: &'a str, section: &'a str) -> Self {
        Self {
            file,
            prefix: section,
        }
    }

    /// The error for `key` with a free-form message (after "field `key` ").
    pub fn invalid(&self, key: &str, msg: impl Into<String>) -> ConfigError {
        let field = if self.prefix.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.prefix)
        };
        ConfigError::Invalid {
            file: self.file.to_string(),
            field,
            msg: msg.into(),
        }
    }

    /// lo < v <= hi.
    pub fn range_open_closed(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<(), ConfigError> {
        self.interval(key, v, (lo, true), (hi, false))
    }

    /// lo <= v <= hi.
    pub fn range_closed(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        self.interval(key, v, (lo, false), (hi, false))
    }

    /// lo <= v < hi.
    pub fn range_closed_open(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<(), ConfigError> {
        self.interval(key, v, (lo, false), (hi, true))
    }

    /// lo < v < hi.
    pub fn range_open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        self.interval(key, v, (lo, true), (hi, true))
    }

    /// 0 < v < inf.
    pub fn positive(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.range_open(key, v, 0.0, f64::INFINITY)
    }

    /// 0 <= v < inf.
    pub fn non_negative(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.interval(key, v, (0.0, false), (f64::INFINITY, true))
    }

    /// v is a finite number.
    pub fn finite(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!("is {}; must be a finite number", number_text(v)),
            ))
        }
    }

    /// Every entry of `vs` is a finite number.
    pub fn finite_array(&self, key: &str, vs: &[f64]) -> Result<(), ConfigError> {
        match vs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            None => Ok(()),
            Some((i, v)) => Err(self.invalid(
                key,
                format!("has a non-finite entry {v} (index {i}); every entry must be finite"),
            )),
        }
    }

    /// `check` on every entry of `vs`, the key of entry i being `key[i]`.
    pub fn each(
        &self,
        key: &str,
        vs: &[f64],
        check: impl Fn(&Self, &str, f64) -> Result<(), ConfigError>,
    ) -> Result<(), ConfigError> {
        for (i, v) in vs.iter().enumerate() {
            check(self, &format!("{key}[{i}]"), *v)?;
        }
        Ok(())
    }

    /// lo <= n <= hi (`usize::MAX` prints as `inf`, open).
    pub fn int_range(&self, key: &str, n: usize, lo: usize, hi: usize) -> Result<(), ConfigError> {
        if (lo..=hi).contains(&n) {
            Ok(())
        } else {
            let hi = if hi == usize::MAX {
                "inf)".to_string()
            } else {
                format!("{hi}]")
            };
            Err(self.invalid(key, format!("is {n}; allowed range [{lo}, {hi}")))
        }
    }

    /// v within the interval from `lo` to `hi`, each (bound, open).
    fn interval(
        &self,
        key: &str,
        v: f64,
        (lo, lo_open): (f64, bool),
        (hi, hi_open): (f64, bool),
    ) -> Result<(), ConfigError> {
        let above = if lo_open { v > lo } else { v >= lo };
        let below = if hi_open { v < hi } else { v <= hi };
        if above && below {
            Ok(())
        } else {
            Err(self.invalid(
                key,
                format!(
                    "is {}; allowed range {}",
                    number_text(v),
                    interval_text(lo, lo_open, hi, hi_open)
                ),
            ))
        }
    }
}

/// A number as a user reads it: `1e300`, not three hundred digits; `0.25` as written.
pub fn number_text(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Text from a file or a flag as an error message echoes it: control characters (a newline,
/// an escape sequence) escaped, so that the message stays one line and cannot drive a terminal.
pub fn echo(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_debug().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// `(lo, hi]` and the like, with `inf` for an infinite or `f64::MAX` bound.
fn interval_text(lo: f64, lo_open: bool, hi: f64, hi_open: bool) -> String {
    format!(
        "{}{}, {}{}",
        if lo_open { '(' } else { '[' },
        bound_text(lo),
        bound_text(hi),
        if hi_open { ')' } else { ']' }
    )
}

/// A bound as a user reads it: `inf` / `-inf` for infinity and for `f64::MAX` / `f64::MIN`,
/// `1e9` rather than `1000000000`.
fn bound_text(v: f64) -> String {
    if v >= f64::MAX {
        "inf".into()
    } else if v <= f64::MIN {
        "-inf".into()
    } else {
        number_text(v)
    }
}

impl ConfigError {
    /// The same error with a reason appended to its message: `... (note)`.
    pub fn noted(self, note: &str) -> Self {
        match self {
            ConfigError::Invalid { file, field, msg } => ConfigError::Invalid {
                file,
                field,
                msg: format!("{msg} ({note})"),
            },
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(r: Result<(), ConfigError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn checks_name_file_key_and_a_readable_range() {
        let c = Checker::new("s.toml");
        assert!(c.range_open_closed("duration", 3600.0, 0.0, 3600.0).is_ok());
        assert_eq!(
            msg(c.range_open_closed("duration", 0.0, 0.0, 3600.0)),
            "s.toml: field `duration` is 0; allowed range (0, 3600]"
        );
        // f64::MAX and infinity both print as inf; the open end refuses infinity and NaN.
        let e = msg(c.positive("controller.force_limit[0]", f64::INFINITY));
        assert!(e.ends_with("is inf; allowed range (0, inf)"), "{e}");
        let e = msg(c.range_open("limits.max_jacobian_condition", 1.0, 1.0, f64::MAX));
        assert!(
            e.ends_with("allowed range (1, inf)") && e.len() < 100,
            "{e}"
        );
        assert!(c.non_negative("x", 0.0).is_ok() && c.non_negative("x", f64::NAN).is_err());
        assert!(msg(c.non_negative("x", -1.0)).ends_with("[0, inf)"));
        // A closed infinite end admits infinity.
        assert!(c
            .range_open_closed("a", f64::INFINITY, 0.0, f64::INFINITY)
            .is_ok());
        assert!(c.range_closed("r", f64::NAN, 0.0, 1.0).is_err());
        assert!(c.range_closed("r", 1.0, 0.0, 1.0).is_ok());
        assert!(msg(c.range_closed("m", 1e300, 0.0, 1e4))
            .ends_with("is 1e300; allowed range [0, 10000]"));
        assert_eq!(
            (number_text(0.25), number_text(1e-300), number_text(0.0)),
            ("0.25".into(), "1e-300".into(), "0".into())
        );
        assert!(
            msg(c.range_closed_open("f", 2.0, 0.0, 2.0)).ends_with("is 2; allowed range [0, 2)")
        );
        let e = msg(Checker::section("s.toml", "controller.ga").int_range("elite", 50, 0, 49));
        assert_eq!(
            e,
            "s.toml: field `controller.ga.elite` is 50; allowed range [0, 49]"
        );
        assert!(msg(c.int_range("record.decimation", 0, 1, usize::MAX)).ends_with("[1, inf)"));
        let e = msg(c.finite_array("initial.error", &[0.0, f64::NAN]));
        assert!(
            e.contains("`initial.error`") && e.contains("non-finite") && e.contains("index 1"),
            "{e}"
        );
        let e = msg(c.each("controller.kp", &[1.0, -2.0], Checker::positive));
        assert!(e.contains("`controller.kp[1]` is -2;"), "{e}");
        let e = c.range_open("r", 1.0, 0.0, 1.0).unwrap_err().noted("why");
        assert!(e.to_string().ends_with("allowed range (0, 1) (why)"), "{e}");
    }
}
