use sicnav_runtime::mpc::Mpc;
use sicnav_runtime::scenario::parse_scenario;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[2]).unwrap();
    let obs = parse_scenario(&text).unwrap();
    let mut mpc = Mpc::new(&args[1]).unwrap();
    let _ = mpc.solve(&obs, false);
    let nlp = mpc.nlp();
    let x = mpc.primal().to_vec();
    let p = mpc.params().to_vec();
    let mut worst = (0.0f64, String::new());
    for inst in nlp.instances {
        let k = &nlp.kinds[inst.kind];
        let xl: Vec<f64> = inst.var_map.iter().map(|&i| x[i as usize]).collect();
        let pl: Vec<f64> = inst.par_map.iter().map(|&i| p[i as usize]).collect();
        let mut jac = vec![0.0; k.jac_rows.len()];
        (k.jac)(&xl, &pl, &mut jac);
        let mut dense = vec![vec![0.0; k.n_x]; k.n_g];
        for (q, (&r, &c)) in k.jac_rows.iter().zip(k.jac_cols).enumerate() {
            dense[r as usize][c as usize] = jac[q];
        }
        for c in 0..k.n_x {
            let h = 1e-6 * (1.0 + xl[c].abs());
            let mut a = xl.clone();
            a[c] += h;
            let mut b = xl.clone();
            b[c] -= h;
            let mut oa = vec![0.0; 1 + k.n_g];
            let mut ob = vec![0.0; 1 + k.n_g];
            (k.eval)(&a, &pl, &mut oa);
            (k.eval)(&b, &pl, &mut ob);
            for r in 0..k.n_g {
                let fd = (oa[1 + r] - ob[1 + r]) / (2.0 * h);
                let e = (fd - dense[r][c]).abs() / (1.0 + fd.abs());
                if e > worst.0 {
                    worst = (
                        e,
                        format!(
                            "{} row {} ({}) col {} fd {} ad {}",
                            inst.name, r, k.row_names[r], c, fd, dense[r][c]
                        ),
                    );
                }
            }
        }
    }
    println!("worst jac rel err {:.3e}: {}", worst.0, worst.1);
}
