//! IPOPT (with MUMPS) as the reference solver on exactly the same NLP: the
//! same generated kernels evaluate objective, constraints, Jacobian and
//! Lagrangian Hessian; IPOPT does the optimisation. Feature `ipopt`
//! (Debian's `coinor-libipopt-dev`).
use crate::mpc::{Mpc, MpcResult};
use crate::solver::eval::Evaluator;
use crate::solver::{Info, Status};
use ipopt::{BasicProblem, ConstrainedProblem, Index, Ipopt, Number, SolveStatus};
use sicnav_core::nav::Observation;
use sicnav_core::problem::{NlpDescriptor, EQ};
use std::cell::RefCell;
use std::time::Instant;

struct Problem {
    ev: RefCell<Evaluator>,
    nlp: &'static NlpDescriptor,
    p: Vec<f64>,
    x0: Vec<f64>,
    kinds: Vec<u8>,
    jac_rc: Vec<(Index, Index)>,
    hess_rc: Vec<(Index, Index)>,
    iters: usize,
}

fn count_iterations(p: &mut Problem, d: ipopt::IntermediateCallbackData) -> bool {
    p.iters = d.iter_count.max(0) as usize;
    true
}

impl BasicProblem for Problem {
    fn num_variables(&self) -> usize {
        self.nlp.n_x
    }
    fn bounds(&self, x_l: &mut [Number], x_u: &mut [Number]) -> bool {
        (self.nlp.bounds)(&self.p, x_l, x_u);
        true
    }
    fn initial_point(&self, x: &mut [Number]) -> bool {
        x.copy_from_slice(&self.x0);
        true
    }
    fn objective(&self, x: &[Number], _new_x: bool, obj: &mut Number) -> bool {
        let mut g = vec![0.0; self.nlp.n_g];
        *obj = self.ev.borrow_mut().eval_fg(x, &self.p, &mut g);
        obj.is_finite()
    }
    fn objective_grad(&self, x: &[Number], _new_x: bool, grad_f: &mut [Number]) -> bool {
        self.ev.borrow_mut().eval_grad(x, &self.p, grad_f);
        true
    }
}

impl ConstrainedProblem for Problem {
    fn num_constraints(&self) -> usize {
        self.nlp.n_g
    }
    fn num_constraint_jacobian_non_zeros(&self) -> usize {
        self.nlp.jac_nnz
    }
    fn constraint(&self, x: &[Number], _new_x: bool, g: &mut [Number]) -> bool {
        self.ev.borrow_mut().eval_fg(x, &self.p, g);
        g.iter().all(|v| v.is_finite())
    }
    fn constraint_bounds(&self, g_l: &mut [Number], g_u: &mut [Number]) -> bool {
        for (r, &k) in self.kinds.iter().enumerate() {
            g_l[r] = 0.0;
            g_u[r] = if k == EQ { 0.0 } else { 2e19 };
        }
        true
    }
    fn constraint_jacobian_indices(&self, rows: &mut [Index], cols: &mut [Index]) -> bool {
        for (q, &(r, c)) in self.jac_rc.iter().enumerate() {
            rows[q] = r;
            cols[q] = c;
        }
        true
    }
    fn constraint_jacobian_values(&self, x: &[Number], _new_x: bool, vals: &mut [Number]) -> bool {
        self.ev.borrow_mut().eval_jac(x, &self.p, vals);
        true
    }
    fn num_hessian_non_zeros(&self) -> usize {
        self.nlp.hess_nnz
    }
    fn hessian_indices(&self, rows: &mut [Index], cols: &mut [Index]) -> bool {
        for (q, &(r, c)) in self.hess_rc.iter().enumerate() {
            rows[q] = r;
            cols[q] = c;
        }
        true
    }
    fn hessian_values(
        &self,
        x: &[Number],
        _new_x: bool,
        obj_factor: Number,
        lambda: &[Number],
        vals: &mut [Number],
    ) -> bool {
        self.ev
            .borrow_mut()
            .eval_hess(x, &self.p, obj_factor, lambda, vals);
        true
    }
}

