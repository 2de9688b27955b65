//! Rust emitter: straight-line, CSE'd functions over slices.
use crate::function::Function;
use crate::graph::{BinOp, Node, UnOp};
use proc_macro2::TokenStream;
use std::fmt::Write;
use std::str::FromStr;

/// Largest number of operations written inline into one expression.
pub const INLINE_SIZE: u32 = 6;

const P_ADD: u8 = 1;
const P_MUL: u8 = 2;
const P_NEG: u8 = 3;
const P_ATOM: u8 = 4;

/// An `f64` literal that reads back to exactly `v`, with its precedence.
fn literal(v: f64) -> (String, u8) {
    if v.is_nan() {
        ("f64::NAN".into(), P_ATOM)
    } else if v.is_infinite() {
        if v > 0.0 {
            ("f64::INFINITY".into(), P_ATOM)
        } else {
            ("f64::NEG_INFINITY".into(), P_ATOM)
        }
    } else if v.is_sign_negative() {
        (format!("-{:?}", -v), P_NEG)
    } else {
        (format!("{v:?}"), P_ATOM)
    }
}

/// `v` as a Rust `f64` literal expression (round-trip exact).
pub fn f64_literal(v: f64) -> String {
    literal(v).0
}

fn wrap(e: &(String, u8), need: u8) -> String {
    if e.1 < need {
        format!("({})", e.0)
    } else {
        e.0.clone()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Use {
    /// Not referenced by any node.
    None,
    /// Exactly one reference, by an arithmetic node (may be inlined).
    Arith,
    /// Exactly one reference, as the condition of an `if_else`.
    Cond,
    /// Anything else.
    Other,
}

/// One emitted statement: its text, the temporary it defines, the temporaries
/// it reads.
struct Stmt {
    text: String,
    def: Option<u32>,
    /// Right-hand side of a `let` (lazy branches use it as a block's tail).
    rhs: Option<String>,
    uses: Vec<u32>,
}

/// Lazy-branch placement: the innermost block (0 = the function body; each
/// `if_else` has a then- and an else-block) that contains every use of each
/// node.
struct Placement {
    /// Block of each node's statement.
    place: Vec<usize>,
    /// Then-block of each `if_else` node (`usize::MAX` otherwise).
    then_b: Vec<usize>,
    /// Else-block of each `if_else` node (`usize::MAX` otherwise).
    else_b: Vec<usize>,
    /// Number of blocks.
    n_blocks: usize,
}

fn placement(f: &Function) -> Placement {
    let n = f.nodes.len();
    let mut users: Vec<Vec<(u32, u8)>> = vec![Vec::new(); n];
    for (u, node) in f.nodes.iter().enumerate() {
        for (pos, c) in node.children().enumerate() {
            users[c as usize].push((u as u32, pos as u8));
        }
    }
    let mut is_out = vec![false; n];
    for &o in &f.outputs {
        is_out[o as usize] = true;
    }
    // Blocks: (parent, depth).
    let mut blocks: Vec<(usize, usize)> = vec![(0, 0)];
    let mut place = vec![0usize; n];
    let mut then_b = vec![usize::MAX; n];
    let mut else_b = vec![usize::MAX; n];
    let lca = |blocks: &[(usize, usize)], mut a: usize, mut b: usize| {
        while a != b {
            if blocks[a].1 >= blocks[b].1 {
                a = blocks[a].0;
            } else {
                b = blocks[b].0;
            }
        }
        a
    };
    for v in (0..n).rev() {
        let mut pl: Option<usize> = if is_out[v] { Some(0) } else { None };
        for &(u, pos) in &users[v] {
            let u = u as usize;
            let ub = match (f.nodes[u], pos) {
                (Node::IfElse(..), 1) => then_b[u],
                (Node::IfElse(..), 2) => else_b[u],
                _ => place[u],
            };
            pl = Some(match pl {
                None => ub,
                Some(b) => lca(&blocks, b, ub),
            });
        }
        place[v] = pl.unwrap_or(0);
        if matches!(f.nodes[v], Node::IfElse(..)) {
            let d = blocks[place[v]].1 + 1;
            then_b[v] = blocks.len();
            blocks.push((place[v], d));
            else_b[v] = blocks.len();
            blocks.push((place[v], d));
        }
    }
    Placement {
        place,
        then_b,
        else_b,
        n_blocks: blocks.len(),
    }
}

/// The text of one lazy branch block with `tail` as its value, its reads
/// (temporaries defined outside) and the temporaries it defines.
fn branch_block(stmts: Vec<Stmt>, tail: &(String, u8), tail_reads: &[u32]) -> (String, Vec<u32>) {
    let mut stmts = stmts;
    let mut tail_text = tail.0.clone();
    // `let t = e; t` would be clippy's `let_and_return`: end with `e` instead.
    if let Some(last) = stmts.last() {
        if last.def.is_some_and(|t| tail.0 == format!("t{t}")) {
            let last = stmts.pop().expect("non-empty");
            tail_text = last.rhs.expect("a let has a right-hand side");
            stmts.push(Stmt {
                text: String::new(),
                def: last.def,
                rhs: None,
                uses: last.uses,
            });
        }
    }
    let mut text = String::new();
    let mut defs = Vec::new();
    let mut reads: Vec<u32> = tail_reads.to_vec();
    for st in &stmts {
        if !st.text.is_empty() {
            text.push_str(&st.text);
            text.push('\n');
        }
        defs.extend(st.def);
        reads.extend_from_slice(&st.uses);
    }
    text.push_str(&tail_text);
    reads.retain(|t| !defs.contains(t));
    (text, reads)
}

/// The straight-line statements computing `f`, in node order.
fn statements(f: &Function, lazy: bool) -> Vec<Stmt> {
    let n = f.nodes.len();
    let uses = f.use_counts();
    let mut kind = vec![Use::None; n];
    for node in &f.nodes {
        let arith = matches!(node, Node::Un(..) | Node::Powi(..))
            || matches!(node, Node::Bin(op, ..) if matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div));
        for (pos, c) in node.children().enumerate() {
            let c = c as usize;
            kind[c] = if uses[c] != 1 {
                Use::Other
            } else if arith {
                Use::Arith
            } else if matches!(node, Node::IfElse(..)) && pos == 0 {
                Use::Cond
            } else {
                Use::Other
            };
        }
    }
    let mut out_of: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, &o) in f.outputs.iter().enumerate() {
        out_of[o as usize].push(k);
        kind[o as usize] = Use::Other;
    }
    // Expression text, precedence, temporaries read, and inline size of each node.
    let mut repr: Vec<(String, u8)> = vec![(String::new(), 0); n];
    let mut reads: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut size = vec![0u32; n];
    let mut n_tmp = 0u32;
    let Placement {
        place,
        then_b,
        else_b,
        n_blocks,
    } = if lazy {
        placement(f)
    } else {
        Placement {
            place: vec![0; n],
            then_b: vec![usize::MAX; n],
            else_b: vec![usize::MAX; n],
            n_blocks: 1,
        }
    };
    let mut block_stmts: Vec<Vec<Stmt>> = (0..n_blocks).map(|_| Vec::new()).collect();
    let mut lazy_reads: Vec<Option<Vec<u32>>> = vec![None; n];
    for i in 0..n {
        let node = f.nodes[i];
        let r = |j: u32| &repr[j as usize];
        let (mut e, s): ((String, u8), u32) = match node {
            Node::Const(b) => (literal(f64::from_bits(b)), 0),
            Node::X(j) => ((format!("x[{j}]"), P_ATOM), 0),
            Node::P(j) => ((format!("p[{j}]"), P_ATOM), 0),
            Node::Un(op, a) => {
                let s = 1 + size[a as usize];
                let e = match op {
                    UnOp::Neg => (format!("-{}", wrap(r(a), P_NEG)), P_NEG),
                    UnOp::Sqrt => (format!("{}.sqrt()", wrap(r(a), P_ATOM)), P_ATOM),
                    UnOp::Sin => (format!("{}.sin()", wrap(r(a), P_ATOM)), P_ATOM),
                    UnOp::Cos => (format!("{}.cos()", wrap(r(a), P_ATOM)), P_ATOM),
                    UnOp::Exp => (format!("{}.exp()", wrap(r(a), P_ATOM)), P_ATOM),
                    UnOp::Abs => (format!("{}.abs()", wrap(r(a), P_ATOM)), P_ATOM),
                };
                (e, s)
            }
            Node::Powi(a, k) => (
                (format!("{}.powi({k})", wrap(r(a), P_ATOM)), P_ATOM),
                1 + size[a as usize],
            ),
            Node::Bin(op, a, b) => {
                let s = 1 + size[a as usize] + size[b as usize];
                let e = match op {
                    BinOp::Add => (
                        format!("{} + {}", wrap(r(a), P_ADD), wrap(r(b), P_MUL)),
                        P_ADD,
                    ),
                    BinOp::Sub => (
                        format!("{} - {}", wrap(r(a), P_ADD), wrap(r(b), P_MUL)),
                        P_ADD,
                    ),
                    BinOp::Mul => (
                        format!("{} * {}", wrap(r(a), P_MUL), wrap(r(b), P_NEG)),
                        P_MUL,
                    ),
                    BinOp::Div => (
                        format!("{} / {}", wrap(r(a), P_MUL), wrap(r(b), P_NEG)),
                        P_MUL,
                    ),
                    // Operands of selections are atoms (temporaries, inputs, literals).
                    BinOp::Min => (
                        format!("if {1} < {0} {{ {1} }} else {{ {0} }}", r(a).0, r(b).0),
                        0,
                    ),
                    BinOp::Max => (
                        format!("if {1} > {0} {{ {1} }} else {{ {0} }}", r(a).0, r(b).0),
                        0,
                    ),
                    BinOp::Lt | BinOp::Le => {
                        let o = if op == BinOp::Lt { "<" } else { "<=" };
                        if kind[i] == Use::Cond {
                            (format!("{} {o} {}", r(a).0, r(b).0), 0)
                        } else {
                            (
                                format!("if {} {o} {} {{ 1.0 }} else {{ 0.0 }}", r(a).0, r(b).0),
                                0,
                            )
                        }
                    }
                };
                (e, s)
            }
            Node::IfElse(c, a, b) => {
                let cond = if kind[c as usize] == Use::Cond
                    && matches!(f.nodes[c as usize], Node::Bin(BinOp::Lt | BinOp::Le, ..))
                {
                    r(c).0.clone()
                } else {
                    format!("{} != 0.0", r(c).0)
                };
                let (tb, eb) = (then_b[i], else_b[i]);
                let lazy_here = lazy && !(block_stmts[tb].is_empty() && block_stmts[eb].is_empty());
                if lazy_here {
                    let ts = std::mem::take(&mut block_stmts[tb]);
                    let es = std::mem::take(&mut block_stmts[eb]);
                    let (tt, mut tr) = branch_block(ts, r(a), &reads[a as usize]);
                    let (et, er) = branch_block(es, r(b), &reads[b as usize]);
                    tr.extend(er);
                    tr.extend_from_slice(&reads[c as usize]);
                    lazy_reads[i] = Some(tr);
                    ((format!("if {cond} {{\n{tt}\n}} else {{\n{et}\n}}"), 0), 0)
                } else {
                    (
                        (
                            format!("if {cond} {{ {} }} else {{ {} }}", r(a).0, r(b).0),
                            0,
                        ),
                        0,
                    )
                }
            }
        };
        let stmts = &mut block_stmts[place[i]];
        let mut rd: Vec<u32> = Vec::new();
        if let Some(lr) = lazy_reads[i].take() {
            rd = lr;
        } else {
            for c in node.children() {
                rd.extend_from_slice(&reads[c as usize]);
            }
        }
        let atom = matches!(node, Node::Const(_) | Node::X(_) | Node::P(_));
        let is_cmp_cond =
            kind[i] == Use::Cond && matches!(node, Node::Bin(BinOp::Lt | BinOp::Le, ..));
        let inline = atom || is_cmp_cond || (kind[i] == Use::Arith && e.1 > 0 && s <= INLINE_SIZE);
        if !out_of[i].is_empty() && !atom && out_of[i].len() == 1 && uses[i] == 1 {
            // Used only as one output: assign directly.
            stmts.push(Stmt {
                text: format!("out[{}] = {};", out_of[i][0], e.0),
                def: None,
                rhs: None,
                uses: rd,
            });
            continue;
        }
        if !inline {
            let t = n_tmp;
            n_tmp += 1;
            // Only selections between literals need the type spelled out.
            let literal_valued = match node {
                Node::Bin(BinOp::Lt | BinOp::Le, ..) => true,
                Node::IfElse(_, a, b) => {
                    matches!(f.nodes[a as usize], Node::Const(_))
                        && matches!(f.nodes[b as usize], Node::Const(_))
                }
                _ => false,
            };
            let ty = if literal_valued { ": f64" } else { "" };
            stmts.push(Stmt {
                text: format!("let t{t}{ty} = {};", e.0),
                def: Some(t),
                rhs: Some(e.0.clone()),
                uses: rd,
            });
            e = (format!("t{t}"), P_ATOM);
            rd = vec![t];
            size[i] = 0;
        } else {
            size[i] = s;
        }
        for &k in &out_of[i] {
            stmts.push(Stmt {
                text: format!("out[{k}] = {};", e.0),
                def: None,
                rhs: None,
                uses: rd.clone(),
            });
        }
        repr[i] = e;
        reads[i] = rd;
    }
    std::mem::take(&mut block_stmts[0])
}

