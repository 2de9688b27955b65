use sicnav_core::Real;
use sicnav_symbolic::*;
fn main() {
    let f = Function::trace("f", 3, 1, |x, p| {
        let a = x[0] * x[1] + x[0].sin();
        let c = x[0].lt(x[1]);
        let b = Expr::if_else(c, x[0].powi(2) * p[0], x[1].max(x[2]));
        vec![
            a + b,
            a * b.sqrt(),
            (x[2] - x[0]).abs() / (x[1] + Expr::cst(-2.5)),
            Expr::cst(0.1),
        ]
    });
    let j = f.jacobian(0..4);
    let h = f.hessian_lagrangian(Some(0), 1..4);
    let items: proc_macro2::TokenStream = [
        emit_function("f", &f),
        emit_function("f_jac", &j.values),
        emit_function("f_hess", &h.values),
        emit_const_u32("JAC_ROWS", &j.rows()),
    ]
    .into_iter()
    .collect();
    println!("{}", format_file("generated\ndo not edit", items));
    println!("{:?}\n{:?}", j.entries, h.entries);
    println!("{:?}", f.eval_vec(&[0.3, 0.7, -0.2], &[2.0]));
}
