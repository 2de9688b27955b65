use super::heuristic::grid_astar;
use super::*;
use crate::testmaps::{self, MapBuilder};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const RADIUS: f64 = 0.25;

/// Dense check: every point between consecutive poses is in a free cell.
pub(crate) fn assert_collision_free(g: &InflatedGrid, p: &Path) {
    let res = g.info().resolution;
    for w in p.poses.windows(2) {
        let (a, b) = (w[0], w[1]);
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = (l / (res / 4.0)).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            assert!(g.is_free(q), "path point {q:?} in a blocked cell");
        }
    }
}

/// Curvature of the output path within the turning limit (mean curvature over
/// stretches of two output spacings, 5 % for resampling), per driving direction.
pub(crate) fn assert_turning_limit(p: &Path, r_min: f64) {
    let mut start = 0;
    for k in 1..=p.poses.len() {
        if k == p.poses.len() || p.reverse[k] != p.reverse[start] {
            let end = k.min(p.poses.len() - 1);
            let run: Vec<[f64; 2]> = p.poses[start..=end].iter().map(|q| [q[0], q[1]]).collect();
            let c = max_curvature(&run, 0.2);
            assert!(
                c <= 1.05 / r_min,
                "curvature {c} beyond 1/{r_min} on poses {start}..={end}"
            );
            start = k;
        }
    }
}

fn free_pose(g: &InflatedGrid, rng: &mut ChaCha8Rng, clearance: f64) -> [f64; 3] {
    let [x0, y0, x1, y1] = g.info().bounds();
    loop {
        let p = [rng.random_range(x0..x1), rng.random_range(y0..y1)];
        if g.is_free(p) && g.clearance(p) >= clearance {
            return [p[0], p[1], rng.random_range(-PI..PI)];
        }
    }
}

#[test]
fn open_map_path_reaches_goal() {
    let mut b = MapBuilder::new(12.0, 8.0, 0.05);
    b.border(0.2).disc([6.0, 4.0], 1.0);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let params = PlannerParams::default();
    let p = plan(&g, [1.0, 4.0, 0.0], [11.0, 4.0, 0.0], &params).unwrap();
    let last = *p.poses.last().unwrap();
    assert!((last[0] - 11.0).abs() < 1e-6 && (last[1] - 4.0).abs() < 1e-6);
    assert!(p.length > 10.0 && p.length < 13.0, "length {}", p.length);
    assert_collision_free(&g, &p);
    assert_turning_limit(&p, params.min_turning_radius);
    // Spacing.
    for w in p.poses.windows(2).take(p.poses.len() - 2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        assert!(l <= params.spacing + 1e-6 && l > 0.0, "spacing {l}");
    }
}

#[test]
fn spacing_follows_preferred_speed() {
    let mut b = MapBuilder::new(12.0, 6.0, 0.05);
    b.border(0.2);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let params = PlannerParams::default().with_preferred_speed(1.0, 0.25);
    assert_eq!(params.spacing, 0.25);
    let p = plan(&g, [1.0, 3.0, 0.0], [11.0, 3.5, 0.0], &params).unwrap();
    for w in p.poses.windows(2).take(p.poses.len() - 2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        assert!(l <= 0.25 + 1e-6 && l > 0.2, "spacing {l}");
    }
    assert_collision_free(&g, &p);
    assert_eq!(
        PlannerParams::default()
            .with_preferred_speed(-1.0, 0.25)
            .spacing,
        0.1
    );
}

#[test]
fn goal_behind_uses_reverse_or_turn() {
    let mut b = MapBuilder::new(10.0, 10.0, 0.1);
    b.border(0.2);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let params = PlannerParams {
        reverse_penalty: 1.0,
        ..Default::default()
    };
    let p = plan(&g, [5.0, 5.0, 0.0], [3.0, 5.0, 0.0], &params).unwrap();
    assert_collision_free(&g, &p);
    assert_turning_limit(&p, params.min_turning_radius);
    assert!(
        p.reverse.iter().any(|&r| r),
        "driving 2 m backwards should reverse"
    );
}

