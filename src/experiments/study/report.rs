//! `study report`: the distribution of each metric per plant and controller (median, 95th
//! percentile, worst, failure rate), as a table and plots (box plots per controller; each
//! metric against each factor).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::budget::check_report_memory;
use super::expand::run_id;
use super::files::{io_err, StudyError};
use super::merge::LIST_FIRST;
use super::resolved::DirMeta;
use super::spec::Study;
use super::table::{read_row, RunRow};
use super::Shard;

/// Draws the same figure as PNG and SVG: `render!(dir, stem, |root| draw(root, ...))`.
macro_rules! render {
    ($out:expr, $stem:expr, |$root:ident| $body:expr) => {{
        let stem: String = $stem;
        let png = $out.join(format!("{stem}.png"));
        {
            let $root = BitMapBackend::new(&png, (800, 500)).into_drawing_area();
            $body.map_err(|e| plot_err(&png, e))?;
        }
        let svg = $out.join(format!("{stem}.svg"));
        {
            let $root = SVGBackend::new(&svg, (800, 500)).into_drawing_area();
            $body.map_err(|e| plot_err(&svg, e))?;
        }
        Ok(vec![png, svg])
    }};
}

/// Metrics summarised in the report: (column name, label).
const METRICS: [(&str, &str); 6] = [
    ("z_max_abs_error_after_1s", "max |e_z| after 1 s (m)"),
    (
        "phi_x_max_abs_error_after_1s",
        "max |e_phi_x| after 1 s (rad)",
    ),
    (
        "phi_y_max_abs_error_after_1s",
        "max |e_phi_y| after 1 s (rad)",
    ),
    (
        "phi_z_max_abs_error_after_1s",
        "max |e_phi_z| after 1 s (rad)",
    ),
    ("max_abs_tau", "peak |tau| (N)"),
    ("z_rms_error", "rms e_z (m)"),
];

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub median: f64,
    pub p95: f64,
    pub worst: f64,
}

