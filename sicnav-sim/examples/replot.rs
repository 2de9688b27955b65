//! Redraws the four-panel figure from one or more `summary.csv` files (for
//! example a default run split per method): `cargo run -p sicnav-sim --release
//! --example replot -- OUT.png a/summary.csv b/summary.csv ...`.
use sicnav_sim::metrics::{Aggregate, Stat};
use std::collections::HashMap;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: replot OUT.png summary.csv...");
        std::process::exit(2);
    }
    let mut aggs = Vec::new();
    for path in &args[1..] {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("{path}: {e}");
                std::process::exit(2);
            }
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        for l in lines {
            let cells: HashMap<&str, &str> = header.iter().copied().zip(l.split(',')).collect();
            let num = |k: &str| {
                cells
                    .get(k)
                    .and_then(|v| v.parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            };
            let stat = |k: &str| Stat {
                mean: num(&format!("{k}_mean")),
                ci95: num(&format!("{k}_ci95")),
                n: num("episodes") as usize,
            };
            let mut a = Aggregate::of(
                cells.get("method").copied().unwrap_or("?"),
                num("noise_std"),
                &[],
            );
            if let Some(o) = cells.get("observation") {
                a.observation = o.to_string();
            }
            a.episodes = num("episodes") as usize;
            a.success_rate = num("success_rate");
            a.nav_time = stat("nav_time");
            a.freezing = stat("freezing");
            a.human_collisions = stat("human_collisions");
            a.wall_collisions = stat("wall_collisions");
            aggs.push(a);
        }
    }
    if let Err(e) = sicnav_sim::plot::four_panel(&aggs, std::path::Path::new(&args[0])) {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
