//! Snapshot of the emitted code of a tiny NLP, so that any change to the
//! emitter shows up as a reviewable diff (`tests/snapshots/`).
use sicnav_core::Real;
use sicnav_symbolic::{
    emit_const_f64, emit_const_u32, emit_const_usize, emit_function, format_file, Expr, Function,
};

fn tiny() -> Function {
    Function::trace("tiny", 2, 1, |x, p| {
        let c = Expr::cst;
        let objective = (x[0] - c(1.0)).sq() + p[0] * x[1].sq();
        let ring = x[0] * x[1] - c(0.5);
        let clamp = x[1].max(c(-1.0)).min(c(1.0));
        let split = Expr::if_else(x[0].lt(x[1]), x[0].sin(), (x[1] / c(3.0)).exp());
        vec![objective, ring, clamp, split + x[0].abs().sqrt()]
    })
}

#[test]
fn emitted_tiny_nlp() {
    let f = tiny();
    let jac = f.jacobian(1..4);
    let hess = f.hessian_lagrangian(Some(0), 1..4);
    let mut items = proc_macro2::TokenStream::new();
    items.extend(emit_const_usize("DIMS", &[f.n_x(), f.n_p(), f.n_out()]));
    items.extend(emit_const_u32("JAC_ROWS", &jac.rows()));
    items.extend(emit_const_u32("JAC_COLS", &jac.cols()));
    items.extend(emit_const_u32("HESS_ROWS", &hess.rows()));
    items.extend(emit_const_u32("HESS_COLS", &hess.cols()));
    items.extend(emit_const_f64(
        "SAMPLE",
        &[0.1, -2.5, 1e-300, 6.02e23, -0.0],
    ));
    items.extend(emit_function("eval", &f));
    items.extend(emit_function("jac_g", &jac.values));
    items.extend(emit_function("hess_l", &hess.values));
    let text = format_file(
        "Tiny NLP emitted by sicnav-symbolic (snapshot test).\nDo not edit.",
        items,
    );
    insta::assert_snapshot!(text);
}
