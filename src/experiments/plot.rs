//! Figures of the comparison, laid out as the paper's Figs. 6-9: for one axis, (a) desired vs
//! actual, (b) tracking error |e| (log scale), (c) Kd and (d) Kp over time, CTC and GA-CTC on
//! one figure. PNG and SVG.
//!
//! Text uses a DejaVu Sans subset embedded in the binary (assets/fonts), so figures render the
//! same on a machine without any system font.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::record::series::SeriesSample;
use crate::robot::names::AXIS_NAMES;
use crate::run::metrics::SETTLE_BOUND;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
const FAMILY: &str = "sans-serif";

#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot draw the figure: {msg}")]
pub struct PlotError {
    pub file: String,
    pub msg: String,
}

/// Registers the embedded font (once per process); fails if it cannot be parsed.
pub fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    ok.then_some(()).ok_or_else(|| PlotError {
        file: "assets/fonts/DejaVuSans-subset.ttf".into(),
        msg: "the embedded font cannot be parsed".into(),
    })
}

/// One controller's trace on a figure.
pub struct Curve<'a> {
    pub label: &'a str,
    pub color: RGBColor,
    pub samples: &'a [SeriesSample],
}

pub const CTC_COLOR: RGBColor = RGBColor(31, 119, 180);
pub const GA_COLOR: RGBColor = RGBColor(214, 39, 40);

/// Points per curve after decimation (the min and max of each bucket, in time order, so that
/// spikes survive).
const BUCKETS: usize = 600;

fn envelope(
    samples: &[SeriesSample],
    value: impl Fn(&SeriesSample) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let per = samples.len().div_ceil(BUCKETS).max(1);
    let mut out = Vec::with_capacity(2 * BUCKETS + 2);
    for chunk in samples.chunks(per) {
        let pts: Vec<(f64, f64)> = chunk
            .iter()
            .filter_map(|s| value(s).filter(|v| v.is_finite()).map(|v| (s.t, v)))
            .collect();
        let (Some(lo), Some(hi)) = (
            pts.iter().min_by(|a, b| a.1.total_cmp(&b.1)),
            pts.iter().max_by(|a, b| a.1.total_cmp(&b.1)),
        ) else {
            continue;
        };
        if lo.0 <= hi.0 {
            out.extend([*lo, *hi]);
        } else {
            out.extend([*hi, *lo]);
        }
    }
    out.dedup();
    out
}

fn range_of(curves: &[Vec<(f64, f64)>]) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in curves.iter().flatten() {
        lo = lo.min(p.1);
        hi = hi.max(p.1);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(hi.abs() * 1e-6).max(1e-12);
    (lo - pad)..(hi + pad)
}

fn log_range_of(curves: &[Vec<(f64, f64)>], floor: f64) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in curves.iter().flatten() {
        lo = lo.min(p.1.max(floor));
        hi = hi.max(p.1.max(floor));
    }
    if !lo.is_finite() {
        return floor..1.0;
    }
    (lo / 1.6)..(hi * 1.6)
}

