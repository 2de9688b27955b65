//! A stream of arbitrary JSON-ish frames into the tracker: never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;
use sicnav_perception::{Tracker, TrackerConfig};

fuzz_target!(|data: &[u8]| {
    let Ok(mut tr) = Tracker::new(TrackerConfig::default()) else {
        return;
    };
    for chunk in data.split(|b| *b == b'\n') {
        let _ = tr.process_json(chunk);
        let _ = tr.tracks_at(tr.time().unwrap_or(0.0) + 0.1);
    }
});
