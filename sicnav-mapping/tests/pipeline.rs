//! End-to-end mapping pipeline on a synthetic building: simulated laser
//! scans -> global grid and rolling local window (tracked human filtered) ->
//! segments for the MPC -> global hybrid A* with replanning when an unknown
//! obstacle blocks the path.
use sicnav_mapping::planner::{PlannerParams, ReplanEvent, Replanner};
use sicnav_mapping::segments::{extract, select_segments, SegmentParams};
use sicnav_mapping::testmaps::{self, MapBuilder};
use sicnav_mapping::{CellState, InflatedGrid, LogOddsParams, OccupancyGrid, RollingWindow};

/// Ray-marches `n` beams on the true occupancy (and a disc human) from `pose`.
fn scan(truth: &MapBuilder, pose: [f64; 2], human: [f64; 2], max_range: f64) -> Vec<[f64; 2]> {
    let res = truth.info.resolution;
    (0..360)
        .filter_map(|k| {
            let a = (k as f64).to_radians();
            let (c, s) = (a.cos(), a.sin());
            let mut t = 0.0;
            while t < max_range {
                t += res / 2.0;
                let p = [pose[0] + t * c, pose[1] + t * s];
                if (p[0] - human[0]).hypot(p[1] - human[1]) <= 0.25 {
                    return Some(p);
                }
                match truth.info.cell_in(p) {
                    Some((i, j)) if truth.occ[truth.info.index(i, j)] => return Some(p),
                    Some(_) => {}
                    None => return None,
                }
            }
            None
        })
        .collect()
}

#[test]
fn scans_window_segments_and_replanning() {
    let res = 0.05;
    // Known map: 2 x 2 rooms. Truth: the same plus a box that nobody mapped.
    let known = testmaps::rooms_with_doors(2, 2, 6.0, 1.2, res, 3);
    let mut truth = MapBuilder::new(
        known.info().width as f64 * res,
        known.info().height as f64 * res,
        res,
    );
    truth.occ = known.occupied_mask();
    let mut global = known.clone();
    let (start, goal) = ([2.0, 2.0, 0.0], [9.0, 9.0, 1.57]);
    let radius = 0.25;
    let mut replanner = Replanner::new(PlannerParams::default());
    let g0 = InflatedGrid::from_grid(&global, radius, false);
    assert_eq!(
        replanner
            .update(&g0, global.version(), start, goal)
            .unwrap(),
        ReplanEvent::Initial
    );
    // Drop the box on the first path, 40 % of the way.
    let first = replanner.path().unwrap().clone();
    let mid = first.poses[first.poses.len() * 2 / 5];
    truth.rect(mid[0] - 0.4, mid[1] - 0.4, mid[0] + 0.4, mid[1] + 0.4);
    let truth_grid = truth.build();
    let truth_inflated = InflatedGrid::from_grid(&truth_grid, radius, false);

    let mut window =
        RollingWindow::new(10.0, res, [start[0], start[1]], LogOddsParams::default()).unwrap();
    let mut blocked_seen = false;
    let mut pose = start;
    let mut human = [start[0] + 1.5, start[1] + 0.5];
    for step in 0..400 {
        let path = replanner.path().unwrap().clone();
        // Advance 3 poses along the current path (0.3 m).
        let k = path
            .poses
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let da = (a.1[0] - pose[0]).hypot(a.1[1] - pose[1]);
                let db = (b.1[0] - pose[0]).hypot(b.1[1] - pose[1]);
                da.total_cmp(&db)
            })
            .unwrap()
            .0;
        pose = path.poses[(k + 3).min(path.poses.len() - 1)];
        // The robot drives only through free space of the true map.
        assert!(
            truth_inflated.is_free([pose[0], pose[1]]),
            "step {step}: robot at {pose:?} in an obstacle"
        );
        // A tracked person walks beside the robot.
        human = [human[0] + 0.02, human[1] + 0.02];
        let pts = scan(&truth, [pose[0], pose[1]], human, 8.0);
        global.integrate_scan([pose[0], pose[1]], &pts, &[human]);
        window.recenter([pose[0], pose[1]]);
        window
            .grid_mut()
            .integrate_scan([pose[0], pose[1]], &pts, &[human]);
        // The person never appears in the local window.
        let w = window.grid();
        if let Some((i, j)) = w.info().cell_in(human) {
            assert_ne!(
                w.state(i, j),
                CellState::Occupied,
                "step {step}: tracked human in the window"
            );
        }
        // Segments for the MPC: n_seg nearest to the corridor ahead.
        let obs = extract(w.info(), &w.occupied_mask(), &SegmentParams::default()).unwrap();
        let corridor: Vec<[f64; 2]> = path.poses[k..(k + 30).min(path.poses.len())]
            .iter()
            .map(|q| [q[0], q[1]])
            .collect();
        let sel = select_segments(&obs.segments(), &corridor, 8, 5.0);
        assert_eq!(sel.segments.len(), 8);
        assert!(sel.distances.iter().all(|&d| d <= 5.0));
        // Global replanning.
        let inflated = InflatedGrid::from_grid(&global, radius, false);
        match replanner.update(&inflated, global.version(), pose, goal) {
            Ok(ReplanEvent::Blocked) => blocked_seen = true,
            Ok(_) => {}
            Err(e) => panic!("step {step}: {e}"),
        }
        if (pose[0] - goal[0]).hypot(pose[1] - goal[1]) < 0.05 {
            break;
        }
    }
    assert!(blocked_seen, "the unknown box never blocked the path");
    assert!(
        (pose[0] - goal[0]).hypot(pose[1] - goal[1]) < 0.05,
        "goal not reached: {pose:?}"
    );
    let _: &OccupancyGrid = &global;
}
