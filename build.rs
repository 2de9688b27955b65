//! Build script of the `sicnav` package: with `SICNAV_MODEL=path/to/model.toml`
//! it generates that model's solver into `OUT_DIR` (see `src/custom_model.rs`).
fn main() {
    println!("cargo:rerun-if-env-changed=SICNAV_MODEL");
}