/// A dead-end corridor too narrow to turn in, the goal behind the robot: the
/// first analytic expansion is a Reeds-Shepp path that backs out (no search),
/// collision-free and within the turning limit; without reversing, no path.
#[test]
fn reeds_shepp_shot_backs_out_of_a_dead_end() {
    let mut b = MapBuilder::new(10.0, 4.0, 0.05);
    b.rect(0.0, 0.0, 10.0, 4.0).clear(1.0, 1.5, 9.0, 2.5); // 1 m wide, closed at both ends
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let params = PlannerParams::default();
    let (start, goal) = ([7.0, 2.0, 0.0], [3.0, 2.0, 0.0]);
    let p = plan(&g, start, goal, &params).unwrap();
    assert!(p.stats.analytic, "{:?}", p.stats);
    assert_eq!(p.stats.expansions, 1, "{:?}", p.stats);
    assert!(p.reverse[..p.reverse.len() - 1].iter().all(|&r| r));
    assert!((p.length - 4.0).abs() < 0.05, "length {}", p.length);
    assert_collision_free(&g, &p);
    assert_turning_limit(&p, params.min_turning_radius);
    let forward_only = PlannerParams {
        allow_reverse: false,
        ..Default::default()
    };
    assert!(matches!(
        plan(&g, start, goal, &forward_only),
        Err(PlanError::NoPath(_))
    ));
}

/// A goal just behind and beside the robot in the open: the shot is taken when
/// the search's cost model prefers it (a cheap reverse), and the path reaches
/// the goal pose exactly, with a cusp, free and within the turning limit.
#[test]
fn reeds_shepp_shot_with_a_cusp() {
    let mut b = MapBuilder::new(10.0, 10.0, 0.05);
    b.border(0.2);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let params = PlannerParams {
        reverse_penalty: 1.0,
        switch_penalty: 0.1,
        ..Default::default()
    };
    let (start, goal) = ([5.0, 5.0, 0.0], [4.2, 5.6, 0.6]);
    let p = plan(&g, start, goal, &params).unwrap();
    assert!(p.stats.analytic);
    assert!(p.reverse.iter().any(|&r| r));
    let last = *p.poses.last().unwrap();
    assert!(
        (last[0] - goal[0]).hypot(last[1] - goal[1]) < 1e-6,
        "{last:?}"
    );
    let rs = super::reeds_shepp::length(start, goal, params.min_turning_radius);
    assert!(
        p.length <= rs + 0.3,
        "length {} vs Reeds-Shepp {rs}",
        p.length
    );
    assert_collision_free(&g, &p);
    assert_turning_limit(&p, params.min_turning_radius);
}

#[test]
fn hybrid_matches_grid_astar_on_test_maps() {
    let params = PlannerParams::default();
    let clearance = RADIUS + params.min_turning_radius;
    for (name, grid) in testmaps::suite(0.1, false)
        .into_iter()
        .chain(testmaps::suite(0.05, false))
    {
        let g = InflatedGrid::from_grid(&grid, RADIUS, false);
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let (mut both, mut neither) = (0, 0);
        for trial in 0..20 {
            let s = free_pose(&g, &mut rng, clearance);
            let e = free_pose(&g, &mut rng, clearance);
            let grid_path = grid_astar(&g, [s[0], s[1]], [e[0], e[1]]);
            let hy = plan(&g, s, e, &params);
            match (&grid_path, &hy) {
                (Some(_), Ok(p)) => {
                    both += 1;
                    assert_collision_free(&g, p);
                    assert_turning_limit(p, params.min_turning_radius);
                    let (_, l2) = grid_path.as_ref().unwrap();
                    assert!(
                        p.length >= 0.9 * l2,
                        "{name}: hybrid {} shorter than grid {l2}",
                        p.length
                    );
                }
                (None, Err(_)) => neither += 1,
                (Some(_), Err(e)) => panic!(
                    "{name} trial {trial}: grid A* found a path {s:?} -> {e:?}... hybrid: {e}"
                ),
                (None, Ok(_)) => {
                    panic!("{name} trial {trial}: hybrid found a path where grid A* did not")
                }
            }
        }
        assert!(
            both >= 6,
            "{name}: only {both} connected pairs ({neither} unconnected)"
        );
    }
}

