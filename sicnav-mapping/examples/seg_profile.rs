//! Timing breakdown of segment extraction on the rooms window (development aid).
//!
//! `cargo run --release -p sicnav-mapping --example seg_profile`
use sicnav_mapping::segments::{clusters, extract, SegmentParams};
use sicnav_mapping::testmaps;
use std::time::Instant;

fn main() {
    let (grid, corner) = if std::env::args().nth(1).as_deref() == Some("corridor") {
        (testmaps::corridor(24.0, 2.0, 0.05), [10.0, 0.0])
    } else {
        (
            testmaps::rooms_with_doors(3, 3, 6.0, 1.2, 0.05, 7),
            [4.0, 4.0],
        )
    };
    let (info, occ) = testmaps::window(&grid, corner, 10.0);
    let p = SegmentParams::default();
    let n = 200;
    let t = Instant::now();
    for _ in 0..n {
        std::hint::black_box(clusters(&info, &occ));
    }
    println!(
        "clusters: {:.3} ms",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    let t = Instant::now();
    let mut segs = 0;
    for _ in 0..n {
        segs = extract(&info, &occ, &p).unwrap().segments().len();
    }
    println!(
        "extract: {:.3} ms, {segs} segments, {} occupied cells",
        t.elapsed().as_secs_f64() * 1e3 / n as f64,
        occ.iter().filter(|&&o| o).count()
    );
}
