//! Build script of the `sicnav` package.
//!
//! `SICNAV_MODEL=path/to/model.toml cargo build` generates that model's solver
//! into `OUT_DIR/custom_model.rs` (the same generator as
//! `cargo run -p sicnav-codegen -- generate`) and the package exposes it as
//! `sicnav::custom_model`, selectable by its name with `--model`. Without the
//! variable, only the checked-in models of `generated/` exist.
use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-env-changed=SICNAV_MODEL");
    println!("cargo:rustc-check-cfg=cfg(sicnav_custom_model)");
    let Some(path) = std::env::var_os("SICNAV_MODEL") else {
        return;
    };
    let path = PathBuf::from(path);
    println!("cargo:rerun-if-changed={}", path.display());
    let cfg = match sicnav_core::config::ModelConfig::from_file(&path) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("SICNAV_MODEL: {e}");
            std::process::exit(1);
        }
    };
    let text = std::fs::read_to_string(&path).expect("readable: it was just parsed");
    let g = sicnav_codegen::generate::generate_model(&cfg, &path.display().to_string(), &text);
    // an included file cannot carry inner attributes: the module declaration has them
    let body: String = g
        .text
        .lines()
        .filter(|l| !l.starts_with("#!["))
        .map(|l| format!("{l}\n"))
        .collect();
    let out =
        Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("custom_model.rs");
    std::fs::write(&out, body).expect("OUT_DIR is writable");
    println!("cargo:rustc-cfg=sicnav_custom_model");
}