/// Default number of statements per chunk function (see [`emit_function`]).
/// Measured on the crowd bench (`examples/bench.rs`): 300 / 600 / 1000 / 1500 /
/// 3000 statements per chunk compiled in 7.6 / 6.8 / 9.7 / 7.7 / 14.9 s
/// (`rustc -C opt-level=3`, 57k nodes; one function unchunked: 52 s).
pub const CHUNK_STATEMENTS: usize = 600;

/// Emission options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmitOptions {
    /// Bodies with more statements than this are split into chunk functions.
    pub chunk_statements: usize,
    /// Lazy branches: nodes used only inside one branch of an `if_else` are
    /// computed inside that branch (`if c { ..; a } else { ..; b }`) instead of
    /// eagerly before it. Same values (every node is pure); less work when
    /// branches are large, more control flow for the compiler. Default `false`.
    pub lazy_branches: bool,
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions {
            chunk_statements: CHUNK_STATEMENTS,
            lazy_branches: false,
        }
    }
}

/// Writes the body of `f` into `s`: straight-line code, or, for long bodies,
/// a sequence of `#[inline(never)]` chunk functions sharing a thread-local workspace.
fn body(name: &str, f: &Function, s: &mut String, helpers: &mut String, opts: EmitOptions) {
    let (nx, np, no) = (f.n_x, f.n_p, f.n_out());
    let chunk = opts.chunk_statements.max(1);
    let stmts = statements(f, opts.lazy_branches);
    if stmts.len() <= chunk {
        for st in &stmts {
            s.push_str(&st.text);
            s.push('\n');
        }
        return;
    }
    let chunk_of = |i: usize| i / chunk;
    let n_chunks = chunk_of(stmts.len() - 1) + 1;
    let n_tmp = stmts
        .iter()
        .filter_map(|st| st.def)
        .max()
        .map_or(0, |t| t as usize + 1);
    let mut def_chunk = vec![usize::MAX; n_tmp];
    let mut last_chunk = vec![0usize; n_tmp];
    let mut spilled = vec![false; n_tmp];
    for (i, st) in stmts.iter().enumerate() {
        if let Some(t) = st.def {
            def_chunk[t as usize] = chunk_of(i);
            last_chunk[t as usize] = chunk_of(i);
        }
        for &t in &st.uses {
            let c = chunk_of(i);
            if c != def_chunk[t as usize] {
                spilled[t as usize] = true;
            }
            last_chunk[t as usize] = last_chunk[t as usize].max(c);
        }
    }
    // Workspace slots: a temporary read by a later chunk is stored in `w[slot]`;
    // slots are reused once their last reader has loaded them.
    let mut slot = vec![usize::MAX; n_tmp];
    let mut free: std::collections::BTreeSet<usize> = std::collections::BTreeSet::new();
    let mut n_slots = 0usize;
    let mut live: Vec<usize> = Vec::new();
    let mut chunks: Vec<String> = Vec::with_capacity(n_chunks);
    for c in 0..n_chunks {
        let range = c * chunk..((c + 1) * chunk).min(stmts.len());
        let mut text = String::new();
        let mut imports: Vec<u32> = stmts[range.clone()]
            .iter()
            .flat_map(|st| st.uses.iter().copied())
            .filter(|&t| spilled[t as usize] && def_chunk[t as usize] < c)
            .collect();
        imports.sort_unstable();
        imports.dedup();
        for &t in &imports {
            let _ = writeln!(text, "let t{t} = w[{}];", slot[t as usize]);
        }
        live.retain(|&t| {
            if last_chunk[t] <= c {
                free.insert(slot[t]);
                false
            } else {
                true
            }
        });
        for st in &stmts[range] {
            text.push_str(&st.text);
            text.push('\n');
            if let Some(t) = st.def {
                let t = t as usize;
                if spilled[t] {
                    let sl = free.pop_first().unwrap_or_else(|| {
                        n_slots += 1;
                        n_slots - 1
                    });
                    slot[t] = sl;
                    live.push(t);
                    let _ = writeln!(text, "w[{sl}] = t{t};");
                }
            }
        }
        chunks.push(text);
    }
    let w_len = n_slots.max(1);
    // The workspace lives in a thread-local array: every slot is written
    // before it is read within one call, so it needs no zeroing per call
    // (a fresh stack array did: 10-19 KB per call for the largest kernels).
    let _ = writeln!(
        s,
        "thread_local! {{ static WORK: std::cell::RefCell<[f64; {w_len}]> = \
         const {{ std::cell::RefCell::new([0.0; {w_len}]) }}; }}\n\
         WORK.with_borrow_mut(|w| {{"
    );
    for c in 0..n_chunks {
        let _ = writeln!(s, "{name}_part_{c}(x, p, w, out);");
    }
    s.push_str("});\n");
    for (c, text) in chunks.iter().enumerate() {
        let _ = writeln!(
            helpers,
            "/// Part {c} of [`{name}`] (its statements {}..{}).\n\
             #[inline(never)]\n#[allow(unused_variables, clippy::too_many_lines, clippy::approx_constant, \
             clippy::excessive_precision, clippy::eq_op, clippy::unreadable_literal, clippy::neg_multiply, \
             clippy::suboptimal_flops, clippy::manual_clamp)]\n\
             fn {name}_part_{c}(x: &[f64; {nx}], p: &[f64; {np}], w: &mut [f64; {w_len}], out: &mut [f64; {no}]) {{\n{text}}}",
            c * chunk,
            ((c + 1) * chunk).min(stmts.len())
        );
    }
}

