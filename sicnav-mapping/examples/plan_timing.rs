//! Quick timing of the planner benchmark cases (one run each), with path stats.
//!
//! `cargo run --release -p sicnav-mapping --example plan_timing`
use sicnav_mapping::planner::{plan, PlannerParams};
use sicnav_mapping::segments::{extract, hausdorff, SegmentParams, Shape};
use sicnav_mapping::{testmaps, InflatedGrid};
use std::time::Instant;

fn main() {
    let mut p = PlannerParams::default();
    if let Ok(w) = std::env::var("HW") {
        p.heuristic_weight = w.parse().unwrap();
    }
    if let Ok(w) = std::env::var("HF") {
        p.heuristic_factor = w.parse().unwrap();
    }
    println!("| map | inflate ms | plan ms | expansions | analytic | length m |");
    println!("|---|---|---|---|---|---|");
    for case in testmaps::plan_cases(0.1) {
        let t = Instant::now();
        let g = InflatedGrid::from_grid(&case.grid, 0.25, false);
        let ti = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        match plan(&g, case.start, case.goal, &p) {
            Ok(path) => println!(
                "| {} | {ti:.1} | {:.1} | {} | {} | {:.1} |",
                case.name,
                t.elapsed().as_secs_f64() * 1e3,
                path.stats.expansions,
                path.stats.analytic,
                path.length
            ),
            Err(e) => println!(
                "| {} | {ti:.1} | {:.1} | - | - | {e} |",
                case.name,
                t.elapsed().as_secs_f64() * 1e3
            ),
        }
    }
    for case in testmaps::plan_cases(0.1) {
        let t = Instant::now();
        let o = extract(
            case.grid.info(),
            &case.grid.occupied_mask(),
            &SegmentParams::default(),
        )
        .unwrap();
        println!(
            "extract {} 100 m: {} segments in {:.1} ms",
            case.name,
            o.segments().len(),
            t.elapsed().as_secs_f64() * 1e3
        );
    }
    println!();
    println!("| map (res) | clusters | segments | lines / hulls / region rings | max surface->shapes m | max shapes->cells m | max any cell->shapes m | bound res+tol m | extract ms |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for res in [0.05, 0.1] {
        for (name, grid) in testmaps::suite(res, false) {
            let t = Instant::now();
            let o = extract(
                grid.info(),
                &grid.occupied_mask(),
                &SegmentParams::default(),
            )
            .unwrap();
            let te = t.elapsed().as_secs_f64() * 1e3;
            let (mut a, mut b, mut c) = (0.0f64, 0.0f64, 0.0f64);
            let (mut nl, mut nh, mut nr) = (0, 0, 0);
            for s in o.clusters.iter().flat_map(|c| &c.shapes) {
                match s {
                    Shape::Line(_) => nl += 1,
                    Shape::Polygon(_) => nh += 1,
                    Shape::Region(r) => nr += r.len(),
                }
            }
            for cl in &o.clusters {
                let e = hausdorff(cl, res);
                a = a.max(e.surface_to_shapes);
                b = b.max(e.shapes_to_cells);
                c = c.max(e.cells_to_shapes);
            }
            println!(
                "| {name} ({res}) | {} | {} | {nl} / {nh} / {nr} | {a:.3} | {b:.3} | {c:.3} | {:.2} | {te:.2} |",
                o.clusters.len(),
                o.segments().len(),
                res + SegmentParams::default().line_tolerance
            );
        }
    }
}
