//! Development aid: per-cluster shapes, segment counts and errors of the test maps.
//!
//! `SHOW=rooms0.050 cargo run --release -p sicnav-mapping --example seg_debug`
//! (`SHOW=<map><res><cluster>` prints that cluster's shapes).
use sicnav_mapping::segments::{extract, hausdorff, SegmentParams, Shape};
use sicnav_mapping::testmaps;
fn main() {
    for res in [0.05, 0.1] {
        for (name, grid) in testmaps::suite(res, false) {
            let o = extract(
                grid.info(),
                &grid.occupied_mask(),
                &SegmentParams::default(),
            )
            .unwrap();
            for (ci, c) in o.clusters.iter().enumerate() {
                let bad = c
                    .segments()
                    .iter()
                    .any(|s| s.iter().flatten().any(|v| !v.is_finite()));
                let kinds: Vec<String> = c
                    .shapes
                    .iter()
                    .map(|s| match s {
                        Shape::Line(_) => "L".to_string(),
                        Shape::Polygon(v) => format!("P{}", v.len()),
                        Shape::Region(r) => {
                            format!("R{:?}", r.iter().map(|x| x.len()).collect::<Vec<_>>())
                        }
                    })
                    .collect();
                if bad {
                    println!("{name} {res} cluster {ci} NaN: {:?}", c.shapes);
                    continue;
                }
                let e = hausdorff(c, res);
                if std::env::var("SHOW").is_ok_and(|v| v == format!("{name}{res}{ci}")) {
                    for s in &c.shapes {
                        println!("  {s:?}");
                    }
                }
                println!(
                    "{name} {res} c{ci} cells {} segs {} {:?} {}",
                    c.cells.len(),
                    c.segments().len(),
                    e,
                    kinds.join(",")
                );
            }
        }
    }
}