/// Axis `axis` with its unit conversion for panel (a): mm for z, degrees for the angles.
fn display_unit(axis: usize) -> (&'static str, f64) {
    if axis == 0 {
        ("mm", 1e3)
    } else {
        ("deg", 180.0 / std::f64::consts::PI)
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    axis: usize,
    curves: &[Curve],
) -> Result<(), String> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (FAMILY, 26)).map_err(e)?;
    let panels = root.split_evenly((2, 2));
    let t_end = curves
        .iter()
        .filter_map(|c| c.samples.last())
        .map(|s| s.t)
        .fold(0.0, f64::max)
        .max(1e-3);
    let name = AXIS_NAMES[axis];
    let (unit, scale) = display_unit(axis);
    let font = |size| (FAMILY, size).into_font();

    // (a) desired vs actual.
    let desired = curves
        .first()
        .map(|c| envelope(c.samples, |s| Some(s.x_d[axis] * scale)))
        .unwrap_or_default();
    let actual: Vec<_> = curves
        .iter()
        .map(|c| envelope(c.samples, |s| Some(s.x[axis] * scale)))
        .collect();
    let mut all = actual.clone();
    all.push(desired.clone());
    let mut ch = ChartBuilder::on(&panels[0])
        .caption(format!("(a) trajectory tracking, {name}"), font(20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, range_of(&all))
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("{name} ({unit})"))
        .label_style(font(15))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(e)?;
    ch.draw_series(LineSeries::new(desired, BLACK.stroke_width(3)))
        .map_err(e)?
        .label("desired")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
    for (c, pts) in curves.iter().zip(actual) {
        let color = c.color;
        ch.draw_series(LineSeries::new(pts, color.stroke_width(1)))
            .map_err(e)?
            .label(c.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(font(15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;

    // (b) |e| on a log scale, with the paper's 1e-4 bound.
    const FLOOR: f64 = 1e-9;
    let errs: Vec<_> = curves
        .iter()
        .map(|c| envelope(c.samples, |s| Some(s.e[axis].abs().max(FLOOR))))
        .collect();
    let yr = log_range_of(&errs, FLOOR);
    let mut ch = ChartBuilder::on(&panels[1])
        .caption(format!("(b) tracking error |e|, {name}"), font(20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_end, yr.log_scale())
        .map_err(e)?;
    let e_unit = if axis == 0 { "m" } else { "rad" };
    ch.configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("|e| ({e_unit})"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(font(15))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(e)?;
    for (c, pts) in curves.iter().zip(errs) {
        let color = c.color;
        ch.draw_series(LineSeries::new(pts, color.stroke_width(1)))
            .map_err(e)?
            .label(c.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    let grey = RGBColor(90, 90, 90);
    ch.draw_series(DashedLineSeries::new(
        [(0.0, SETTLE_BOUND), (t_end, SETTLE_BOUND)],
        8,
        6,
        grey.stroke_width(2),
    ))
    .map_err(e)?
    .label("1e-4")
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
    ch.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(font(15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;

    // (c) Kd and (d) Kp, from 0 as in the paper.
    for (panel, letter, gain, pick) in [
        (&panels[2], "c", "Kd", 0usize),
        (&panels[3], "d", "Kp", 1usize),
    ] {
        let pts: Vec<_> = curves
            .iter()
            .map(|c| {
                envelope(c.samples, |s| {
                    let g = if pick == 0 { s.kd[axis] } else { s.kp[axis] };
                    (g > 0.0).then_some(g)
                })
            })
            .collect();
        let mut ch = ChartBuilder::on(panel)
            .caption(format!("({letter}) {gain}, {name}"), font(20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, 0.0..1.3 * range_of(&pts).end.max(1.0))
            .map_err(e)?;
        let unit = if pick == 0 { "1/s" } else { "1/s^2" };
        ch.configure_mesh()
            .x_desc("t (s)")
            .y_desc(format!("{gain} ({unit})"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .y_labels(8)
            .label_style(font(15))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(e)?;
        for (c, p) in curves.iter().zip(pts) {
            let color = c.color;
            ch.draw_series(LineSeries::new(p, color.stroke_width(1)))
                .map_err(e)?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(font(15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Size of a figure (pixels).
pub const FIGURE_SIZE: (u32, u32) = (1200, 860);

/// Writes `<base>.png` and `<base>.svg` for one axis; returns the two paths.
pub fn axis_figure(
    base: &Path,
    title: &str,
    axis: usize,
    curves: &[Curve],
) -> Result<[PathBuf; 2], PlotError> {
    register_font()?;
    let png = base.with_extension("png");
    let svg = base.with_extension("svg");
    let fail = |p: &Path| {
        let file = p.display().to_string();
        move |msg| PlotError { file, msg }
    };
    draw(
        BitMapBackend::new(&png, FIGURE_SIZE).into_drawing_area(),
        title,
        axis,
        curves,
    )
    .map_err(fail(&png))?;
    draw(
        SVGBackend::new(&svg, FIGURE_SIZE).into_drawing_area(),
        title,
        axis,
        curves,
    )
    .map_err(fail(&svg))?;
    Ok([png, svg])
}
