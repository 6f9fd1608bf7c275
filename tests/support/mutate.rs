//! Random damage to a valid text file, for the property tests: lines deleted or duplicated,
//! numbers set to extremes, NaN or infinity, values changed to another type, bytes flipped,
//! stray lines inserted. Include with `#[path = "support/mutate.rs"] mod mutate;`.

use proptest::prelude::*;

/// Values a number may be replaced by: extremes, non-finite, wrong types.
const REPLACEMENTS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0.0",
    "-1",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999",
    "\"text\"",
    "true",
    "[1.0, 2.0]",
    "[]",
    "{}",
    "1979-05-27",
];

/// Lines that may be inserted anywhere.
const STRAY: &[&str] = &[
    "duration = 1e9",
    "[controller]",
    "[[factors]]",
    "= 3",
    "key = ",
    "samples = 4294967296",
    "grid = [1e308, -1e308]",
    "\"quoted\" = 1",
];

#[derive(Debug, Clone)]
pub enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    /// The `k`-th number in the file (counting from the start, wrapping) becomes `REPLACEMENTS[r]`.
    Number(usize, usize),
    FlipByte(usize, u8),
    Insert(usize, usize),
    Truncate(usize),
}

pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(k, r)| Mutation::Number(k, r)),
        (any::<usize>(), 0..8u8).prop_map(|(p, b)| Mutation::FlipByte(p, b)),
        (any::<usize>(), 0..STRAY.len()).prop_map(|(p, s)| Mutation::Insert(p, s)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Byte ranges of the numbers (outside comments) in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut comment = false;
    while i < b.len() {
        match b[i] {
            b'#' => comment = true,
            b'\n' => comment = false,
            c if !comment
                && (c.is_ascii_digit())
                && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_') =>
            {
                let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
                let mut j = i;
                while j < b.len() && (b[j].is_ascii_alphanumeric() || b"._+-".contains(&b[j])) {
                    j += 1;
                }
                out.push((start, j));
                i = j;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// Applies `m` to `text`; the result may not be UTF-8.
pub fn apply(text: &[u8], m: &Mutation) -> Vec<u8> {
    let s = String::from_utf8_lossy(text).into_owned();
    let mut lines: Vec<&str> = s.split_inclusive('\n').collect();
    match *m {
        Mutation::DeleteLine(i) if !lines.is_empty() => {
            lines.remove(i % lines.len());
            lines.concat().into_bytes()
        }
        Mutation::DuplicateLine(i) if !lines.is_empty() => {
            let k = i % lines.len();
            lines.insert(k, lines[k]);
            lines.concat().into_bytes()
        }
        Mutation::Number(k, r) => {
            let nums = numbers(&s);
            if nums.is_empty() {
                return text.to_vec();
            }
            let (a, b) = nums[k % nums.len()];
            format!("{}{}{}", &s[..a], REPLACEMENTS[r], &s[b..]).into_bytes()
        }
        Mutation::FlipByte(p, bit) if !text.is_empty() => {
            let mut v = text.to_vec();
            let n = v.len();
            v[p % n] ^= 1 << bit;
            v
        }
        Mutation::Insert(p, k) => {
            let at = p % (lines.len() + 1);
            let line = format!("{}\n", STRAY[k]);
            lines.insert(at, &line);
            lines.concat().into_bytes()
        }
        Mutation::Truncate(p) => text[..p % (text.len() + 1)].to_vec(),
        _ => text.to_vec(),
    }
}

/// One to three mutations applied in turn.
pub fn damaged(text: &'static str) -> impl Strategy<Value = (Vec<Mutation>, Vec<u8>)> {
    proptest::collection::vec(mutation(), 1..4).prop_map(move |ms| {
        let mut t = text.as_bytes().to_vec();
        for m in &ms {
            t = apply(&t, m);
        }
        (ms, t)
    })
}
