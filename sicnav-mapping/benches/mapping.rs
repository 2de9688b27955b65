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

fn grid_updates(c: &mut Criterion) {
    let mut g = c.benchmark_group("grid");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    // One 360-beam scan (ranges 4-8 m) into a 10 m x 10 m window at 5 cm, two tracked humans.
    let mut w =
        sicnav_mapping::RollingWindow::new(10.0, 0.05, [0.0, 0.0], Default::default()).unwrap();
    let ranges: Vec<f64> = (0..360)
        .map(|k| 4.0 + 4.0 * ((k as f64) * 0.1).sin().abs())
        .collect();
    let humans = [[2.0, 1.0], [-1.0, 3.0]];
    g.bench_function("integrate_laser_360_10m_5cm", |b| {
        b.iter(|| {
            w.grid_mut().integrate_laser(
                [0.0, 0.0, 0.0],
                0.0,
                1f64.to_radians(),
                black_box(&ranges),
                &humans,
            )
        })
    });
    let big = testmaps::plan_cases(0.1).remove(1).grid;
    g.bench_function("inflate_100m_10cm", |b| {
        b.iter(|| InflatedGrid::from_grid(black_box(&big), 0.25, false))
    });
    g.finish();
}

criterion_group!(benches, segments, hybrid, grid_updates);
criterion_main!(benches);
