//! Timing breakdown of segment extraction on a 10 m window at 5 cm (development aid).
//!
//! `cargo run --release -p sicnav-mapping --example seg_profile [rooms|plaza|maze|corridor]`
use sicnav_mapping::outline::{square_dilation, square_opening, trace_rings};
use sicnav_mapping::segments::{clusters, extract, thick_square_cells, SegmentParams};
use sicnav_mapping::testmaps;
use std::time::Instant;

fn time<T>(label: &str, n: usize, mut f: impl FnMut() -> T) -> T {
    let t = Instant::now();
    let mut out = f();
    for _ in 1..n {
        out = std::hint::black_box(f());
    }
    println!(
        "{label}: {:.3} ms",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    out
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "rooms".into());
    let (grid, corner) = match which.as_str() {
        "corridor" => (testmaps::corridor(24.0, 2.0, 0.05), [10.0, 0.0]),
        "plaza" => (testmaps::plaza(24.0, 0.05, 11, 25), [7.0, 7.0]),
        "maze" => (testmaps::maze(6, 2.5, 0.4, 0.05, 5), [4.0, 4.0]),
        _ => (
            testmaps::rooms_with_doors(3, 3, 6.0, 1.2, 0.05, 7),
            [4.0, 4.0],
        ),
    };
    let (info, occ) = testmaps::window(&grid, corner, 10.0);
    let p = SegmentParams::default();
    let n = 300;
    let (w, h) = (info.width, info.height);
    if std::env::var("ONLY_EXTRACT").is_ok() {
        let iters = std::env::var("ITERS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3000);
        time("extract", iters, || extract(&info, &occ, &p).unwrap());
        return;
    }
    time("clusters", n, || clusters(&info, &occ));
    let m = thick_square_cells(info.resolution, p.line_tolerance);
    let thick = time("square_opening", n, || square_opening(w, h, &occ, m));
    time("square_dilation", n, || square_dilation(w, h, &thick, 5));
    time("trace_rings(thick)", n, || trace_rings(w, h, &thick));
    let o = time("extract", n, || extract(&info, &occ, &p).unwrap());
    println!(
        "{which}: {} segments, {} clusters, {} occupied cells, {} thick",
        o.segments().len(),
        o.clusters.len(),
        occ.iter().filter(|&&o| o).count(),
        thick.iter().filter(|&&o| o).count()
    );
}
