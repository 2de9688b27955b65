//! Arbitrary text into the `sicnav solve` scenario parser; every scenario it
//! accepts goes through one control cycle of the SICNav planner (fallback
//! ladder included), which must answer with a finite command.
//!
//! Run: `cargo +nightly fuzz run scenario_solve` in `sicnav-runtime/`.
#![no_main]
use libfuzzer_sys::fuzz_target;
use sicnav_core::nav::Planner;
use sicnav_runtime::mpc::MpcPlanner;
use sicnav_runtime::scenario::parse_scenario;
use std::cell::RefCell;

thread_local! {
    static PLANNER: RefCell<MpcPlanner> =
        RefCell::new(MpcPlanner::new("sicnav_h2_k8").expect("the model is generated"));
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(obs) = parse_scenario(text) else {
        return;
    };
    PLANNER.with(|p| {
        let cmd = p.borrow_mut().plan(&obs).command;
        assert!(cmd.v.is_finite() && cmd.omega.is_finite(), "{cmd:?}");
    });
});
