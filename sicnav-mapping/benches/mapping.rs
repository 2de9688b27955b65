//! Benchmarks of segment extraction and hybrid A*.
//!
//! `cargo bench -p sicnav-mapping --bench mapping`
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sicnav_mapping::planner::{plan, PlannerParams};
use sicnav_mapping::segments::{extract, SegmentParams};
use sicnav_mapping::testmaps;
use sicnav_mapping::InflatedGrid;
use std::hint::black_box;
use std::time::Duration;

fn segments(c: &mut Criterion) {
    let mut g = c.benchmark_group("segments/extract_10m_5cm");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    let p = SegmentParams::default();
    for (name, grid, corner) in [
        (
            "rooms",
            testmaps::rooms_with_doors(3, 3, 6.0, 1.2, 0.05, 7),
            [4.0, 4.0],
        ),
        ("plaza", testmaps::plaza(24.0, 0.05, 11, 25), [7.0, 7.0]),
        ("maze", testmaps::maze(6, 2.5, 0.4, 0.05, 5), [4.0, 4.0]),
        ("corridor", testmaps::corridor(24.0, 2.0, 0.05), [10.0, 0.0]),
    ] {
        let (info, occ) = testmaps::window(&grid, corner, 10.0);
        g.bench_with_input(
            BenchmarkId::from_parameter(name),
            &(info, occ),
            |b, (info, occ)| b.iter(|| extract(black_box(info), black_box(occ), &p).unwrap()),
        );
    }
    g.finish();
}

fn hybrid(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan/hybrid_astar_100m_10cm");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let p = PlannerParams::default();
    for case in testmaps::plan_cases(0.1) {
        let inflated = InflatedGrid::from_grid(&case.grid, 0.25, false);
        g.bench_function(BenchmarkId::from_parameter(case.name), |b| {
            b.iter(|| plan(black_box(&inflated), case.start, case.goal, &p).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, segments, hybrid);
criterion_main!(benches);
