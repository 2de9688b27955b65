//! End to end: synthetic lidar masks (JSON) -> range-percentile centroids ->
//! world frame -> tracker -> `HumanObs` for the planner.
use sicnav_core::nav::HumanObs;
use sicnav_perception::detection::{extract_centroid, ExtractionConfig};
use sicnav_perception::messages::{
    parse_mask_frame, Detection2D, DetectionFrame, MaskDetection, MaskFrame,
};
use sicnav_perception::synthetic::lidar::{person_scene_at, SceneConfig};
use sicnav_perception::{Tracker, TrackerConfig};

#[test]
fn masks_to_tracks_follow_a_walking_person() {
    let sensor: [f64; 3] = [1.0, -2.0, 0.3]; // world pose of the lidar (x, y, theta)
    let (c, s) = (sensor[2].cos(), sensor[2].sin());
    let truth = |t: f64| [4.0 + 0.8 * t, -1.0 + 0.3 * t];
    let cfg = SceneConfig::default();
    let mut tracker = Tracker::new(TrackerConfig {
        meas_sigma: 0.08,
        ..Default::default()
    })
    .unwrap();
    let n = 40u64;
    for k in 0..n {
        let t = k as f64 * 0.1;
        let p = truth(t);
        let d = [p[0] - sensor[0], p[1] - sensor[1]];
        let local = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
        let scene = person_scene_at(&cfg, local, 11 + k);
        // Alternate the two mask shapes of the message.
        let mask = if k % 2 == 0 {
            scene.mask
        } else {
            scene.box_polygon
        };
        let msg = MaskFrame {
            stamp: t,
            width: cfg.width,
            height: cfg.height,
            detections: vec![MaskDetection {
                mask,
                confidence: 0.9,
                class_id: Some(0),
            }],
        };
        let bytes = serde_json::to_vec(&msg).unwrap();
        let parsed = parse_mask_frame(&bytes).unwrap();
        let detections: Vec<Detection2D> = parsed
            .detections
            .iter()
            .map(|d| {
                let det = extract_centroid(
                    &d.mask,
                    d.confidence,
                    &scene.cloud,
                    &ExtractionConfig::default(),
                )
                .expect("a visible person");
                Detection2D {
                    position: det.to_world_2d(sensor),
                    confidence: det.confidence,
                    sigma: None,
                }
            })
            .collect();
        tracker
            .process(&DetectionFrame {
                stamp: t,
                detections,
            })
            .unwrap();
    }
    let t_plan = (n - 1) as f64 * 0.1 + 0.15; // the planner runs 0.15 s after the last scan
    let humans: Vec<HumanObs> = tracker.human_obs_at(t_plan);
    assert_eq!(humans.len(), 1, "{humans:?}");
    let h = humans[0];
    let p = truth(t_plan);
    let err = (h.position[0] - p[0]).hypot(h.position[1] - p[1]);
    let verr = (h.velocity[0] - 0.8).hypot(h.velocity[1] - 0.3);
    // The centroid is the visible surface, about 0.17 m in front of the body axis.
    eprintln!("position error {err:.3} m, velocity error {verr:.3} m/s");
    assert!(err < 0.3, "position error {err}: {h:?} vs {p:?}");
    assert!(verr < 0.15, "velocity error {verr}: {h:?}");
    assert_eq!(h.radius, 0.3);
}
