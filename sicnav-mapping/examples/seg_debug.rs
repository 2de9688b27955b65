//! Development aid: cluster statistics of the corridor window.
use sicnav_mapping::segments::{extract, SegmentParams, Shape};
use sicnav_mapping::testmaps;
fn main() {
    let (info, occ) = testmaps::window(&testmaps::corridor(24.0, 2.0, 0.05), [10.0, 0.0], 10.0);
    let o = extract(&info, &occ, &SegmentParams::default()).unwrap();
    for c in &o.clusters {
        let polys = c
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Polygon(_)))
            .count();
        println!(
            "cells {} surface {} shapes {} polys {}",
            c.cells.len(),
            c.surface.len(),
            c.shapes.len(),
            polys
        );
        for s in &c.shapes {
            println!("  {s:?}");
        }
    }
}
