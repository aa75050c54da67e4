//! Emission of straight-line Rust from a [`Graph`]: one function per [`Kernel`], written into
//! caller-provided slices. Nodes used once are inlined where they are used; nodes used more than once
//! become `let xN = …;` in dependency (arena) order, so each value is computed exactly once.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{quote, ToTokens};

use crate::expr::{Arg, Graph, Node, Op, OpCounts};

/// A check emitted right after `value` is computed: unless `value > bound`, the function returns
/// `Err(Singular { row })` (used for the pivots of the factorization).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guard {
    /// The checked value (a pivot).
    pub value: Node,
    /// The smallest acceptable value (exclusive).
    pub bound: Node,
    /// What the error reports: the constraint row of the pivot.
    pub row: usize,
}

/// One function to emit.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// Function name.
    pub name: String,
    /// Doc comment of the function.
    pub doc: String,
    /// Input arguments in parameter order, with their lengths (1 for the scalar `t`).
    pub inputs: Vec<(Arg, usize)>,
    /// Output slices in parameter order: name and the value of each entry.
    pub outputs: Vec<(String, Vec<Node>)>,
    /// Checks; a kernel with guards returns `Result<(), Singular>`.
    pub guards: Vec<Guard>,
    /// Whether the function returns `Result<(), Singular>` (true for any kernel with guards).
    pub fallible: bool,
}

/// Most `let`s in one emitted function. rustc nests a scope per `let` and recurses through them: a
/// function of ~5 000 `let`s overflows its stack in debug builds. Longer kernels are split into
/// parts that pass the values they share through a stack array.
pub const MAX_LETS_PER_FUNCTION: usize = 400;

