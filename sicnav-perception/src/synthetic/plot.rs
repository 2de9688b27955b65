//! PNG plot of tracks vs. truth (plotters, bitmap backend, embedded DejaVu Sans).

use crate::synthetic::eval::{EvalReport, EvalTrace};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            log::warn!("plot: embedded font refused");
        }
    });
}

/// Errors while drawing.
#[derive(Debug, thiserror::Error)]
#[error("plot failed: {0}")]
pub struct PlotError(String);

fn e<E: std::fmt::Display>(x: E) -> PlotError {
    PlotError(x.to_string())
}

/// Draws truth (grey), confirmed tracks (one colour per id) and the false
/// positive detections (small red crosses) in the ground plane.
pub fn plot_tracks(
    path: &Path,
    trace: &EvalTrace,
    report: &EvalReport,
    title: &str,
) -> Result<(), PlotError> {
    ensure_font();
    let pts = trace
        .truth
        .iter()
        .flatten()
        .chain(trace.tracks.values().flatten());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let pad = 0.5;
    let root = BitMapBackend::new(path, (1000, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let caption = format!(
        "{title}: MOTA {:.3}, IDSW {}, pos RMSE {:.3} m, vel RMSE {:.3} m/s",
        report.mota, report.id_switches, report.position_rmse, report.velocity_rmse
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - pad)..(y1 + pad))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    let grey = RGBColor(150, 150, 150);
    for (i, tr) in trace.truth.iter().enumerate() {
        let s = chart
            .draw_series(LineSeries::new(
                tr.iter().map(|p| (p[0], p[1])),
                grey.stroke_width(5),
            ))
            .map_err(e)?;
        if i == 0 {
            s.label("truth").legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(5))
            });
        }
    }
    chart
        .draw_series(
            trace
                .detections
                .iter()
                .filter(|d| d.1)
                .map(|d| Cross::new((d.0[0], d.0[1]), 3, RED.stroke_width(1))),
        )
        .map_err(e)?
        .label("false-positive detections")
        .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(1)));
    for (k, (id, tr)) in trace.tracks.iter().enumerate() {
        let c = Palette99::pick(*id as usize).to_rgba();
        let s = chart
            .draw_series(LineSeries::new(
                tr.iter().map(|p| (p[0], p[1])),
                c.stroke_width(2),
            ))
            .map_err(e)?;
        if k == 0 {
            s.label("tracks (colour = id)")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        if let Some(p) = tr.last() {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{id}"),
                    (p[0], p[1]),
                    ("sans-serif", 13),
                )))
                .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
