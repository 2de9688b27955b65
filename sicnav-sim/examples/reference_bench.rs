//! The benchmark with the reference planners of this crate only (no MPC),
//! without the command-line tool: `cargo run -p sicnav-sim --release --example
//! reference_bench -- [SCENARIOS] [KIND] [OUT]`.
use sicnav_sim::bench::{run_bench, summary_markdown, write_outputs, BenchConfig, Method};
use sicnav_sim::planners::{builtin, BUILTIN};
use sicnav_sim::scenario::ScenarioKind;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenarios = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let kind = args
        .get(2)
        .and_then(|s| ScenarioKind::parse(s))
        .unwrap_or(ScenarioKind::Corridor);
    let out = args
        .get(3)
        .cloned()
        .unwrap_or_else(|| "out/reference_bench".into());
    let methods: Vec<Method> = BUILTIN
        .iter()
        .map(|n| Method {
            name: n.to_string(),
            factory: builtin(n).expect("builtin"),
        })
        .collect();
    let cfg = BenchConfig {
        kind,
        scenarios,
        noise: vec![0.0, 0.05],
        ..BenchConfig::default()
    };
    match run_bench(&cfg, &methods, true) {
        Ok(res) => {
            print!("{}", summary_markdown(&cfg, &res));
            if let Err(e) = write_outputs(&cfg, &res, std::path::Path::new(&out)) {
                eprintln!("{e}");
            }
        }
        Err(e) => eprintln!("{e}"),
    }
}
