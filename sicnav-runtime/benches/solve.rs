//! Criterion benchmarks of one MPC solve: `solve/<model>/<situation>/{cold,warm}`
//! over fixed seeded situations (see `sicnav_runtime::situations`).
use criterion::{criterion_group, criterion_main, Criterion};
use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::situations::situation;
use std::hint::black_box;

fn solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve");
    g.sample_size(20);
    for model in ["cvmm_k8", "sicnav_h1_k8", "sicnav_h2_k8"] {
        let mut mpc = Mpc::new(model).unwrap();
        for i in [0u64, 3, 7] {
            let obs = situation(1, i);
            g.bench_function(format!("{model}/s{i}/cold"), |b| {
                b.iter(|| {
                    mpc.reset();
                    black_box(mpc.solve(&obs, false).info.iterations)
                })
            });
            mpc.reset();
            let _ = mpc.solve(&obs, false);
            g.bench_function(format!("{model}/s{i}/warm"), |b| {
                b.iter(|| black_box(mpc.solve(&obs, true).info.iterations))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, solve);
criterion_main!(benches);
