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

/// Sets the number at a dotted path with optional `[i]` indices; errors name what is wrong.
pub fn set_path(table: &mut toml::Table, key: &str, v: f64) -> Result<(), String> {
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
                .ok_or(format!("`{key}`: malformed index `[{p}`"))?;
            idx.push(n);
        }
        if name.is_empty() {
            return Err(format!("`{key}`: empty key segment"));
        }
        parts.push((name.to_string(), idx));
    }
    let unknown = || {
        format!("unknown key `{key}`: not a numeric key (e.g. mismatch.platform_mass_scale, friction.coulomb, disturbance.force_amplitude, controller.kp[0])")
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
            let arr = cur.as_array_mut().ok_or_else(unknown)?;
            let len = arr.len();
            cur = arr
                .get_mut(*i)
                .ok_or(format!("`{key}`: index {i} out of range [0, {})", len))?;
        }
    }
    match cur {
        toml::Value::Float(f) => *f = v,
        toml::Value::Integer(i) => {
            if v.fract() != 0.0 || !v.is_finite() {
                return Err(format!("`{key}` takes whole numbers; {v} is not"));
            }
            *i = v as i64;
        }
        _ => return Err(unknown()),
    }
    Ok(())
}