#[test]
fn bad_inputs_are_clear_errors() {
    let mut b = MapBuilder::new(10.0, 10.0, 0.1);
    b.border(0.2).rect(4.0, 4.0, 6.0, 6.0);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let p = PlannerParams::default();
    assert!(matches!(
        plan(&g, [-1.0, 5.0, 0.0], [8.0, 8.0, 0.0], &p),
        Err(PlanError::StartOutsideMap(..))
    ));
    assert!(matches!(
        plan(&g, [1.0, 1.0, 0.0], [80.0, 8.0, 0.0], &p),
        Err(PlanError::GoalOutsideMap(..))
    ));
    assert!(matches!(
        plan(&g, [1.0, 1.0, 0.0], [5.0, 5.0, 0.0], &p),
        Err(PlanError::GoalInObstacle(..))
    ));
    assert!(matches!(
        plan(&g, [4.1, 5.0, 0.0], [8.0, 8.0, 0.0], &p),
        Err(PlanError::StartInObstacle(..))
    ));
    assert!(matches!(
        plan(&g, [f64::NAN, 5.0, 0.0], [8.0, 8.0, 0.0], &p),
        Err(PlanError::NonFinite(_))
    ));
    let bad = PlannerParams {
        min_turning_radius: 0.0,
        ..p
    };
    assert!(matches!(
        plan(&g, [1.0, 1.0, 0.0], [8.0, 8.0, 0.0], &bad),
        Err(PlanError::InvalidParameter(_))
    ));
}

#[test]
fn unreachable_goal_is_no_path_not_a_hang() {
    let mut b = MapBuilder::new(20.0, 20.0, 0.1);
    b.border(0.2).rect(10.0, 0.0, 10.2, 20.0);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let e = plan(
        &g,
        [2.0, 2.0, 0.0],
        [18.0, 18.0, 0.0],
        &PlannerParams::default(),
    )
    .unwrap_err();
    assert_eq!(e, PlanError::NoPath(NoPathReason::Unreachable));
}

#[test]
fn kinematically_infeasible_is_bounded() {
    // A dead-end corridor 0.9 m wide (0.4 m free for the centre), goal facing
    // back out: without reverse, a car with r = 1 m cannot turn around.
    let mut b = MapBuilder::new(10.0, 4.0, 0.1);
    b.rect(0.0, 0.0, 10.0, 4.0).clear(0.3, 1.5, 9.7, 2.4);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let p = PlannerParams {
        allow_reverse: false,
        min_turning_radius: 1.0,
        max_expansions: 50_000,
        ..Default::default()
    };
    let e = plan(&g, [2.0, 1.95, 0.0], [6.0, 1.95, PI], &p).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::NoPath(
                NoPathReason::SearchExhausted { .. } | NoPathReason::ExpansionLimit { .. }
            )
        ),
        "{e}"
    );
    // With reverse it can back up: no turn needed since heading stays, drive
    // to 6 m facing back = reverse along the corridor.
    let p2 = PlannerParams {
        allow_reverse: true,
        ..p
    };
    let path = plan(&g, [2.0, 1.95, PI], [6.0, 1.95, PI], &p2).unwrap();
    assert_collision_free(&g, &path);
}

