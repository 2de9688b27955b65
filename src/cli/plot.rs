//! Solve-time scaling plot of `sicnav bench-solve`.
use super::bench_solve::Row;
use plotters::prelude::*;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../../sicnav-sim/assets/DejaVuSans.ttf");

/// Two panels: warm-start median and p90 solve time against the number of
/// ORCA humans (models `sicnav_h<N>_k8`) and against the horizon
/// (`sicnav_h2_k<K>`).
pub fn scaling_plot(rows: &[Row], path: &Path) -> Result<(), String> {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let parse = |m: &str| -> Option<(usize, usize)> {
        let rest = m.strip_prefix("sicnav_h")?;
        let (h, k) = rest.split_once("_k")?;
        Some((h.parse().ok()?, k.parse().ok()?))
    };
    let warm: Vec<(usize, usize, f64, f64)> = rows
        .iter()
        .filter(|r| r.mode == "warm")
        .filter_map(|r| parse(&r.model).map(|(h, k)| (h, k, r.median_ms, r.p90_ms)))
        .collect();
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 2));
    let series = [
        (
            "ORCA humans (horizon 8)",
            warm.iter()
                .filter(|w| w.1 == 8)
                .map(|w| (w.0, w.2, w.3))
                .collect::<Vec<_>>(),
        ),
        (
            "horizon steps (2 ORCA humans)",
            warm.iter()
                .filter(|w| w.0 == 2)
                .map(|w| (w.1, w.2, w.3))
                .collect::<Vec<_>>(),
        ),
    ];
    for (panel, (xlabel, pts)) in panels.iter().zip(series.iter()) {
        let mut pts = pts.clone();
        pts.sort_by_key(|p| p.0);
        let xmax = pts.iter().map(|p| p.0).max().unwrap_or(1) as f64 + 1.0;
        let ymax = pts.iter().map(|p| p.2).fold(1.0, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("warm-started solve time vs {xlabel}"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..xmax, 0.0..ymax)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(*xlabel)
            .y_desc("solve time (ms)")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| e.to_string())?;
        for (name, idx, color) in [("median", 1usize, BLUE), ("p90", 2usize, RED)] {
            let data: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0 as f64, if idx == 1 { p.1 } else { p.2 }))
                .collect();
            chart
                .draw_series(LineSeries::new(data.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(data.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}
