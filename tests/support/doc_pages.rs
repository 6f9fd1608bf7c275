//! What the docs tests share: a page's text, the output its console blocks show, and the
//! numbers of the binary's tables.

use std::path::Path;
use std::process::Command;

pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");
pub const BIN: &str = env!("CARGO_BIN_EXE_upsps-twin");

pub fn page(name: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(name)).unwrap()
}

/// The page's text with its line breaks as spaces (a quoted phrase may wrap).
pub fn prose(name: &str) -> String {
    page(name).replace('\n', " ")
}

/// The output a page shows for `$ upsps-twin <command>` in its console blocks.
pub fn console_output(text: &str, command: &str) -> String {
    let prompt = format!("$ upsps-twin {command}");
    let mut lines = text.lines().skip_while(|l| l.trim_end() != prompt);
    assert!(lines.next().is_some(), "no console command `{prompt}`");
    lines
        .take_while(|l| !l.starts_with("$ ") && !l.starts_with("```"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Runs the binary in `dir`: (success, stdout + stderr).
pub fn run_in(dir: &Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    (o.status.success(), out)
}

/// Column `col` (0 = the axis name) of the axis rows of a `simulate` or `inspect` table.
pub fn axis_column(out: &str, col: usize) -> Vec<f64> {
    out.lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with("z ") || l.starts_with("phi_"))
        .map(|l| l.split_whitespace().nth(col).unwrap().parse().unwrap())
        .collect()
}

/// The number after `key` in `text`.
pub fn number_after(text: &str, key: &str) -> f64 {
    let rest = text
        .split(key)
        .nth(1)
        .unwrap_or_else(|| panic!("no {key:?} in {text}"));
    let n: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+'))
        .collect();
    n.parse().unwrap_or_else(|_| panic!("{key:?} {n:?}"))
}

/// The per-axis rows of the `compare` tables of a page: one Vec of cells per row.
pub fn compare_tables(text: &str) -> Vec<Vec<Vec<String>>> {
    let mut tables: Vec<Vec<Vec<String>>> = Vec::new();
    let mut open = false;
    for l in text.lines() {
        if l.starts_with("| ctc |") || l.starts_with("| ga-ctc |") {
            if !open {
                tables.push(Vec::new());
                open = true;
            }
            let cells = l.trim_matches('|').split('|').map(|c| c.trim().to_string());
            tables.last_mut().unwrap().push(cells.collect());
        } else {
            open = false;
        }
    }
    tables
}

/// Two significant figures, as the pages write ratios: 8.7, 16.
pub fn sig2(x: f64) -> String {
    if x < 10.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.0}")
    }
}