/// Emits `pub fn <name>(x: &[f64], p: &[f64], out: &mut [f64])` computing
/// `out = f(x, p)` as straight-line code (see the module documentation).
///
/// Contract of the emitted function: `x.len() == f.n_x()`,
/// `p.len() == f.n_p()`, `out.len() == f.n_out()` (it panics otherwise: the
/// slices become fixed-size arrays on entry, so that no access in the body
/// needs a run-time index check); every `out[k]` is written; no allocation,
/// no dependency beyond `f64` methods of `std`.
///
/// Bodies longer than [`CHUNK_STATEMENTS`] statements (see [`emit_function_with`]) are split into private
/// `#[inline(never)]` functions `<name>_part_0, <name>_part_1, ..` (emitted after it) called in order, which
/// pass the temporaries they share through a thread-local array `w` (slots
/// reused once read for the last time; each written before it is read, so
/// the array is never cleared): LLVM's cost grows faster than linearly with
/// the size of one function, so this keeps compile time linear.
///
/// # Panics
/// If `name` is not a valid Rust identifier.
pub fn emit_function(name: &str, f: &Function) -> TokenStream {
    emit_function_with(name, f, EmitOptions::default())
}

/// [`emit_function`] with explicit [`EmitOptions`].
///
/// # Panics
/// If `name` is not a valid Rust identifier.
pub fn emit_function_with(name: &str, f: &Function, opts: EmitOptions) -> TokenStream {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/// `{name}`: `x: [f64; {}]`, `p: [f64; {}]` -> `out: [f64; {}]` ({} DAG nodes).",
        f.n_x,
        f.n_p,
        f.n_out(),
        f.node_count()
    );
    s.push_str(
        "#[allow(unused_variables, clippy::approx_constant, clippy::excessive_precision, clippy::eq_op, \
         clippy::too_many_lines, clippy::unreadable_literal, clippy::neg_multiply, \
         clippy::suboptimal_flops, clippy::manual_clamp)]\n",
    );
    // fixed-size views: every constant index below is then checked at
    // compile time, not at each access
    let _ = writeln!(
        s,
        "pub fn {name}(x: &[f64], p: &[f64], out: &mut [f64]) {{\n\
         let x: &[f64; {nx}] = x.try_into().expect(\"{name}: x must have length {nx}\");\n\
         let p: &[f64; {np}] = p.try_into().expect(\"{name}: p must have length {np}\");\n\
         let out: &mut [f64; {no}] = out.try_into().expect(\"{name}: out must have length {no}\");",
        nx = f.n_x,
        np = f.n_p,
        no = f.n_out()
    );
    let mut helpers = String::new();
    body(name, f, &mut s, &mut helpers, opts);
    s.push_str("}\n");
    s.push_str(&helpers);
    TokenStream::from_str(&s)
        .unwrap_or_else(|e| panic!("emit_function({name}): invalid Rust emitted: {e}"))
}

