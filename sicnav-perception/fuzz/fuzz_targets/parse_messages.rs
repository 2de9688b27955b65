//! Arbitrary bytes into the message parsers and the organised-cloud parser.
#![no_main]
use libfuzzer_sys::fuzz_target;
use sicnav_perception::detection::{extract_centroid, ExtractionConfig, OrganizedCloud};
use sicnav_perception::messages::{parse_detection_frame, parse_mask_frame};

fuzz_target!(|data: &[u8]| {
    let _ = parse_detection_frame(data);
    if let Ok(f) = parse_mask_frame(data) {
        // Run every mask against a small synthetic cloud.
        let pts = vec![[1.0f32, 0.5, 0.2]; 16 * 8];
        if let Ok(cloud) = OrganizedCloud::new(16, 8, pts) {
            for d in &f.detections {
                let _ = extract_centroid(&d.mask, d.confidence, &cloud, &ExtractionConfig::default());
            }
        }
    }
    if data.len() >= 2 {
        let _ = OrganizedCloud::from_xyz_le_bytes(data[0] as usize, data[1] as usize, &data[2..]);
    }
});
