//! PNG pictures with plotters (bitmap backend, the embedded DejaVu Sans font):
//! the paper's four-panel noise-sweep figure and trajectory pictures.
use crate::bench::TracedEpisode;
use crate::metrics::{Aggregate, Stat};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The font is embedded at build time; a failure here would be a corrupt asset.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn e<E: std::fmt::Debug>(err: E) -> String {
    format!("plot: {err:?}")
}

/// The four-panel figure of the paper (navigation time, freezing instances,
/// robot-human collisions, robot-wall collisions against the noise std; one
/// line per method with 95% interval bars).
pub fn four_panel(aggs: &[Aggregate], path: &Path) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (title, body) = root.split_vertically(50);
    title
        .draw(&Text::new(
            "Corridor benchmark vs. observation noise (mean ± 95% CI)",
            (380, 12),
            ("sans-serif", 26).into_font(),
        ))
        .map_err(e)?;
    let panels = body.split_evenly((2, 2));
    let mut methods: Vec<String> = Vec::new();
    let mut method_names: Vec<&str> = Vec::new();
    for a in aggs {
        if !methods.contains(&a.series()) {
            methods.push(a.series());
        }
        if !method_names.contains(&a.method.as_str()) {
            method_names.push(&a.method);
        }
    }
    type Get = fn(&Aggregate) -> Stat;
    let specs: [(&str, &str, Get); 4] = [
        ("(a) Navigation time", "navigation time (s)", |a| a.nav_time),
        (
            "(b) Robot freezing instances",
            "freezing instances / episode",
            |a| a.freezing,
        ),
        ("(c) Robot-human collisions", "collisions / episode", |a| {
            a.human_collisions
        }),
        ("(d) Robot-wall collisions", "collisions / episode", |a| {
            a.wall_collisions
        }),
    ];
    let x_max = aggs
        .iter()
        .map(|a| a.noise_std)
        .fold(0.0, f64::max)
        .max(0.05)
        * 1.05;
    // The legend goes where the data is not: the upper left for a sweep (the
    // low levels have the low values), the upper right when every point is at 0.
    let all_at_zero = aggs.iter().all(|a| a.noise_std == 0.0);
    let legend_at = || {
        if all_at_zero {
            SeriesLabelPosition::UpperRight
        } else {
            SeriesLabelPosition::UpperLeft
        }
    };
    for (panel, (name, ylabel, get)) in panels.iter().zip(specs.iter()) {
        // Every plotted quantity is non-negative: the axis starts at 0.
        let mut y_max: f64 = 0.0;
        for a in aggs {
            let s = get(a);
            if s.mean.is_finite() {
                let ci = if s.ci95.is_finite() { s.ci95 } else { 0.0 };
                y_max = y_max.max(s.mean + ci);
            }
        }
        let y_min = 0.0;
        let y_max = if y_max > 0.0 { y_max * 1.1 } else { 1.0 };
        let mut chart = ChartBuilder::on(panel)
            .caption(*name, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.005..x_max, y_min..y_max)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("noise std (m, m/s)")
            .y_desc(*ylabel)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        for m in methods.iter() {
            // One colour per method; other observation modes than `additive`
            // get triangles and a thinner line.
            let first = aggs.iter().find(|a| a.series() == *m);
            let method = first.map_or(m.as_str(), |a| a.method.as_str());
            let k = method_names.iter().position(|n| *n == method).unwrap_or(0);
            let color = COLORS[k % COLORS.len()];
            let additive = first.is_none_or(|a| a.observation == "additive");
            let width = if additive { 3 } else { 2 };
            let mut pts: Vec<(f64, Stat)> = aggs
                .iter()
                .filter(|a| a.series() == *m)
                .map(|a| (a.noise_std, get(a)))
                .filter(|(_, s)| s.mean.is_finite())
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|(x, s)| (*x, s.mean)),
                    color.stroke_width(3),
                ))
                .map_err(e)?
                .label(m.as_str())
                .legend(move |(x, y)| {
                    // Both markers, one of size 0 (one element type for both modes).
                    let (disc, tri) = if additive { (5, 0) } else { (0, 8) };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (25, 0)], color.stroke_width(width))
                        + Circle::new((12, 0), disc, color.filled())
                        + TriangleMarker::new((12, 0), tri, color.filled())
                });
            if additive {
                chart
                    .draw_series(
                        pts.iter()
                            .map(|(x, s)| Circle::new((*x, s.mean), 5, color.filled())),
                    )
                    .map_err(e)?;
            } else {
                chart
                    .draw_series(
                        pts.iter()
                            .map(|(x, s)| TriangleMarker::new((*x, s.mean), 8, color.filled())),
                    )
                    .map_err(e)?;
            }
            chart
                .draw_series(
                    pts.iter()
                        .filter(|(_, s)| s.ci95.is_finite())
                        .map(|(x, s)| {
                            PathElement::new(
                                vec![(*x, s.mean - s.ci95), (*x, s.mean + s.ci95)],
                                color.stroke_width(1),
                            )
                        }),
                )
                .map_err(e)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(legend_at())
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// A trajectory picture: walls, the robot's path with its footprint every
/// second, the humans' paths (starts as triangles, discs every second), and
/// the planner's predicted paths (robot plan in light blue, human predictions
/// in light red) every 2 s.
pub fn trajectory(t: &TracedEpisode, path: &Path) -> Result<(), String> {
    register_font();
    let mut xs: Vec<f64> = vec![t.scenario.robot_goal[0]];
    let mut ys: Vec<f64> = vec![t.scenario.robot_goal[1]];
    for p in &t.trace.robot {
        xs.push(p[0]);
        ys.push(p[1]);
    }
    for hs in &t.trace.humans {
        for p in hs {
            xs.push(p[0]);
            ys.push(p[1]);
        }
    }
    for w in &t.scenario.walls {
        for p in w {
            xs.push(p[0]);
            ys.push(p[1]);
        }
    }
    let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min) - 0.6;
    let hi = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 0.6;
    let (x0, x1, y0, y1) = (lo(&xs), hi(&xs), lo(&ys), hi(&ys));
    // Equal axes: pick the canvas to match the data's aspect ratio.
    let plot_h = 1100.0;
    let w = ((x1 - x0) / (y1 - y0) * plot_h).clamp(250.0, 1400.0) + 230.0;
    let w = w.max(560.0);
    let full = BitMapBackend::new(path, (w as u32, (plot_h + 170.0) as u32)).into_drawing_area();
    full.fill(&WHITE).map_err(e)?;
    let (head, root) = full.split_vertically(60);
    let m = &t.metrics;
    let caption = format!(
        "{}{} | {} #{} | {}",
        m.method,
        if m.observation == "additive" {
            String::new()
        } else {
            format!(" [{}]", m.observation)
        },
        m.scenario,
        m.index,
        if m.success {
            format!("goal in {:.1} s", m.nav_time.unwrap_or(f64::NAN))
        } else {
            "no success".to_string()
        }
    );
    let sub = format!(
        "freezing {}  human coll. {}  wall coll. {}",
        m.freezing_instances, m.human_collisions, m.wall_collisions
    );
    head.draw(&Text::new(caption, (10, 8), ("sans-serif", 20).into_font()))
        .map_err(e)?;
    head.draw(&Text::new(sub, (10, 34), ("sans-serif", 16).into_font()))
        .map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    for wseg in &t.scenario.walls {
        chart
            .draw_series(LineSeries::new(
                wseg.iter().map(|p| (p[0], p[1])),
                BLACK.stroke_width(4),
            ))
            .map_err(e)?;
    }
    let px_per_m = plot_h / (y1 - y0);
    let disc = |r: f64| ((r * px_per_m).round() as i32).max(2);
    // Predictions every 8 cycles (2 s).
    for (k, plan) in t.trace.plans.iter().enumerate().step_by(8) {
        chart
            .draw_series(LineSeries::new(
                plan.iter().map(|p| (p[0], p[1])),
                COLORS[0].mix(0.5).stroke_width(1),
            ))
            .map_err(e)?;
        for pred in &t.trace.predictions[k] {
            chart
                .draw_series(LineSeries::new(
                    pred.iter().map(|p| (p[0], p[1])),
                    COLORS[1].mix(0.4).stroke_width(1),
                ))
                .map_err(e)?;
        }
    }
    let nh = t.trace.humans.first().map(|h| h.len()).unwrap_or(0);
    for i in 0..nh {
        let color = COLORS[(i + 1) % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                t.trace.humans.iter().map(|h| (h[i][0], h[i][1])),
                color.stroke_width(2),
            ))
            .map_err(e)?
            .label(format!("human {i}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        let st = t.scenario.humans[i].start;
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (st[0], st[1]),
                7,
                color.filled(),
            )))
            .map_err(e)?;
        let r = t.scenario.humans[i].radius;
        chart
            .draw_series(
                t.trace.humans.iter().step_by(4).map(|h| {
                    Circle::new((h[i][0], h[i][1]), disc(r), color.mix(0.35).stroke_width(1))
                }),
            )
            .map_err(e)?;
    }
    let rc = COLORS[0];
    chart
        .draw_series(LineSeries::new(
            t.trace.robot.iter().map(|p| (p[0], p[1])),
            rc.stroke_width(3),
        ))
        .map_err(e)?
        .label(format!("robot ({})", m.method))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], rc.stroke_width(3)));
    chart
        .draw_series(
            t.trace
                .robot
                .iter()
                .step_by(4)
                .map(|p| Circle::new((p[0], p[1]), disc(0.25), rc.mix(0.5).stroke_width(1))),
        )
        .map_err(e)?;
    let rs = t.scenario.robot_start;
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            (rs[0], rs[1]),
            7,
            rc.filled(),
        )))
        .map_err(e)?
        .label("start (triangles)")
        .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, rc.filled()));
    let g = t.scenario.robot_goal;
    chart
        .draw_series(std::iter::once(Cross::new(
            (g[0], g[1]),
            8,
            BLACK.stroke_width(3),
        )))
        .map_err(e)?
        .label("robot goal")
        .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