fn emit_const(name: &str, ty: &str, items: &[String]) -> TokenStream {
    let s = format!(
        "pub const {name}: [{ty}; {}] = [{}];",
        items.len(),
        items.join(", ")
    );
    TokenStream::from_str(&s).unwrap_or_else(|e| panic!("emit_const({name}): {e}"))
}

/// Emits `pub const <NAME>: [u32; N] = [...];`.
///
/// # Panics
/// If `name` is not a valid Rust identifier.
pub fn emit_const_u32(name: &str, v: &[u32]) -> TokenStream {
    emit_const(
        name,
        "u32",
        &v.iter().map(|x| x.to_string()).collect::<Vec<_>>(),
    )
}

/// Emits `pub const <NAME>: [usize; N] = [...];`.
///
/// # Panics
/// If `name` is not a valid Rust identifier.
pub fn emit_const_usize(name: &str, v: &[usize]) -> TokenStream {
    emit_const(
        name,
        "usize",
        &v.iter().map(|x| x.to_string()).collect::<Vec<_>>(),
    )
}

/// Emits `pub const <NAME>: [f64; N] = [...];` with round-trip exact literals.
///
/// # Panics
/// If `name` is not a valid Rust identifier.
pub fn emit_const_f64(name: &str, v: &[f64]) -> TokenStream {
    emit_const(
        name,
        "f64",
        &v.iter().map(|&x| f64_literal(x)).collect::<Vec<_>>(),
    )
}

