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
pub const ORACLE_COLOR: RGBColor = RGBColor(44, 160, 44);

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

/// What a drawing call fails with, for backend `DB`.
type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// What every panel of one figure shares: the axis, its name, the time span and the curves.
struct Figure<'a> {
    axis: usize,
    name: &'static str,
    t_end: f64,
    curves: &'a [Curve<'a>],
}

fn font(size: u32) -> FontDesc<'static> {
    (FAMILY, size).into_font()
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    axis: usize,
    curves: &[Curve],
) -> Drawn<DB> {
    root.fill(&WHITE)?;
    let root = root.titled(title, (FAMILY, 26))?;
    let panels = root.split_evenly((2, 2));
    let t_end = curves
        .iter()
        .filter_map(|c| c.samples.last())
        .map(|s| s.t)
        .fold(0.0, f64::max)
        .max(1e-3);
    let fig = Figure {
        axis,
        name: AXIS_NAMES[axis],
        t_end,
        curves,
    };
    draw_tracking(&panels[0], &fig)?;
    draw_error(&panels[1], &fig)?;
    // (c) Kd and (d) Kp, from 0 as in the paper.
    draw_gain(&panels[2], &fig, "c", "Kd", 0)?;
    draw_gain(&panels[3], &fig, "d", "Kp", 1)?;
    root.present()?;
    Ok(())
}

/// A panel's chart builder: its caption and the margins every panel shares.
fn panel<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: String,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.caption(caption, font(20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70);
    b
}

/// One line per controller, in its colour, with its legend entry.
fn draw_curves<DB, CT>(
    ch: &mut ChartContext<'_, DB, CT>,
    curves: &[Curve],
    pts: Vec<Vec<(f64, f64)>>,
) -> Drawn<DB>
where
    DB: DrawingBackend,
    CT: CoordTranslate<From = (f64, f64)>,
{
    for (c, p) in curves.iter().zip(pts) {
        let color = c.color;
        ch.draw_series(LineSeries::new(p, color.stroke_width(1)))?
            .label(c.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    Ok(())
}

/// The legend box at `position`.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    ch: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Drawn<DB> {
    ch.configure_series_labels()
        .position(position)
        .label_font(font(15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// (a) desired vs actual.
fn draw_tracking<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &Figure) -> Drawn<DB> {
    let (axis, name) = (fig.axis, fig.name);
    let (unit, scale) = display_unit(axis);
    let desired = fig
        .curves
        .first()
        .map(|c| envelope(c.samples, |s| Some(s.x_d[axis] * scale)))
        .unwrap_or_default();
    let actual: Vec<_> = fig
        .curves
        .iter()
        .map(|c| envelope(c.samples, |s| Some(s.x[axis] * scale)))
        .collect();
    let mut all = actual.clone();
    all.push(desired.clone());
    let mut ch = panel(area, format!("(a) trajectory tracking, {name}"))
        .build_cartesian_2d(0.0..fig.t_end, range_of(&all))?;
    ch.configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("{name} ({unit})"))
        .label_style(font(15))
        .light_line_style(TRANSPARENT)
        .draw()?;
    ch.draw_series(LineSeries::new(desired, BLACK.stroke_width(3)))?
        .label("desired")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
    draw_curves(&mut ch, fig.curves, actual)?;
    draw_legend(&mut ch, SeriesLabelPosition::LowerRight)
}

/// (b) |e| on a log scale, with the paper's 1e-4 bound.
fn draw_error<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, fig: &Figure) -> Drawn<DB> {
    const FLOOR: f64 = 1e-9;
    let (axis, name, t_end) = (fig.axis, fig.name, fig.t_end);
    let errs: Vec<_> = fig
        .curves
        .iter()
        .map(|c| envelope(c.samples, |s| Some(s.e[axis].abs().max(FLOOR))))
        .collect();
    let yr = log_range_of(&errs, FLOOR);
    let mut ch = panel(area, format!("(b) tracking error |e|, {name}"))
        .build_cartesian_2d(0.0..t_end, yr.log_scale())?;
    let e_unit = if axis == 0 { "m" } else { "rad" };
    ch.configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("|e| ({e_unit})"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(font(15))
        .light_line_style(TRANSPARENT)
        .draw()?;
    draw_curves(&mut ch, fig.curves, errs)?;
    let grey = RGBColor(90, 90, 90);
    ch.draw_series(DashedLineSeries::new(
        [(0.0, SETTLE_BOUND), (t_end, SETTLE_BOUND)],
        8,
        6,
        grey.stroke_width(2),
    ))?
    .label("1e-4")
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2)));
    draw_legend(&mut ch, SeriesLabelPosition::LowerRight)
}

/// (c) Kd (`pick` 0) or (d) Kp (`pick` 1), from 0.
fn draw_gain<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    letter: &str,
    gain: &str,
    pick: usize,
) -> Drawn<DB> {
    let axis = fig.axis;
    let pts: Vec<_> = fig
        .curves
        .iter()
        .map(|c| {
            envelope(c.samples, |s| {
                let g = if pick == 0 { s.kd[axis] } else { s.kp[axis] };
                (g > 0.0).then_some(g)
            })
        })
        .collect();
    let mut ch = panel(area, format!("({letter}) {gain}, {}", fig.name))
        .build_cartesian_2d(0.0..fig.t_end, 0.0..1.3 * range_of(&pts).end.max(1.0))?;
    let unit = if pick == 0 { "1/s" } else { "1/s^2" };
    ch.configure_mesh()
        .x_desc("t (s)")
        .y_desc(format!("{gain} ({unit})"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .y_labels(8)
        .label_style(font(15))
        .light_line_style(TRANSPARENT)
        .draw()?;
    draw_curves(&mut ch, fig.curves, pts)?;
    draw_legend(&mut ch, SeriesLabelPosition::UpperRight)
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
    let fail = |p: &Path, e: &dyn std::fmt::Display| PlotError {
        file: p.display().to_string(),
        msg: e.to_string(),
    };
    draw(
        BitMapBackend::new(&png, FIGURE_SIZE).into_drawing_area(),
        title,
        axis,
        curves,
    )
    .map_err(|e| fail(&png, &e))?;
    draw(
        SVGBackend::new(&svg, FIGURE_SIZE).into_drawing_area(),
        title,
        axis,
        curves,
    )
    .map_err(|e| fail(&svg, &e))?;
    Ok([png, svg])
}
