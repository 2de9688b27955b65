//! `sicnav plan`: hybrid A* global plan on a ROS `map_server` map.
//!
//! Writes `{"path": [[x, y, theta], ...], "length": m, "segments": [[[x1, y1], [x2, y2]], ...]}`
//! (map frame; extra fields: `reverse`, `expansions`, `analytic`, `radius`) and,
//! with `--png`, a picture of the map, the inflation, the path and the segments.
//! Exit status: 0 planned, 2 bad input (map, parameters, start/goal outside the
//! map or in an obstacle), 3 no path (reason on stderr), 1 output not writable.
use sicnav_mapping::mapio::load_map;
use sicnav_mapping::planner::{plan, PlanError, PlannerParams};
use sicnav_mapping::render::{render_png, Picture};
use sicnav_mapping::segments::{extract, SegmentParams};
use sicnav_mapping::InflatedGrid;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The map's YAML file (ROS map_server format: image, resolution, origin, negate, thresholds, mode).
    #[arg(long)]
    pub map: PathBuf,
    /// Start pose `x,y,theta` (m, m, rad; map frame).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub start: [f64; 3],
    /// Goal pose `x,y,theta`.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub goal: [f64; 3],
    /// Output JSON file.
    #[arg(long)]
    pub out: PathBuf,
    /// Optional PNG picture of map, path and segments.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Robot radius: obstacles are inflated by it (m).
    #[arg(long, default_value_t = 0.25)]
    pub radius: f64,
    /// Smallest turning radius of the path (m).
    #[arg(long, default_value_t = 0.5)]
    pub turning_radius: f64,
    /// Spacing of the output poses (m), e.g. preferred speed x MPC step.
    #[arg(long, default_value_t = 0.1)]
    pub spacing: f64,
    /// Heading bins of the search.
    #[arg(long, default_value_t = 72)]
    pub heading_bins: usize,
    /// Forbid reverse driving.
    #[arg(long)]
    pub no_reverse: bool,
    /// Expansion budget of the search (bounds its time).
    #[arg(long, default_value_t = 300_000)]
    pub max_expansions: usize,
    /// Heuristic weight (>= 1; larger is faster and less optimal).
    #[arg(long, default_value_t = 1.2)]
    pub heuristic_weight: f64,
    /// Smoothing iterations (0: none).
    #[arg(long, default_value_t = 100)]
    pub smoothing_iterations: usize,
    /// Treat unknown cells as obstacles (default: traversable, like nav2's allow_unknown).
    #[arg(long)]
    pub unknown_is_obstacle: bool,
    /// Segment tolerance (m): largest distance of a cell centre from its line;
    /// every occupied cell lies within it plus half a cell of its cluster's closed shapes.
    #[arg(long, default_value_t = 0.1)]
    pub segment_tolerance: f64,
    /// Longer side of the PNG (pixels).
    #[arg(long, default_value_t = 1000)]
    pub png_size: u32,
}

fn parse_pose(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected x,y,theta (three numbers), got `{s}`"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|_| format!("`{p}` is not a number in `{s}`"))?;
        if !o.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
    }
    Ok(out)
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    let fail = |code: u8, msg: String| {
        eprintln!("sicnav plan: {msg}");
        ExitCode::from(code)
    };
    if !(args.radius.is_finite() && args.radius >= 0.0) {
        return fail(
            2,
            format!(
                "--radius must be a non-negative number, got {}",
                args.radius
            ),
        );
    }
    let grid = match load_map(&args.map) {
        Ok(g) => g,
        Err(e) => return fail(2, e.to_string()),
    };
    let params = PlannerParams {
        min_turning_radius: args.turning_radius,
        heading_bins: args.heading_bins,
        allow_reverse: !args.no_reverse,
        max_expansions: args.max_expansions,
        heuristic_weight: args.heuristic_weight,
        smoothing_iterations: args.smoothing_iterations,
        spacing: args.spacing,
        ..PlannerParams::default()
    };
    if let Err(e) = params.validate() {
        return fail(2, e.to_string());
    }
    let seg_params = SegmentParams {
        line_tolerance: args.segment_tolerance,
        ..SegmentParams::default()
    };
    let obstacles = match extract(grid.info(), &grid.occupied_mask(), &seg_params) {
        Ok(o) => o,
        Err(e) => return fail(2, e.to_string()),
    };
    let segments = obstacles.segments();
    let inflated = InflatedGrid::from_grid(&grid, args.radius, args.unknown_is_obstacle);
    let path = match plan(&inflated, args.start, args.goal, &params) {
        Ok(p) => p,
        Err(PlanError::NoPath(reason)) => return fail(3, format!("no path: {reason}")),
        Err(e) => return fail(2, e.to_string()),
    };
    let doc = serde_json::json!({
        "path": path.poses,
        "length": path.length,
        "segments": segments,
        "reverse": path.reverse,
        "expansions": path.stats.expansions,
        "analytic": path.stats.analytic,
        "radius": args.radius,
    });
    if let Err(e) = std::fs::write(&args.out, format!("{doc}\n")) {
        return fail(1, format!("cannot write {}: {e}", args.out.display()));
    }
    if let Some(png) = &args.png {
        let pic = Picture {
            grid: &grid,
            inflated: Some(&inflated),
            path: &path.poses,
            reverse: &path.reverse,
            segments: &segments,
            start_goal: Some((args.start, args.goal)),
        };
        if let Err(e) = render_png(&pic, png, args.png_size) {
            return fail(1, e.to_string());
        }
    }
    eprintln!(
        "sicnav plan: {} poses, {:.2} m, {} segments, {} expansions",
        path.poses.len(),
        path.length,
        segments.len(),
        path.stats.expansions
    );
    ExitCode::SUCCESS
}
