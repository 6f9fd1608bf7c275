//! Numbers in the generated files: Rust's shortest round-trip form, so that the files are exact.

/// A number in its shortest exact (round-trip) decimal form.
pub fn num(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    format!("{v:?}")
}

/// Three numbers separated by spaces.
pub fn vec3(v: &[f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}