/// Nearest-rank percentiles of the completed runs.
pub fn stats(values: &mut [f64]) -> Option<Stats> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(|a, b| a.total_cmp(b));
    let rank =
        |p: f64| values[((p * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
    Some(Stats {
        median: rank(0.5),
        p95: rank(0.95),
        worst: values[values.len() - 1],
    })
}

fn metric(row: &RunRow, name: &str) -> Option<f64> {
    row.metrics()
        .into_iter()
        .find(|(n, _)| n == name)
        .and_then(|(_, v)| v)
}

/// The rows of a study directory (its shard), in expansion order, and the missing run ids
/// (count, the first few).
fn dir_rows(dir: &Path, study: &Study) -> Result<(Vec<RunRow>, u64, Vec<String>), StudyError> {
    let meta = DirMeta::read(dir)?.ok_or_else(|| StudyError::NotStudyDir {
        dir: dir.to_path_buf(),
        file: "study.json".into(),
    })?;
    let shard = Shard::parse(&meta.shard)?;
    check_report_memory(shard.len(study.run_count()))?;
    let runs = dir.join("runs");
    let (mut rows, mut missing, mut listed) = (Vec::new(), 0u64, Vec::new());
    for k in 0..shard.len(study.run_count()) {
        let index = shard.nth(k);
        let id = run_id(study, index);
        match read_row(&runs, &id, index) {
            Ok(Some(r)) => rows.push(r),
            // A damaged row counts as missing: the next `study run` redoes it.
            Ok(None) | Err(_) => {
                missing += 1;
                if listed.len() < LIST_FIRST {
                    listed.push(id);
                }
            }
        }
    }
    Ok((rows, missing, listed))
}

/// The 95 % Wilson score interval of k successes in n trials.
pub fn wilson95(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (z, n, p) = (1.959_963_984_540_054, n as f64, k as f64 / n as f64);
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z / d * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Whether the run meets `bound` (every axis's max |error| after 1 s below it; a failed run
/// does not), or `None` when it cannot say: a completed run that ends before 1 s has no
/// figure after 1 s to compare.
fn meets(row: &RunRow, bound: f64) -> Option<bool> {
    if !row.completed() {
        return Some(false);
    }
    let e = row.max_abs_error_after_1s();
    if e.iter().any(Option::is_none) {
        return None;
    }
    Some(e.iter().all(|e| e.is_some_and(|e| e < bound)))
}

/// Writes `report.md` and plots into `DIR/report/`; returns the Markdown text. With a
/// `bound`, each plant and controller's probability of meeting it.
pub fn report(dir: &Path, bound: Option<f64>) -> Result<(String, Vec<PathBuf>), StudyError> {
    if let Some(b) = bound {
        if !(b.is_finite() && b > 0.0) {
            return Err(StudyError::Bound { bound: b });
        }
    }
    let study = Study::load_dir(dir)?;
    let (rows, missing, listed) = dir_rows(dir, &study)?;
    crate::experiments::plot::register_font()?;
    let out = dir.join("report");
    std::fs::create_dir_all(&out).map_err(|e| io_err(&out, e))?;
    let mut groups: Groups = BTreeMap::new();
    for r in &rows {
        groups
            .entry((r.plant.clone(), r.controller.clone()))
            .or_default()
            .push(r);
    }
    let mut md = format!("# Study `{}`: {} runs\n\n", study.file.name, rows.len());
    if missing > 0 {
        let _ = writeln!(
            md,
            "**{missing} runs missing** of {} (first: {}); this report covers the rest.\n",
            missing + rows.len() as u64,
            listed.join(", ")
        );
    }
    if let Some(b) = bound {
        bound_section(&mut md, b, &groups);
    }
    for ((plant, ctrl), rs) in &groups {
        group_section(&mut md, plant, ctrl, rs);
    }
    let mut files = Vec::new();
    for (name, label) in METRICS.iter().take(5) {
        files.extend(box_plot(&out, name, label, &groups)?);
        for (fi, key) in study.factor_keys().iter().enumerate() {
            files.extend(scatter(&out, name, label, fi, key, &groups)?);
        }
    }
    let _ = writeln!(
        md,
        "Plots: {}",
        files
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let md_path = out.join("report.md");
    std::fs::write(&md_path, &md).map_err(|e| io_err(&md_path, e))?;
    Ok((md, files))
}

/// The section on the probability of meeting `bound`, per plant and controller.
fn bound_section(md: &mut String, b: f64, groups: &Groups) {
    let _ = writeln!(
        md,
        "## Probability of max |e| after 1 s < {b:e} on every axis (95 % Wilson interval; failed runs do not meet it)\n"
    );
    *md += "| plant | controller | met / runs | p | 95 % interval |\n|---|---|---|---|---|\n";
    let mut unknown_total = 0;
    for ((plant, ctrl), rs) in groups {
        let verdicts: Vec<Option<bool>> = rs.iter().map(|r| meets(r, b)).collect();
        let unknown = verdicts.iter().filter(|v| v.is_none()).count();
        unknown_total += unknown;
        let k = verdicts.iter().filter(|v| **v == Some(true)).count() as u64;
        let n = (rs.len() - unknown) as u64;
        if n == 0 {
            let _ = writeln!(
                md,
                "| {plant} | {ctrl} | - / 0 | cannot be evaluated: its {unknown} runs end before 1 s | - |"
            );
            continue;
        }
        let (lo, hi) = wilson95(k, n);
        let _ = writeln!(
            md,
            "| {plant} | {ctrl} | {k} / {n} | {:.3} | [{lo:.3}, {hi:.3}] |",
            k as f64 / n as f64
        );
    }
    if unknown_total > 0 {
        let _ = writeln!(
            md,
            "\n{unknown_total} completed runs end before 1 s: the bound cannot be evaluated on them, and they are left out of the counts."
        );
    }
    *md += "\n";
}

/// The section of one plant and controller: failure rate and kinds, the metrics' statistics.
fn group_section(md: &mut String, plant: &str, ctrl: &str, rs: &[&RunRow]) {
    let failed = rs.iter().filter(|r| !r.completed()).count();
    let _ = writeln!(
        md,
        "## plant `{plant}`, controller `{ctrl}`: {} runs, failure rate {:.1} %\n",
        rs.len(),
        100.0 * failed as f64 / rs.len() as f64
    );
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rs.iter().filter(|r| !r.completed()) {
        *kinds.entry(r.failure().unwrap_or("other")).or_default() += 1;
    }
    if !kinds.is_empty() {
        let _ = writeln!(
            md,
            "failures: {}\n",
            kinds
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    *md += "| metric | median | p95 | worst |\n|---|---|---|---|\n";
    for (name, label) in METRICS {
        let mut v: Vec<f64> = rs
            .iter()
            .filter(|r| r.completed())
            .filter_map(|r| metric(r, name))
            .collect();
        match stats(&mut v) {
            Some(s) => {
                let _ = writeln!(
                    md,
                    "| {} | {:.3e} | {:.3e} | {:.3e} |",
                    cell(label),
                    s.median,
                    s.p95,
                    s.worst
                );
            }
            None => {
                let _ = writeln!(md, "| {} | - | - | - |", cell(label));
            }
        }
    }
    *md += "\n";
}

/// Text for a Markdown table cell: a `|` (as in |e|) would end the cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

type Groups<'a> = BTreeMap<(String, String), Vec<&'a RunRow>>;

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| *v > 0.0 && v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (1e-9, 1.0);
    }
    (lo / 2.0, hi * 2.0)
}

fn plot_err(p: &Path, e: impl std::fmt::Debug) -> StudyError {
    StudyError::Io {
        path: p.display().to_string(),
        msg: format!("plotting failed: {e:?}"),
    }
}

/// One box per (plant, controller): quartiles, whiskers to min and max.
fn box_plot(
    out: &Path,
    name: &str,
    label: &str,
    groups: &Groups,
) -> Result<Vec<PathBuf>, StudyError> {
    let series: Vec<(String, Vec<f64>)> = groups
        .iter()
        .map(|((p, c), rs)| {
            (
                format!("{p}/{c}"),
                rs.iter()
                    .filter(|r| r.completed())
                    .filter_map(|r| metric(r, name))
                    .filter(|v| *v > 0.0)
                    .collect(),
            )
        })
        .collect();
    let (lo, hi) = log_range(series.iter().flat_map(|(_, v)| v.iter().copied()));
    render!(out, format!("box_{name}"), |root| draw_box(
        root, label, &series, lo, hi
    ))
}

fn draw_box<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    series: &[(String, Vec<f64>)],
    lo: f64,
    hi: f64,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let n = series.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(label, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), (lo..hi).log_scale())?;
    let names: Vec<String> = series.iter().map(|(s, _)| s.clone()).collect();
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|x: &f64| {
            names
                .get(x.round() as usize)
                .cloned()
                .filter(|_| (x - x.round()).abs() < 1e-6)
                .unwrap_or_default()
        })
        .y_label_formatter(&|y: &f64| format!("{y:.0e}"))
        .draw()?;
    for (i, (_, v)) in series.iter().enumerate() {
        let mut v = v.clone();
        if v.is_empty() {
            continue;
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        let x = i as f64;
        let color = Palette99::pick(i).to_rgba();
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x - 0.25, q(0.25)), (x + 0.25, q(0.75))],
            color.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x - 0.25, q(0.5)), (x + 0.25, q(0.5))],
            color.stroke_width(3),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x, q(0.0)), (x, q(0.25))],
            color,
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x, q(0.75)), (x, q(1.0))],
            color,
        )))?;
    }
    root.present()?;
    Ok(())
}

