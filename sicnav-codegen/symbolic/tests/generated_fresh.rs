//! The checked-in `tests/generated/suite.rs` is what the emitter produces
//! today, byte for byte (and emitting twice gives identical bytes).
//! Kept apart from the test that compiles the file, so a stale file can always
//! be regenerated: `SICNAV_BLESS=1 cargo test -p sicnav-symbolic --test generated_fresh`.
mod common;

use common::suite::suite_file;

const SUITE_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/generated/suite.rs");

#[test]
fn generated_suite_is_fresh() {
    let text = suite_file();
    assert_eq!(
        text,
        suite_file(),
        "emitting twice must give identical bytes"
    );
    if std::env::var_os("SICNAV_BLESS").is_some() {
        std::fs::write(SUITE_PATH, &text).expect("write suite");
        return;
    }
    let on_disk = std::fs::read_to_string(SUITE_PATH).unwrap_or_default();
    assert!(
        on_disk == text,
        "tests/generated/suite.rs is stale: run SICNAV_BLESS=1 cargo test -p sicnav-symbolic --test generated_fresh and commit"
    );
}
