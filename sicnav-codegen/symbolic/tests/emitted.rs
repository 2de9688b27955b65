//! The emitted Rust code, compiled into this test (`tests/generated/suite.rs`,
//! kept fresh by `tests/generated_fresh.rs`), agrees with the interpreter.
mod common;

use common::suite::suite;
use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[allow(dead_code)]
mod generated {
    include!("generated/suite.rs");
}

#[test]
fn emitted_code_matches_interpreter() {
    let s = suite();
    assert_eq!(
        s.len(),
        generated::SUITE.len(),
        "suite size changed: regenerate"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for ((name, f), (gen_name, kernel)) in s.iter().zip(generated::SUITE.iter()) {
        assert_eq!(name, gen_name);
        for _ in 0..20 {
            let x: Vec<f64> = (0..f.n_x()).map(|_| rng.random_range(-1.5..1.5)).collect();
            let p: Vec<f64> = (0..f.n_p()).map(|_| rng.random_range(-1.5..1.5)).collect();
            let want = f.eval_vec(&x, &p);
            let mut got = vec![f64::NAN; f.n_out()];
            kernel(&x, &p, &mut got);
            assert_close(name, &got, &want, 1e-12);
        }
    }
}