/// The metric against one factor, a colour per (plant, controller).
fn scatter(
    out: &Path,
    name: &str,
    label: &str,
    fi: usize,
    key: &str,
    groups: &Groups,
) -> Result<Vec<PathBuf>, StudyError> {
    let pts: Vec<(String, Vec<(f64, f64)>)> = groups
        .iter()
        .map(|((p, c), rs)| {
            (
                format!("{p}/{c}"),
                rs.iter()
                    .filter(|r| r.completed())
                    .filter_map(|r| Some((r.factors[fi], metric(r, name)?)))
                    .filter(|(_, y)| *y > 0.0)
                    .collect(),
            )
        })
        .collect();
    let (lo, hi) = log_range(pts.iter().flat_map(|(_, v)| v.iter().map(|p| p.1)));
    let (mut xl, mut xh) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, v) in &pts {
        for (x, _) in v {
            xl = xl.min(*x);
            xh = xh.max(*x);
        }
    }
    if !xl.is_finite() {
        return Ok(Vec::new());
    }
    let pad = if xh > xl {
        0.05 * (xh - xl)
    } else {
        0.5 * xl.abs().max(1.0)
    };
    let safe_key: String = key
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let range = ((xl - pad), (xh + pad), lo, hi);
    render!(out, format!("{name}_vs_{safe_key}"), |root| draw_scatter(
        root, label, key, &pts, range
    ))
}

fn draw_scatter<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    label: &str,
    key: &str,
    pts: &[(String, Vec<(f64, f64)>)],
    (x0, x1, lo, hi): (f64, f64, f64, f64),
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{label} vs {key}"), ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(key)
        .y_label_formatter(&|y: &f64| format!("{y:.0e}"))
        .draw()?;
    for (i, (series, v)) in pts.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(v.iter().map(|p| Circle::new(*p, 3, color.filled())))?
            .label(series.clone())
            .legend(move |(x, y)| Circle::new((x, y), 4, color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{cell, wilson95, METRICS};

    #[test]
    fn a_metric_row_has_four_cells_whatever_its_label() {
        for (_, label) in METRICS {
            let row = format!("| {} | 1 | 2 | 3 |", cell(label));
            // Markdown splits a row at every `|` not preceded by a backslash.
            let bars = row
                .char_indices()
                .filter(|&(i, c)| c == '|' && !row[..i].ends_with('\\'))
                .count();
            assert_eq!(bars, 5, "{row}");
        }
    }

    #[test]
    fn wilson_interval_matches_the_closed_form() {
        // 5 of 10: centre 0.5, half-width z sqrt(0.025 + z^2/400) / (1 + z^2/10).
        let z: f64 = 1.959_963_984_540_054;
        let half = z * (0.25 / 10.0 + z * z / 400.0).sqrt() / (1.0 + z * z / 10.0);
        let (lo, hi) = wilson95(5, 10);
        assert!((lo - (0.5 - half)).abs() < 1e-12 && (hi - (0.5 + half)).abs() < 1e-12);
        // 0 of n: the interval starts at 0 and shrinks as n grows.
        let (lo0, hi0) = wilson95(0, 10);
        let (_, hi1) = wilson95(0, 100);
        assert_eq!(lo0, 0.0);
        assert!(hi1 < hi0 && hi0 < 0.5, "{hi0} {hi1}");
        // Symmetric in success and failure.
        let (a, b) = wilson95(3, 20);
        let (c, d) = wilson95(17, 20);
        assert!((a - (1.0 - d)).abs() < 1e-12 && (b - (1.0 - c)).abs() < 1e-12);
    }
}