/// Formats `items` with `prettyplease`, after `header`.
///
/// Each line of `header` is written as a `//` comment (lines that already start
/// with `//` are kept as they are); an empty header writes nothing.
///
/// The output is exactly `prettyplease::unparse` of the whole file. Large
/// inputs are split at item boundaries and formatted on
/// `std::thread::available_parallelism()` threads (prettyplease prints items
/// independently, so the concatenation is the same text).
///
/// # Panics
/// If `items` is not a sequence of Rust items.
pub fn format_file(header: &str, items: TokenStream) -> String {
    let mut s = String::new();
    for line in header.lines() {
        if line.starts_with("//") {
            s.push_str(line);
        } else if line.is_empty() {
            s.push_str("//");
        } else {
            s.push_str("// ");
            s.push_str(line);
        }
        s.push('\n');
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let body = format_parallel(&items, threads).unwrap_or_else(|| format_sequential(items));
    s.push_str(&body);
    s
}

fn format_sequential(items: TokenStream) -> String {
    let file: syn::File =
        syn::parse2(items).unwrap_or_else(|e| panic!("format_file: not a Rust file: {e}"));
    prettyplease::unparse(&file)
}

/// Splits a token stream into whole items (at a top-level `;`, or at a
/// top-level `{ .. }` followed by the start of another item).
fn split_items(items: &TokenStream) -> Vec<String> {
    use proc_macro2::{Delimiter, TokenTree};
    const STARTS: &[&str] = &[
        "pub", "fn", "const", "static", "struct", "enum", "impl", "mod", "use", "type", "trait",
        "extern", "unsafe", "union",
    ];
    let toks: Vec<TokenTree> = items.clone().into_iter().collect();
    let mut out = Vec::new();
    let mut cur = TokenStream::new();
    for (i, t) in toks.iter().enumerate() {
        cur.extend(std::iter::once(t.clone()));
        let end = match t {
            TokenTree::Punct(p) => p.as_char() == ';',
            TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => match toks.get(i + 1) {
                None => true,
                Some(TokenTree::Punct(p)) => p.as_char() == '#',
                Some(TokenTree::Ident(id)) => STARTS.contains(&id.to_string().as_str()),
                _ => false,
            },
            _ => false,
        };
        if end {
            out.push(std::mem::take(&mut cur).to_string());
        }
    }
    if !cur.is_empty() {
        out.push(cur.to_string());
    }
    out
}

/// Formats on `threads` threads; `None` when not worth it or when the split
/// does not parse (then the caller formats sequentially).
fn format_parallel(items: &TokenStream, threads: usize) -> Option<String> {
    let parts = split_items(items);
    let total: usize = parts.iter().map(String::len).sum();
    if threads < 2 || parts.len() < 2 || total < (1 << 18) {
        return None;
    }
    // Contiguous buckets of about equal text size.
    let per = total.div_ceil(threads);
    let mut buckets: Vec<String> = vec![String::new()];
    for part in parts {
        if buckets.last().is_some_and(|b| b.len() >= per) {
            buckets.push(String::new());
        }
        let b = buckets.last_mut().expect("non-empty");
        b.push_str(&part);
        b.push('\n');
    }
    let formatted: Vec<Option<String>> = std::thread::scope(|sc| {
        let handles: Vec<_> = buckets
            .iter()
            .map(|b| sc.spawn(move || syn::parse_file(b).ok().map(|f| prettyplease::unparse(&f))))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().ok().flatten())
            .collect()
    });
    formatted
        .into_iter()
        .collect::<Option<Vec<String>>>()
        .map(|v| v.concat())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_formatting_equals_sequential() {
        let f = crate::Function::trace("f", 2, 1, |x, p| {
            use sicnav_core::Real;
            let mut acc = x[0];
            for i in 0..3000 {
                acc = (acc * p[0] + x[1]).sin() + crate::Expr::cst(i as f64);
            }
            vec![acc, x[0].max(x[1])]
        });
        let mut items = emit_const_u32("A", &[1, 2, 3]);
        items.extend(emit_function("big", &f));
        items.extend(emit_const_f64("B", &[0.5, -1e-300]));
        items.extend(
            TokenStream::from_str("pub struct S { a: f64 } const C: S = S { a: 1.0 };").unwrap(),
        );
        items.extend(emit_function("big2", &f));
        let par = format_parallel(&items, 2).expect("large enough to split");
        assert_eq!(par, format_sequential(items));
    }
}
