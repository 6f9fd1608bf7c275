//! Keys of a study: dotted paths with `[i]` indices into a TOML table (a scenario or a robot
//! file), and the names a factor may not take.

/// Columns of every table: a factor may not take one of these names.
pub const FIXED_COLUMNS: [&str; 8] = [
    "run_id",
    "sample",
    "plant",
    "controller",
    "seed",
    "completed",
    "failure",
    "error",
];

/// Scenario keys that take one number (every limb) or four (one per limb).
const PER_LIMB_KEYS: [&str; 2] = ["friction.coulomb", "friction.viscous"];

/// A study key that does not name a number of the table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    #[error("`{key}`: malformed index `[{index}`")]
    MalformedIndex { key: String, index: String },
    #[error("`{key}`: empty key segment")]
    EmptySegment { key: String },
    #[error("unknown key `{key}`: not a numeric key (e.g. mismatch.platform_mass_scale, friction.coulomb, disturbance.force_amplitude, controller.kp[0], event[0].payload_mass)")]
    Unknown { key: String },
    #[error("`{key}`: index {index} out of range [0, {len})")]
    IndexRange {
        key: String,
        index: usize,
        len: usize,
    },
    #[error("`{key}` takes whole numbers; {value} is not")]
    NotWhole { key: String, value: f64 },
}

/// Whether two keys address the same value: equal, or one a part of the other
/// (`friction.coulomb` and `friction.coulomb[2]`, `platform.com` and `platform.com[0]`).
pub fn overlap(a: &str, b: &str) -> bool {
    let within = |short: &str, long: &str| {
        long.strip_prefix(short)
            .is_some_and(|rest| rest.starts_with('[') || rest.starts_with('.'))
    };
    a == b || within(a, b) || within(b, a)
}

/// The first pair of `keys` (by position) that address the same value.
pub fn first_overlap<S: AsRef<str>>(keys: &[S]) -> Option<(usize, usize)> {
    (0..keys.len()).find_map(|j| {
        (0..j)
            .find(|&i| overlap(keys[i].as_ref(), keys[j].as_ref()))
            .map(|i| (i, j))
    })
}

/// Sets the number at a dotted path with optional `[i]` indices; errors name what is wrong.
pub fn set_path(table: &mut toml::Table, key: &str, v: f64) -> Result<(), KeyError> {
    let mut parts: Vec<(String, Vec<usize>)> = Vec::new();
    for seg in key.split('.') {
        let (name, rest) = seg
            .split_once('[')
            .map(|(n, r)| (n, format!("[{r}")))
            .unwrap_or((seg, String::new()));
        let mut idx = Vec::new();
        for p in rest.split('[').filter(|p| !p.is_empty()) {
            let n = p
                .strip_suffix(']')
                .and_then(|n| n.parse::<usize>().ok())
                .ok_or_else(|| KeyError::MalformedIndex {
                    key: key.to_string(),
                    index: p.to_string(),
                })?;
            idx.push(n);
        }
        if name.is_empty() {
            return Err(KeyError::EmptySegment {
                key: key.to_string(),
            });
        }
        parts.push((name.to_string(), idx));
    }
    let unknown = || KeyError::Unknown {
        key: key.to_string(),
    };
    let mut cur: &mut toml::Value = table.get_mut(&parts[0].0).ok_or_else(unknown)?;
    for (k, (name, idx)) in parts.iter().enumerate() {
        if k > 0 {
            cur = cur
                .as_table_mut()
                .and_then(|t| t.get_mut(name))
                .ok_or_else(unknown)?;
        }
        for i in idx {
            // A per-limb value given once (one number for all four limbs) is indexed as four.
            let path = parts[..=k]
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>();
            if PER_LIMB_KEYS.contains(&path.join(".").as_str()) {
                if let Some(one) = cur.as_float().or(cur.as_integer().map(|n| n as f64)) {
                    *cur = toml::Value::Array(vec![toml::Value::Float(one); 4]);
                }
            }
            let arr = cur.as_array_mut().ok_or_else(unknown)?;
            let len = arr.len();
            cur = arr.get_mut(*i).ok_or_else(|| KeyError::IndexRange {
                key: key.to_string(),
                index: *i,
                len,
            })?;
        }
    }
    match cur {
        toml::Value::Float(f) => *f = v,
        toml::Value::Integer(i) => {
            if v.fract() != 0.0 || !v.is_finite() {
                return Err(KeyError::NotWhole {
                    key: key.to_string(),
                    value: v,
                });
            }
            *i = v as i64;
        }
        _ => return Err(unknown()),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_that_address_the_same_value_overlap() {
        assert!(overlap("friction.coulomb", "friction.coulomb[2]"));
        assert!(overlap("friction.coulomb[2]", "friction.coulomb"));
        assert!(overlap("platform.com", "platform.com"));
        assert!(!overlap("friction.coulomb[1]", "friction.coulomb[2]"));
        assert!(!overlap("friction.coulomb", "friction.coulomb_velocity"));
        assert_eq!(first_overlap(&["a.b", "c", "a.b[1]"]), Some((0, 2)));
    }

    #[test]
    fn a_per_limb_value_given_once_is_indexed_as_four() {
        let mut t: toml::Table = toml::from_str("[friction]\ncoulomb = 1.5\n").unwrap();
        set_path(&mut t, "friction.coulomb[2]", 4.0).unwrap();
        let v: Vec<f64> = t["friction"]["coulomb"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        assert_eq!(v, [1.5, 1.5, 4.0, 1.5]);
        let mut t: toml::Table = toml::from_str("[mismatch]\npayload_mass = 1.0\n").unwrap();
        assert!(set_path(&mut t, "mismatch.payload_mass[0]", 2.0).is_err());
    }
}
