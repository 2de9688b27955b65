use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::scenario::parse_scenario;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[2]).unwrap();
    let obs = parse_scenario(&text).unwrap();
    let mut mpc = Mpc::new(&args[1]).unwrap();
    for k in 0..1 {
        let r = mpc.solve(&obs, k > 0);
        println!("{:?} it {} obj {:.6} prim {:.2e} dual {:.2e} compl {:.2e} llcompl {:.2e} mu {:.1e} soft {:.2e} clr {:.3} t {:?} (eval {:?} fact {:?}) regs {} worst {}",
          r.status, r.info.iterations, r.info.objective, r.info.primal, r.info.dual, r.info.complementarity, r.complementarity, r.info.mu, r.soft_violation, r.clearance_violation, r.info.time_total, r.info.time_eval, r.info.time_factor, r.info.regularisations, r.info.worst_row);
        println!(
            "  u0 {:?} worst row: {}",
            r.robot_inputs[0],
            mpc.row_name(r.info.worst_row)
        );
    }
}
