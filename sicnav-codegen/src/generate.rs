//! Emits one model's solver module (kernels + tables + descriptor) and the
//! `generated/` crate root.
use crate::kkt::Kkt;
use crate::nlp::Nlp;
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use sicnav_core::config::ModelConfig;
use sicnav_core::problem::fnv1a;
use sicnav_symbolic::{emit_function_with, format_file, EmitOptions, CHUNK_STATEMENTS};

/// Version of the generator (written into every header).
pub const GENERATOR: &str = concat!("sicnav-codegen ", env!("CARGO_PKG_VERSION"));

fn static_u32(name: &str, v: &[u32]) -> TokenStream {
    let id = format_ident!("{}", name);
    let n = v.len();
    let items = v.iter().map(|&x| Literal::u32_unsuffixed(x));
    quote! { pub static #id: [u32; #n] = [#(#items),*]; }
}

fn static_usize_as_u32(name: &str, v: &[usize]) -> TokenStream {
    static_u32(name, &v.iter().map(|&x| x as u32).collect::<Vec<_>>())
}

/// A generated model file.
pub struct Generated {
    /// Module name (= model name).
    pub module: String,
    /// File text.
    pub text: String,
    /// Statistics for the README table.
    pub stats: Stats,
}

/// Size statistics of a generated model.
#[derive(Clone, Debug)]
pub struct Stats {
    /// Decision variables.
    pub n_x: usize,
    /// Constraint rows.
    pub n_g: usize,
    /// Parameters.
    pub n_p: usize,
    /// Jacobian entries.
    pub jac_nnz: usize,
    /// Hessian entries.
    pub hess_nnz: usize,
    /// KKT dimension.
    pub kkt_n: usize,
    /// KKT upper-triangle entries.
    pub kkt_nnz: usize,
    /// Factor entries.
    pub l_nnz: usize,
}

/// Generates the module of one model. `source` names the model file in the
/// header (e.g. `models/sicnav_h2_k8.toml`); `toml_text` is its content.
pub fn generate_model(cfg: &ModelConfig, source: &str, toml_text: &str) -> Generated {
    let nlp = Nlp::build(cfg);
    let kkt = Kkt::analyse(&nlp);
    let hash = fnv1a(toml_text.as_bytes());
    let mut items = TokenStream::new();

    let name = &cfg.name;
    let n_x = nlp.n_x();
    let n_p = nlp.layout.n_p;
    let n_g = nlp.n_g;
    let (jac_nnz, hess_nnz) = (nlp.jac_nnz, nlp.hess_nnz);
    let horizon = cfg.sizes.horizon;
    let dt = Literal::f64_unsuffixed(cfg.sizes.dt);
    let toml_lit = Literal::string(toml_text);
    let hash_lit = Literal::u64_unsuffixed(hash);
    items.extend(quote! {
        use sicnav_core::problem::{BlockInstance, BlockKind, KktPattern, NlpDescriptor};
        /// Model name.
        pub const MODEL: &str = #name;
        /// The model file this module was generated from.
        pub const MODEL_TOML: &str = #toml_lit;
        /// FNV-1a hash of the model file.
        pub const MODEL_HASH: u64 = #hash_lit;
        /// Horizon (steps).
        pub const HORIZON: usize = #horizon;
        /// Step length (s).
        pub const DT: f64 = #dt;
        /// Decision variables.
        pub const N_X: usize = #n_x;
        /// Parameters.
        pub const N_P: usize = #n_p;
        /// Constraint rows.
        pub const N_G: usize = #n_g;
    });

    // kernels and their tables
    let mut kind_descs = Vec::new();
    for k in &nlp.kinds {
        let kn = k.name;
        let up = kn.to_uppercase();
        let f_eval = format!("{kn}_eval");
        let f_grad = format!("{kn}_grad");
        let f_jac = format!("{kn}_jac");
        let f_hess = format!("{kn}_jac_hess");
        // lazy branches: only the active ORCA case is evaluated at run time
        let opts = EmitOptions {
            chunk_statements: CHUNK_STATEMENTS,
            lazy_branches: true,
        };
        items.extend(emit_function_with(&f_eval, &k.eval, opts));
        items.extend(emit_function_with(&f_grad, &k.grad.values, opts));
        items.extend(emit_function_with(&f_jac, &k.jac.values, opts));
        items.extend(emit_function_with(&f_hess, &k.jac_hess, opts));
        items.extend(static_u32(&format!("{up}_GRAD_COLS"), &k.grad.cols()));
        items.extend(static_u32(&format!("{up}_JAC_ROWS"), &k.jac.rows()));
        items.extend(static_u32(&format!("{up}_JAC_COLS"), &k.jac.cols()));
        let hess_rows: Vec<u32> = k.hess_entries.iter().map(|e| e.0).collect();
        let hess_cols: Vec<u32> = k.hess_entries.iter().map(|e| e.1).collect();
        items.extend(static_u32(&format!("{up}_HESS_ROWS"), &hess_rows));
        items.extend(static_u32(&format!("{up}_HESS_COLS"), &hess_cols));
        let kinds_id = format_ident!("{}_ROW_KINDS", up);
        let nk = k.row_kinds.len();
        let kv = k.row_kinds.iter().map(|&x| Literal::u8_unsuffixed(x));
        items.extend(quote! { pub static #kinds_id: [u8; #nk] = [#(#kv),*]; });
        let names_id = format_ident!("{}_ROW_NAMES", up);
        let nv = k.row_names.iter().map(|s| Literal::string(s));
        items.extend(quote! { pub static #names_id: [&str; #nk] = [#(#nv),*]; });
        let (nxl, npl, ngl) = (k.eval.n_x(), k.eval.n_p(), k.n_g());
        let ids: Vec<_> = [&f_eval, &f_grad, &f_jac, &f_hess]
            .iter()
            .map(|s| format_ident!("{}", s))
            .collect();
        let (e, g, j, h) = (&ids[0], &ids[1], &ids[2], &ids[3]);
        let t: Vec<_> = [
            "GRAD_COLS",
            "JAC_ROWS",
            "JAC_COLS",
            "HESS_ROWS",
            "HESS_COLS",
        ]
        .iter()
        .map(|s| format_ident!("{}_{}", up, s))
        .collect();
        let (gc, jr, jc, hr, hc) = (&t[0], &t[1], &t[2], &t[3], &t[4]);
        kind_descs.push(quote! {
            BlockKind {
                name: #kn, n_x: #nxl, n_p: #npl, n_g: #ngl,
                eval: #e, grad: #g, grad_cols: &#gc, jac: #j, jac_rows: &#jr, jac_cols: &#jc,
                jac_hess: #h, hess_rows: &#hr, hess_cols: &#hc,
                row_kinds: &#kinds_id, row_names: &#names_id,
            }
        });
    }
    items.extend(emit_function_with(
        "bounds_eval",
        &nlp.bounds,
        EmitOptions::default(),
    ));
    items.extend(quote! {
        fn bounds(p: &[f64], xl: &mut [f64], xu: &mut [f64]) {
            let mut out = [0.0; 2 * N_X];
            bounds_eval(&[], p, &mut out);
            xl.copy_from_slice(&out[..N_X]);
            xu.copy_from_slice(&out[N_X..]);
        }
    });

    // instances
    let mut inst_descs = Vec::new();
    for (i, inst) in nlp.instances.iter().enumerate() {
        let vm = format!("VAR_MAP_{i}");
        let pm = format!("PAR_MAP_{i}");
        items.extend(static_usize_as_u32(&vm, &inst.var_map));
        items.extend(static_usize_as_u32(&pm, &inst.par_map));
        let (vm, pm) = (format_ident!("{}", vm), format_ident!("{}", pm));
        let (kind, nm) = (inst.kind, &inst.name);
        let (ro, jo, ho) = (inst.row_offset, inst.jac_offset, inst.hess_offset);
        inst_descs.push(quote! {
            BlockInstance { kind: #kind, name: #nm, var_map: &#vm, par_map: &#pm,
                row_offset: #ro, jac_offset: #jo, hess_offset: #ho }
        });
    }

    // KKT structure
    let kkt_n = kkt.n;
    for (nm, v) in [
        ("KKT_PERM", &kkt.perm),
        ("KKT_AP", &kkt.ap),
        ("KKT_AI", &kkt.ai),
        ("KKT_ETREE", &kkt.etree),
        ("KKT_LNZ", &kkt.lnz),
        ("KKT_HESS_POS", &kkt.hess_pos),
        ("KKT_JAC_POS", &kkt.jac_pos),
        ("KKT_DIAG_POS", &kkt.diag_pos),
    ] {
        items.extend(static_u32(nm, v));
    }
    items.extend(quote! {
        /// The model's NLP descriptor (see `sicnav_core::problem`).
        pub static NLP: NlpDescriptor = NlpDescriptor {
            model: MODEL, model_toml: MODEL_TOML, model_hash: MODEL_HASH,
            n_x: N_X, n_p: N_P, n_g: N_G, jac_nnz: #jac_nnz, hess_nnz: #hess_nnz,
            kinds: &[#(#kind_descs),*],
            instances: &[#(#inst_descs),*],
            bounds,
            kkt: KktPattern {
                n: #kkt_n, perm: &KKT_PERM, ap: &KKT_AP, ai: &KKT_AI, etree: &KKT_ETREE, lnz: &KKT_LNZ,
                hess_pos: &KKT_HESS_POS, jac_pos: &KKT_JAC_POS, diag_pos: &KKT_DIAG_POS,
            },
        };
    });
    let header = format!(
        "@generated by {GENERATOR} from {source} (fnv1a {hash:016x}).\n\
         Do not edit: change the model or the generator and run\n\
         `cargo run -p sicnav-codegen -- generate`. Contract: GENERATED.md.\n"
    );
    let mut text = format_file(&header, items);
    text.insert_str(
        text.find("use sicnav_core").unwrap_or(0),
        "#![allow(clippy::all, unused_parens, unused_variables, non_snake_case)]\n",
    );
    Generated {
        module: name.clone(),
        text,
        stats: Stats {
            n_x,
            n_g,
            n_p,
            jac_nnz,
            hess_nnz,
            kkt_n,
            kkt_nnz: kkt.nnz(),
            l_nnz: kkt.l_nnz(),
        },
    }
}

/// The `generated/src/lib.rs` listing the models.
pub fn generate_lib(modules: &[String]) -> String {
    let mods = modules.iter().map(|m| format_ident!("{}", m));
    let mods2 = mods.clone();
    let items = quote! {
        //! Generated solvers of sicnav, one module per `models/*.toml`.
        //! Do not edit: run `cargo run -p sicnav-codegen -- generate`.
        #(#[rustfmt::skip] pub mod #mods;)*
        use sicnav_core::problem::NlpDescriptor;
        /// Every generated model.
        pub static MODELS: &[&NlpDescriptor] = &[#(&#mods2::NLP),*];
        /// The model called `name`.
        pub fn find(name: &str) -> Option<&'static NlpDescriptor> {
            MODELS.iter().copied().find(|m| m.model == name)
        }
    };
    format_file(&format!("@generated by {GENERATOR}. Do not edit."), items)
}