/// Solves the MPC's NLP for `obs` with IPOPT from the same cold-start guess,
/// with the lower-level relaxation fixed at its final value.
pub fn solve_with_ipopt(mpc: &mut Mpc, obs: &Observation) -> MpcResult {
    let t0 = Instant::now();
    // the reference solves the NLP itself (ORCA cases and active sets
    // following the iterate), not a frozen piece of it
    let rounds = mpc.config().solver.case_rounds;
    mpc.config_mut().solver.case_rounds = 0;
    let prep = mpc.prepare(obs, false);
    mpc.config_mut().solver.case_rounds = rounds;
    let nlp = mpc.nlp();
    let tau = mpc.layout().common.tau_relax;
    let tau_final = mpc.config().solver.tau_final;
    let (p, x, _y) = mpc.iterate_mut();
    p[tau] = tau_final;
    let ev = Evaluator::new(nlp);
    let kinds = ev.row_kinds();
    let mut jac_rc = Vec::with_capacity(nlp.jac_nnz);
    let mut hess_rc = Vec::with_capacity(nlp.hess_nnz);
    for inst in nlp.instances {
        let k = &nlp.kinds[inst.kind];
        for (&r, &c) in k.jac_rows.iter().zip(k.jac_cols) {
            jac_rc.push((
                (inst.row_offset + r as usize) as Index,
                inst.var_map[c as usize] as Index,
            ));
        }
        for (&r, &c) in k.hess_rows.iter().zip(k.hess_cols) {
            let (a, b) = (inst.var_map[r as usize], inst.var_map[c as usize]);
            hess_rc.push((a.max(b) as Index, a.min(b) as Index));
        }
    }
    let problem = Problem {
        ev: RefCell::new(ev),
        nlp,
        p: p.to_vec(),
        x0: x.to_vec(),
        kinds,
        jac_rc,
        hess_rc,
        iters: 0,
    };
    let mut status = Status::NumericalFailure;
    let mut info = Info::default();
    if let Ok(mut solver) = Ipopt::new(problem) {
        {
            solver.set_option("print_level", 0);
            solver.set_option("sb", "yes");
            solver.set_option("tol", 1e-8);
            solver.set_option("max_iter", 3000);
            solver.set_option("max_cpu_time", 10.0);
            solver.set_intermediate_callback(Some(count_iterations));
            let res = solver.solve();
            status = match res.status {
                SolveStatus::SolveSucceeded | SolveStatus::SolvedToAcceptableLevel => {
                    Status::Converged
                }
                SolveStatus::MaximumIterationsExceeded => Status::MaxIterations,
                SolveStatus::MaximumCpuTimeExceeded => Status::Deadline,
                _ => Status::NumericalFailure,
            };
            x.copy_from_slice(res.solver_data.solution.primal_variables);
            // IPOPT reports the objective of its last iterate in the problem
            // with relaxed bounds (`bound_relax_factor`: the clearance slacks
            // a little below 0, each lowering the L1 penalty); the solution
            // it returns is moved back into the bounds, so its objective is
            // evaluated here
            let mut g_buf = vec![0.0; nlp.n_g];
            info.objective = res.solver_data.problem.ev.borrow_mut().eval_fg(
                x,
                &res.solver_data.problem.p,
                &mut g_buf,
            );
            let g = res.constraint_values;
            let mut prim = 0.0f64;
            for (r, &k) in res.solver_data.problem.kinds.iter().enumerate() {
                let c = if k == EQ {
                    g[r].abs()
                } else {
                    (-g[r]).max(0.0)
                };
                if c > prim {
                    prim = c;
                    info.worst_row = r;
                }
            }
            info.primal = prim;
            info.iterations = res.solver_data.problem.iters;
        }
    }
    info.time_total = t0.elapsed();
    info.mu = tau_final;
    mpc.finish(obs, prep, status, info)
}