/// Emits `kernel` as a function (and, if it is long, the private parts it calls), and counts its
/// operations.
pub fn emit_kernel(graph: &Graph, kernel: &Kernel) -> (TokenStream, OpCounts) {
    let roots: Vec<Node> = kernel
        .outputs
        .iter()
        .flat_map(|(_, values)| values.iter().copied())
        .chain(kernel.guards.iter().flat_map(|g| [g.value, g.bound]))
        .collect();
    let plan = Plan::new(graph, &roots, &kernel.guards);

    let mut counts = OpCounts::default();
    for node in plan.reachable() {
        counts.count(&graph.op(node));
    }

    let lets: Vec<Node> = plan.lets().collect();
    let chunks: Vec<&[Node]> = if lets.len() > MAX_LETS_PER_FUNCTION {
        lets.chunks(MAX_LETS_PER_FUNCTION).collect()
    } else {
        Vec::new()
    };

    // What each part and the final section (the output statements) read.
    let mut part_refs = Vec::new();
    for chunk in &chunks {
        let mut refs = Refs::default();
        for &node in *chunk {
            plan.visit(graph, node, true, &mut refs);
            for guard in kernel.guards.iter().filter(|g| g.value == node) {
                plan.visit(graph, guard.bound, false, &mut refs);
            }
        }
        part_refs.push(refs);
    }
    let mut final_refs = Refs::default();
    if chunks.is_empty() {
        for &node in &lets {
            plan.visit(graph, node, true, &mut final_refs);
            for guard in kernel.guards.iter().filter(|g| g.value == node) {
                plan.visit(graph, guard.bound, false, &mut final_refs);
            }
        }
    }
    for (_, values) in &kernel.outputs {
        for &value in values {
            plan.visit(graph, value, false, &mut final_refs);
        }
    }

    // Values a later part (or the final section) reads from an earlier part go through `scratch`.
    let mut part_of = std::collections::HashMap::new();
    for (k, chunk) in chunks.iter().enumerate() {
        for &node in *chunk {
            part_of.insert(node, k);
        }
    }
    let mut slots = std::collections::BTreeMap::new();
    for (k, refs) in part_refs
        .iter()
        .enumerate()
        .chain([(chunks.len(), &final_refs)])
    {
        for node in &refs.bound {
            if part_of.get(node).is_some_and(|&p| p < k) {
                let next = slots.len();
                slots.entry(*node).or_insert(next);
            }
        }
    }
    let import = |refs: &Refs, k: usize| -> Vec<TokenStream> {
        refs.bound
            .iter()
            .filter(|n| part_of.get(n).is_some_and(|&p| p < k))
            .map(|n| {
                let name = ident(&n.to_string());
                let slot = index(slots[n]);
                quote! { let #name = scratch[#slot]; }
            })
            .collect()
    };

    let reslice_inputs = |refs: &Refs| -> Vec<TokenStream> {
        kernel
            .inputs
            .iter()
            .filter(|(arg, _)| *arg != Arg::T && refs.args.contains(arg))
            .map(|&(arg, len)| {
                let name = ident(arg.name());
                let len = index(len);
                quote! { let #name = &#name[..#len]; }
            })
            .collect()
    };
    let input_params: Vec<TokenStream> = kernel
        .inputs
        .iter()
        .map(|&(arg, _)| {
            let name = ident(arg.name());
            if arg == Arg::T {
                quote! { #name: f64 }
            } else {
                quote! { #name: &[f64] }
            }
        })
        .collect();
    let input_names: Vec<Ident> = kernel
        .inputs
        .iter()
        .map(|(arg, _)| ident(arg.name()))
        .collect();
    let returns = if kernel.fallible {
        quote! { -> Result<(), Singular> }
    } else {
        quote! {}
    };
    let ok = if kernel.fallible {
        quote! { Ok(()) }
    } else {
        quote! {}
    };
    let call_suffix = if kernel.fallible {
        quote! { ? }
    } else {
        quote! {}
    };
    let scratch_len = index(slots.len());

    let mut parts = Vec::new();
    let mut calls = Vec::new();
    for (k, chunk) in chunks.iter().enumerate() {
        let part = ident(&format!("{}_part{}", kernel.name, k + 1));
        let mut body = reslice_inputs(&part_refs[k]);
        body.extend(import(&part_refs[k], k));
        body.extend(plan.let_statements(graph, chunk, &kernel.guards));
        for node in chunk.iter().filter(|n| slots.contains_key(n)) {
            let name = ident(&node.to_string());
            let slot = index(slots[node]);
            body.push(quote! { scratch[#slot] = #name; });
        }
        let doc = format!(" Part {} of `{}`.", k + 1, kernel.name);
        parts.push(quote! {
            #[doc = #doc]
            fn #part(#(#input_params,)* scratch: &mut [f64; #scratch_len]) #returns {
                #(#body)*
                #ok
            }
        });
        calls.push(quote! { #part(#(#input_names,)* &mut scratch) #call_suffix; });
    }

    let mut body = reslice_inputs(&final_refs);
    for (name, values) in &kernel.outputs {
        let name = ident(name);
        let len = index(values.len());
        body.push(quote! { let #name = &mut #name[..#len]; });
    }
    if chunks.is_empty() {
        body.extend(plan.let_statements(graph, &lets, &kernel.guards));
    } else {
        body.push(quote! { let mut scratch = [0.0; #scratch_len]; });
        body.extend(calls);
        body.extend(import(&final_refs, chunks.len()));
    }
    for (name, values) in &kernel.outputs {
        let name = ident(name);
        for (i, &value) in values.iter().enumerate() {
            let i = index(i);
            let value = plan.expr(graph, value, false).tokens;
            body.push(quote! { #name[#i] = #value; });
        }
    }
    let params = input_params
        .iter()
        .cloned()
        .chain(kernel.outputs.iter().map(|(name, _)| {
            let name = ident(name);
            quote! { #name: &mut [f64] }
        }));
    let name = ident(&kernel.name);
    let doc = &kernel.doc;
    let tokens = quote! {
        #[doc = #doc]
        pub fn #name(#(#params),*) #returns {
            #(#body)*
            #ok
        }
        #(#parts)*
    };
    (tokens, counts)
}

/// What a piece of emitted code reads: `let`-bound nodes and arguments.
#[derive(Default)]
struct Refs {
    bound: std::collections::BTreeSet<Node>,
    args: std::collections::BTreeSet<Arg>,
}

/// Which nodes a kernel needs and which of them are bound by `let`.
struct Plan {
    /// Per node: uses by needed parents and outputs (0 for nodes not needed).
    uses: Vec<u32>,
    /// Per node: bound by a `let`.
    bound: Vec<bool>,
}

/// An emitted expression and its precedence (higher binds tighter).
struct Emitted {
    tokens: TokenStream,
    precedence: u8,
}

const PREC_SUM: u8 = 1;
const PREC_PRODUCT: u8 = 2;
const PREC_UNARY: u8 = 3;
const PREC_ATOM: u8 = 4;

impl Plan {
    fn new(graph: &Graph, roots: &[Node], guards: &[Guard]) -> Self {
        let len = roots.iter().map(|n| n.index() + 1).max().unwrap_or(0);
        let mut needed = vec![false; len];
        let mut stack: Vec<Node> = roots.to_vec();
        while let Some(node) = stack.pop() {
            if std::mem::replace(&mut needed[node.index()], true) {
                continue;
            }
            stack.extend(graph.op(node).children());
        }
        let mut uses = vec![0u32; len];
        for &root in roots {
            uses[root.index()] += 1;
        }
        for (i, _) in needed.iter().enumerate().filter(|(_, &n)| n) {
            for child in graph.op(Node::from_index(i)).children() {
                uses[child.index()] += 1;
            }
        }
        let mut bound: Vec<bool> = (0..len)
            .map(|i| {
                let leaf = matches!(graph.op(Node::from_index(i)), Op::Const(_) | Op::Var(_));
                needed[i] && !leaf && uses[i] > 1
            })
            .collect();
        for guard in guards {
            bound[guard.value.index()] = true;
        }
        for (u, n) in uses.iter_mut().zip(&needed) {
            if !n {
                *u = 0;
            }
        }
        Plan { uses, bound }
    }

    fn reachable(&self) -> impl Iterator<Item = Node> + '_ {
        (0..self.uses.len())
            .filter(|&i| self.uses[i] > 0)
            .map(Node::from_index)
    }

    fn lets(&self) -> impl Iterator<Item = Node> + '_ {
        (0..self.bound.len())
            .filter(|&i| self.bound[i])
            .map(Node::from_index)
    }

    /// Records what the expression of `node` reads (its own definition if `define`).
    fn visit(&self, graph: &Graph, node: Node, define: bool, refs: &mut Refs) {
        if self.bound[node.index()] && !define {
            refs.bound.insert(node);
            return;
        }
        match graph.op(node) {
            Op::Var(var) => {
                refs.args.insert(var.arg);
            }
            op => {
                for child in op.children() {
                    self.visit(graph, child, false, refs);
                }
            }
        }
    }

    /// `let xN = …;` for `lets`, each guard right after its value.
    fn let_statements(&self, graph: &Graph, lets: &[Node], guards: &[Guard]) -> Vec<TokenStream> {
        let mut body = Vec::new();
        for &node in lets {
            let name = ident(&node.to_string());
            let value = self.expr(graph, node, true).tokens;
            body.push(quote! { let #name = #value; });
            for guard in guards.iter().filter(|g| g.value == node) {
                let bound = self.expr(graph, guard.bound, false).tokens;
                let row = index(guard.row);
                body.push(quote! {
                    if !(#name > #bound) {
                        return Err(Singular { row: #row });
                    }
                });
            }
        }
        body
    }

    /// The expression of `node`: its name if it is bound (unless `define`), else its operation with
    /// the unbound children inlined.
    fn expr(&self, graph: &Graph, node: Node, define: bool) -> Emitted {
        if self.bound[node.index()] && !define {
            return atom(ident(&node.to_string()));
        }
        let child = |n: Node, min: u8| -> TokenStream {
            let e = self.expr(graph, n, false);
            let tokens = e.tokens;
            if e.precedence < min {
                quote! { (#tokens) }
            } else {
                tokens
            }
        };
        let binary = |a: Node, b: Node, prec: u8, op: TokenStream| -> Emitted {
            // left-associative: the right operand needs parentheses at equal precedence, which keeps
            // the order of floating-point operations as built
            let a = child(a, prec);
            let b = child(b, prec + 1);
            Emitted {
                tokens: quote! { #a #op #b },
                precedence: prec,
            }
        };
        match graph.op(node) {
            Op::Const(bits) => literal(f64::from_bits(bits)),
            Op::Var(var) => {
                let name = ident(var.arg.name());
                if var.arg == Arg::T {
                    atom(name)
                } else {
                    let i = index(var.index as usize);
                    atom(quote! { #name[#i] })
                }
            }
            Op::Add(a, b) => binary(a, b, PREC_SUM, quote! { + }),
            Op::Sub(a, b) => binary(a, b, PREC_SUM, quote! { - }),
            Op::Mul(a, b) => binary(a, b, PREC_PRODUCT, quote! { * }),
            Op::Div(a, b) => binary(a, b, PREC_PRODUCT, quote! { / }),
            Op::Neg(a) => {
                let a = child(a, PREC_UNARY);
                Emitted {
                    tokens: quote! { -#a },
                    precedence: PREC_UNARY,
                }
            }
            Op::Powi(a, n) => {
                let a = child(a, PREC_ATOM);
                let n = Literal::i32_unsuffixed(n);
                atom(quote! { #a.powi(#n) })
            }
            Op::Sqrt(a) => {
                let a = child(a, PREC_ATOM);
                atom(quote! { #a.sqrt() })
            }
            Op::Recip(a) => {
                let a = child(a, PREC_ATOM);
                atom(quote! { #a.recip() })
            }
            Op::Max(a, b) => {
                let a = child(a, PREC_ATOM);
                let b = child(b, 0);
                atom(quote! { #a.max(#b) })
            }
        }
    }
}

fn atom(tokens: impl ToTokens) -> Emitted {
    Emitted {
        tokens: tokens.into_token_stream(),
        precedence: PREC_ATOM,
    }
}

/// A finite float as an unsuffixed literal that round-trips (Rust's shortest `Debug` form); a
/// negative value is a negation of its magnitude.
fn literal(value: f64) -> Emitted {
    let lit = float_literal(value.abs());
    if value.is_sign_negative() {
        Emitted {
            tokens: quote! { -#lit },
            precedence: PREC_UNARY,
        }
    } else {
        atom(lit)
    }
}

/// The unsuffixed literal of a finite, non-negative float.
pub fn float_literal(value: f64) -> Literal {
    let text = format!("{value:?}");
    text.parse()
        .unwrap_or_else(|_| panic!("{text} is not a float literal"))
}

/// An unsuffixed integer literal (an index or a length).
pub fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// An identifier (all names here are generated, so always valid).
pub fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// Formats tokens of a whole file as Rust source (`syn::parse2` then `prettyplease::unparse`).
///
/// # Panics
/// If the tokens are not a valid file: a bug of the generator, never of the input.
pub fn format_file(tokens: TokenStream) -> String {
    let file: syn::File = syn::parse2(tokens)
        .unwrap_or_else(|e| panic!("generated tokens do not parse as Rust: {e}"));
    prettyplease::unparse(&file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn emit(graph: &Graph, values: Vec<Node>) -> (String, OpCounts) {
        let kernel = Kernel {
            name: "f".into(),
            doc: " test".into(),
            inputs: vec![(Arg::Q, 2), (Arg::T, 1)],
            outputs: vec![("out".into(), values)],
            guards: Vec::new(),
            fallible: false,
        };
        let (tokens, counts) = emit_kernel(graph, &kernel);
        (format_file(tokens), counts)
    }

    #[test]
    fn shared_nodes_become_lets_and_single_uses_inline() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let s = g.add(a, b); // used twice
        let c = g.constant(0.5);
        let p = g.mul(s, c); // used once
        let out0 = g.mul(s, p);
        let (src, counts) = emit(&g, vec![out0, s]);
        let expected = "\
/// test
pub fn f(q: &[f64], t: f64, out: &mut [f64]) {
    let q = &q[..2];
    let out = &mut out[..2];
    let x2 = q[0] + q[1];
    out[0] = x2 * (x2 * 0.5);
    out[1] = x2;
}
";
        assert_eq!(src, expected);
        assert_eq!(counts.adds, 1);
        assert_eq!(counts.muls, 2);
    }

    #[test]
    fn parentheses_keep_the_order_of_operations() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let t = g.var(Arg::T, 0);
        let ab = g.sub(a, b);
        let left = g.sub(ab, t); // a - b - t
        let bt = g.sub(b, t);
        let right = g.sub(a, bt); // a - (b - t)
        let n = g.neg(ab);
        let sq = g.sqrt(ab);
        let (src, _) = emit(&g, vec![left, right]);
        assert!(src.contains("out[0] = q[0] - q[1] - t;"), "{src}");
        assert!(src.contains("out[1] = q[0] - (q[1] - t);"), "{src}");
        let (src, _) = emit(&g, vec![n, sq]);
        assert!(src.contains("let x3 = q[0] - q[1];"), "{src}");
        assert!(src.contains("out[0] = -x3;"), "{src}");
        assert!(src.contains("out[1] = x3.sqrt();"), "{src}");
    }

    #[test]
    fn literals_round_trip() {
        for value in [0.1, 1.0, 1e-20, 6.02214076e23, 1591.5, 1.0 / 3.0, f64::MAX] {
            let text = float_literal(value).to_string();
            assert_eq!(text.parse::<f64>().ok(), Some(value), "{text}");
            assert!(!text.contains("f64"));
        }
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let m = g.constant(-2.5);
        let p = g.mul(a, m);
        let (src, _) = emit(&g, vec![p, m]);
        assert!(src.contains("out[0] = -(q[0] * 2.5);"), "{src}");
        assert!(src.contains("out[1] = -2.5;"), "{src}");
    }

    #[test]
    fn guards_follow_their_value() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let d = g.sub(a, b);
        let tol = g.constant(1e-3);
        let bound = g.mul(b, tol);
        let r = g.recip(d);
        let kernel = Kernel {
            name: "g".into(),
            doc: " test".into(),
            inputs: vec![(Arg::Q, 2)],
            outputs: vec![("out".into(), vec![r])],
            guards: vec![Guard {
                value: d,
                bound,
                row: 7,
            }],
            fallible: true,
        };
        let (tokens, _) = emit_kernel(&g, &kernel);
        let src = format_file(tokens);
        let expected = "\
/// test
pub fn g(q: &[f64], out: &mut [f64]) -> Result<(), Singular> {
    let q = &q[..2];
    let out = &mut out[..1];
    let x2 = q[0] - q[1];
    if !(x2 > q[1] * 0.001) {
        return Err(Singular { row: 7 });
    }
    out[0] = x2.recip();
    Ok(())
}
";
        assert_eq!(src, expected);
    }
}
