//! The page of an identification (`upsps-twin identify --report DIR`): `index.md` with the
//! parameter table and two SVG figures, measured vs predicted forces per limb and their
//! residuals (the house style of [`super::plot`]: white background, the embedded font, one
//! panel per limb). Rendered into memory, so that the caller writes every file or none.

use plotters::prelude::*;

use super::plot::{register_font, PlotError, CTC_COLOR, GA_COLOR};
use crate::identify::pipeline::{Identified, Report};
use crate::robot::names::LIMB_NAMES;

/// The page's files, in the order [`render`] returns them.
pub const PAGE_FILES: [&str; 3] = ["index.md", "forces.svg", "residuals.svg"];

const FAMILY: &str = "sans-serif";
const SIZE: (u32, u32) = (1200, 860);
/// Points per curve (every n-th sample): enough for the eye, small files.
const POINTS: usize = 2000;

/// One figure (SVG text): per limb, the given series against time; `name` names it in errors.
fn figure(
    name: &str,
    title: &str,
    t: &[f64],
    series: &[(&str, RGBColor, Vec<[f64; 4]>)],
) -> Result<String, PlotError> {
    let mut svg = String::new();
    draw(&mut svg, name, title, t, series)?;
    Ok(svg)
}

fn draw(
    svg: &mut String,
    name: &str,
    title: &str,
    t: &[f64],
    series: &[(&str, RGBColor, Vec<[f64; 4]>)],
) -> Result<(), PlotError> {
    let e = |err: DrawingAreaErrorKind<std::io::Error>| PlotError {
        file: name.to_string(),
        msg: err.to_string(),
    };
    let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (FAMILY, 26)).map_err(e)?;
    let stride = t.len().div_ceil(POINTS).max(1);
    let font = |size| (FAMILY, size).into_font();
    let t_end = t.last().copied().unwrap_or(1.0).max(1e-3);
    let t0 = t.first().copied().unwrap_or(0.0);
    for (i, panel) in root.split_evenly((2, 2)).iter().enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, _, v) in series {
            for s in v.iter().step_by(stride) {
                lo = lo.min(s[i]);
                hi = hi.max(s[i]);
            }
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let mut ch = ChartBuilder::on(panel)
            .caption(LIMB_NAMES[i], font(20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t_end, (lo - pad)..(hi + pad))
            .map_err(e)?;
        ch.configure_mesh()
            .x_desc("t (s)")
            .y_desc("force (N)")
            .label_style(font(15))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(e)?;
        for (label, color, v) in series {
            let color = *color;
            let pts = t.iter().zip(v).step_by(stride).map(|(a, b)| (*a, b[i]));
            ch.draw_series(LineSeries::new(pts, color.stroke_width(1)))
                .map_err(e)?
                .label(*label)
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

/// The page's files as ([`PAGE_FILES`] name, contents).
pub fn render(id: &Identified, report: &Report) -> Result<Vec<(&'static str, String)>, PlotError> {
    register_font()?;
    let s = &id.samples;
    let arr = |v: &nalgebra::Vector4<f64>| [v[0], v[1], v[2], v[3]];
    let measured: Vec<[f64; 4]> = s.tau.iter().map(arr).collect();
    let predicted: Vec<[f64; 4]> = id.predicted.iter().map(arr).collect();
    let residual: Vec<[f64; 4]> = s
        .tau
        .iter()
        .zip(&id.predicted)
        .map(|(m, p)| arr(&(m - p)))
        .collect();
    let forces = figure(
        PAGE_FILES[1],
        "Actuator forces: measured (filtered) and predicted by the identified model",
        &s.t,
        &[
            ("measured", CTC_COLOR, measured),
            ("identified model", GA_COLOR, predicted),
        ],
    )?;
    let residuals = figure(
        PAGE_FILES[2],
        "Force residual: measured - predicted",
        &s.t,
        &[("residual", CTC_COLOR, residual)],
    )?;
    let mut md = format!(
        "# Identification of {}\n\n{} samples at {:.4} s{}, cutoff {}; regressor condition \
         {:.3e}; RMS force residual {:.3} %{}.\n\n",
        report.input,
        report.samples,
        report.sampling_period_s,
        if report.resampled { " (resampled)" } else { "" },
        report
            .cutoff_hz
            .map_or("none".to_string(), |c| format!("{c} Hz")),
        report.regressor_condition,
        100.0 * report.rms_rel_residual,
        report
            .validation_rms_rel_residual
            .map_or(String::new(), |v| format!(
                "; on the validation run {:.3} %",
                100.0 * v
            )),
    );
    md += "![forces](forces.svg)\n\n![residuals](residuals.svg)\n\n";
    md += "## Physical parameters\n\n| parameter | value | std |\n|---|---|---|\n";
    let d = &report.robot_distribution;
    for (i, k) in d.keys.iter().enumerate() {
        md += &format!(
            "| `{k}` | {:.6} | {:.2e} |\n",
            d.mean[i],
            d.covariance[i][i].max(0.0).sqrt()
        );
    }
    md += "\n## Base parameters\n\n| base parameter | value | std | from the data |\n|---|---|---|---|\n";
    for b in &report.base_parameters {
        md += &format!(
            "| `{}` | {:.6e} | {:.2e} | {:.1} % |\n",
            b.name,
            b.value,
            b.std,
            100.0 * b.data_share
        );
    }
    if !report.warnings.is_empty() {
        md += "\n## Warnings\n\n";
        for n in &report.warnings {
            md += &format!("- {n}\n");
        }
    }
    md += "\nMethod: docs/identification.md of the upsps-twin repository.\n";
    Ok(vec![
        (PAGE_FILES[0], md),
        (PAGE_FILES[1], forces),
        (PAGE_FILES[2], residuals),
    ])
}