#[test]
fn replans_when_path_is_blocked() {
    let mut b = MapBuilder::new(20.0, 10.0, 0.1);
    b.border(0.2);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let mut r = Replanner::new(PlannerParams::default());
    let (s, e) = ([2.0, 5.0, 0.0], [18.0, 5.0, 0.0]);
    assert_eq!(r.update(&g, 0, s, e).unwrap(), ReplanEvent::Initial);
    assert_eq!(r.update(&g, 0, s, e).unwrap(), ReplanEvent::Kept);
    // A change elsewhere keeps the path.
    b.disc([10.0, 1.0], 0.3);
    let g1 = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    assert_eq!(r.update(&g1, 1, s, e).unwrap(), ReplanEvent::Kept);
    // A box on the path forces a new one around it.
    b.rect(9.0, 3.5, 11.0, 6.5);
    let g2 = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    assert!(Replanner::remaining_blocked(
        &g2,
        r.path().unwrap(),
        [s[0], s[1]]
    ));
    assert_eq!(r.update(&g2, 2, s, e).unwrap(), ReplanEvent::Blocked);
    assert_collision_free(&g2, r.path().unwrap());
    assert_eq!(
        r.update(&g2, 2, [2.0, 8.0, 0.0], e).unwrap(),
        ReplanEvent::Deviated
    );
    assert_eq!(
        r.update(&g2, 2, [2.0, 8.0, 0.0], [18.0, 8.0, 0.0]).unwrap(),
        ReplanEvent::NewGoal
    );
}

#[test]
fn benchmark_cases_plan_collision_free() {
    let params = PlannerParams::default();
    for case in testmaps::plan_cases(0.1) {
        let g = InflatedGrid::from_grid(&case.grid, RADIUS, false);
        let p = plan(&g, case.start, case.goal, &params)
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        assert_collision_free(&g, &p);
        assert_turning_limit(&p, params.min_turning_radius);
        let (_, l2) = grid_astar(
            &g,
            [case.start[0], case.start[1]],
            [case.goal[0], case.goal[1]],
        )
        .unwrap();
        assert!(
            p.length >= 0.9 * l2 && p.length <= 1.5 * l2 + 5.0,
            "{}: {} vs grid {l2}",
            case.name,
            p.length
        );
    }
}

#[test]
fn start_at_goal_and_turn_in_place_goal() {
    let mut b = MapBuilder::new(8.0, 8.0, 0.1);
    b.border(0.2);
    let g = InflatedGrid::from_mask(b.info, &b.occ, None, RADIUS);
    let p = plan(
        &g,
        [4.0, 4.0, 0.3],
        [4.0, 4.0, 0.3],
        &PlannerParams::default(),
    )
    .unwrap();
    assert_eq!(p.poses.len(), 1);
    assert_eq!(p.length, 0.0);
    // Same place, opposite heading: a manoeuvre within the turning limit.
    let params = PlannerParams::default();
    let p = plan(&g, [4.0, 4.0, 0.0], [4.0, 4.0, PI], &params).unwrap();
    assert!(p.length > 0.5, "length {}", p.length);
    let last = p.poses.last().unwrap();
    assert!((last[0] - 4.0).abs() < 0.11 && (last[1] - 4.0).abs() < 0.11);
    assert_collision_free(&g, &p);
    assert_turning_limit(&p, params.min_turning_radius);
}

#[test]
fn unknown_cells_block_only_when_asked() {
    use crate::grid::{CellState, GridInfo, LogOddsParams, OccupancyGrid};
    let info = GridInfo::new(80, 40, 0.1, [0.0, 0.0]).unwrap();
    let mut states = vec![CellState::Free; info.len()];
    // An unknown band across the map at x in [3.5, 4.5].
    for j in 0..40 {
        for i in 35..45 {
            states[info.index(i, j)] = CellState::Unknown;
        }
    }
    let grid = OccupancyGrid::from_states(info, LogOddsParams::default(), &states).unwrap();
    let p = PlannerParams::default();
    let open = InflatedGrid::from_grid(&grid, RADIUS, false);
    assert!(plan(&open, [1.0, 2.0, 0.0], [7.0, 2.0, 0.0], &p).is_ok());
    let closed = InflatedGrid::from_grid(&grid, RADIUS, true);
    assert_eq!(
        plan(&closed, [1.0, 2.0, 0.0], [7.0, 2.0, 0.0], &p).unwrap_err(),
        PlanError::NoPath(NoPathReason::Unreachable)
    );
}
