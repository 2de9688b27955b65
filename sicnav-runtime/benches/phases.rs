//! Criterion benchmarks of the phases of one interior-point iteration, at a
//! converged iterate of a seeded situation: `phases/<model>/<phase>` for the
//! generated evaluations (`fg`, `grad`, `jac`, `hess`), `J^T y`, and the KKT
//! factorisation and solve (a quasi-definite matrix with the model's fixed
//! pattern: the Hessian and Jacobian values of the iterate, +1 on the primal
//! diagonal, -1e-2 on the dual one).
use criterion::{criterion_group, criterion_main, Criterion};
use sicnav_core::ldl::LdlNumeric;
use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::situations::situation;
use sicnav_runtime::solver::eval::Evaluator;
use std::hint::black_box;

fn phases(c: &mut Criterion) {
    let mut g = c.benchmark_group("phases");
    for model in ["cvmm_k8", "sicnav_h2_k8", "sicnav_h6_k8"] {
        let nlp = sicnav_generated::find(model).expect("model");
        let mut mpc = Mpc::new(model).expect("model");
        let _ = mpc.solve(&situation(1, 0), false);
        let (p, x, y) = mpc.iterate_mut();
        let (p, x, y) = (p.to_vec(), x.to_vec(), y.to_vec());
        let mut ev = Evaluator::new(nlp);
        ev.load_params(&p);
        let mut gv = vec![0.0; nlp.n_g];
        let mut grad = vec![0.0; nlp.n_x];
        let mut jac = vec![0.0; nlp.jac_nnz];
        let mut hess = vec![0.0; nlp.hess_nnz];
        g.bench_function(format!("{model}/fg"), |b| {
            b.iter(|| black_box(ev.eval_fg_loaded(&x, &mut gv)))
        });
        g.bench_function(format!("{model}/grad"), |b| {
            b.iter(|| ev.eval_grad_loaded(&x, black_box(&mut grad)))
        });
        g.bench_function(format!("{model}/jac"), |b| {
            b.iter(|| ev.eval_jac_loaded(&x, black_box(&mut jac)))
        });
        g.bench_function(format!("{model}/hess"), |b| {
            b.iter(|| ev.eval_hess_loaded(&x, 1.0, &y, black_box(&mut hess)))
        });
        g.bench_function(format!("{model}/jac_t_y"), |b| {
            b.iter(|| ev.jac_t_mul_add(&jac, &y, black_box(&mut grad)))
        });
        let k = &nlp.kkt;
        let mut ax = vec![0.0; k.ap[k.n] as usize];
        for (q, &pos) in k.hess_pos.iter().enumerate() {
            ax[pos as usize] += hess[q];
        }
        for (q, &pos) in k.jac_pos.iter().enumerate() {
            ax[pos as usize] += jac[q];
        }
        for i in 0..nlp.n_x {
            ax[k.diag_pos[i] as usize] += 1.0;
        }
        for r in 0..nlp.n_g {
            ax[k.diag_pos[nlp.n_x + r] as usize] -= 1e-2;
        }
        let mut ldl = LdlNumeric::new(k.etree, k.lnz, k.ap, k.ai);
        g.bench_function(format!("{model}/factor"), |b| {
            b.iter(|| black_box(ldl.factor(k.ap, k.ai, &ax).expect("quasi-definite")))
        });
        let rhs: Vec<f64> = (0..k.n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut sol = rhs.clone();
        g.bench_function(format!("{model}/ldl_solve"), |b| {
            b.iter(|| {
                sol.copy_from_slice(&rhs);
                ldl.solve(black_box(&mut sol));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, phases);
criterion_main!(benches);
