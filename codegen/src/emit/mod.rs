//! Emission of straight-line Rust from a [`Graph`]: one function per [`Kernel`], written into
//! caller-provided slices. Nodes used once are inlined where they are used; nodes used more than once
//! become `let xN = …;` in dependency (arena) order, so each value is computed exactly once. The
//! function takes only the inputs it reads (as fixed-size arrays, so that no index is checked) and
//! names each output row beside its assignment.
//!
//! A kernel of more than [`MAX_LETS_PER_BLOCK`] `let`s is written as a sequence of blocks, one per
//! [`Section`] (a long section in equal chunks), each passing on the values that later code reads as
//! a tuple: `let (x12, x40) = { let x12 = …; …; (x12, x40) };`. The compiler sees one function of
//! plain values (its register allocator decides what is spilled, no array is zero-filled or copied),
//! and the `let`s nest at most one block deep.

use std::collections::{BTreeSet, HashMap};

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{quote, ToTokens};

use crate::expr::{Arg, Graph, Node, Op, OpCounts};

mod annotate;
mod shared;
pub mod timing;

use annotate::annotate;
use shared::Shared;
pub use shared::{Sharing, MIN_SHARED_LETS, SHARE_ABOVE_LETS};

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

/// One output slice of a kernel: its parameter name, the value of each entry and each entry's name
/// (written beside the assignment in the emitted code).
#[derive(Clone, Debug)]
pub struct Output {
    /// Parameter name.
    pub name: String,
    /// The value of each entry.
    pub values: Vec<Node>,
    /// The name of each entry (`base.x`, `U1.sph.x`, …).
    pub labels: Vec<String>,
}

/// A stretch of a kernel's nodes that belongs together (the Schur complement, the factorization, …):
/// the `let`s of nodes created before `end` (and after the previous section's end) form the section.
/// The blocks of a long kernel never straddle two sections.
#[derive(Clone, Debug)]
pub struct Section {
    /// What the section computes (a comment heading its first block).
    pub doc: String,
    /// Arena index one past the section's last node.
    pub end: usize,
}

/// One function to emit.
#[derive(Clone, Debug)]
pub struct Kernel {
    /// Function name.
    pub name: String,
    /// Doc comment of the function.
    pub doc: String,
    /// Input slices in parameter order, with their lengths. Every kernel of a kind has the same
    /// parameters; one this scene's kernel does not read is named `_q` (…).
    pub inputs: Vec<(Arg, usize)>,
    /// Output slices in parameter order.
    pub outputs: Vec<Output>,
    /// Checks; a kernel with guards returns `Result<(), Singular>`.
    pub guards: Vec<Guard>,
    /// Whether the function returns `Result<(), Singular>` (true for any kernel with guards).
    pub fallible: bool,
    /// The steps of a long kernel, in arena order (none: blocks by size only).
    pub sections: Vec<Section>,
}

/// Most `let`s in one block of an emitted function. rustc nests a scope per `let` until the end of
/// its block, and LLVM's debug-information writer recurses once per nested scope: a function of
/// ~5 000 `let`s in sequence overflows its stack in builds with debug information (even line
/// tables). Blocks of at most this many keep the nesting shallow at no cost at run time.
pub const MAX_LETS_PER_BLOCK: usize = 400;

/// Emits `kernel` as formatted Rust (each output row followed by a comment with its name, each
/// section of a long kernel headed by a comment with what it computes, groups of `let`s that repeat
/// with the same structure written once as functions), and counts its operations.
pub fn emit_kernel(graph: &Graph, kernel: &Kernel, sharing: Sharing) -> (String, OpCounts) {
    let roots: Vec<Node> = kernel
        .outputs
        .iter()
        .flat_map(|output| output.values.iter().copied())
        .chain(kernel.guards.iter().flat_map(|g| [g.value, g.bound]))
        .collect();
    let plan = Plan::new(graph, &roots, &kernel.guards);

    let mut counts = OpCounts::default();
    for node in plan.reachable() {
        counts.count(&graph.op(node));
    }
    counts.critical_path = graph.critical_path(&roots);

    let lets: Vec<Node> = plan.lets().collect();
    let mut outputs_read = Refs::default();
    for output in &kernel.outputs {
        for &value in &output.values {
            plan.visit(graph, value, &mut outputs_read);
        }
    }
    let shared = if sharing.applies(lets.len()) {
        Shared::find(graph, &plan, kernel, &lets, &outputs_read)
    } else {
        Shared::default()
    };
    let mut stmts = Vec::new();
    for &node in &lets {
        match shared.group_of.get(&node) {
            Some(&g) if shared.groups[g].lets[0] == node => stmts.push(Stmt::Call(g)),
            Some(_) => {}
            None => stmts.push(Stmt::Let(node)),
        }
    }
    let emitted: Vec<Node> = stmts
        .iter()
        .flat_map(|&stmt| match stmt {
            Stmt::Let(node) => vec![node],
            Stmt::Call(g) => shared.groups[g].lets.clone(),
        })
        .collect();
    let outputs: Vec<Node> = kernel
        .outputs
        .iter()
        .flat_map(|output| output.values.iter().copied())
        .collect();
    let order = timing::program_order(graph, &plan, &emitted, &outputs);
    counts.modelled_cycles = timing::cycles(graph, &order, timing::WINDOW);
    let names = KernelNames;
    let function = Function {
        graph,
        plan: &plan,
        guards: &kernel.guards,
        names: &names,
        shared: &shared,
    };
    let (mut body, headings, refs) = function.body(&stmts, &kernel.sections, &outputs_read);
    let mut all = take_inputs(kernel, &refs);
    all.extend(take_outputs(kernel));
    all.append(&mut body);
    all.extend(write_outputs(graph, &plan, kernel));
    let mut tokens = signature(kernel, &refs, all);
    for template in &shared.templates {
        tokens.extend(shared.function(graph, &plan, kernel, template));
    }
    let source = annotate(&format_file(tokens), &headings, &kernel.outputs);
    (source, counts)
}

/// One statement of an emitted function: a `let`, or the call of a shared function for one
/// instance of its group.
#[derive(Clone, Copy)]
enum Stmt {
    Let(Node),
    Call(usize),
}

/// A function being emitted: how it names values, and the shared groups it calls.
struct Function<'a> {
    graph: &'a Graph,
    plan: &'a Plan,
    guards: &'a [Guard],
    names: &'a dyn Names,
    shared: &'a Shared,
}

impl Function<'_> {
    /// What a statement reads.
    fn refs(&self, stmt: Stmt) -> Refs {
        let mut refs = Refs::default();
        match stmt {
            Stmt::Let(node) => self
                .plan
                .visit_definition(self.graph, node, self.guards, &mut refs),
            Stmt::Call(g) => {
                for &input in &self.shared.groups[g].inputs {
                    self.plan.visit(self.graph, input, &mut refs);
                }
            }
        }
        refs
    }

    /// What a statement defines.
    fn defs(&self, stmt: Stmt) -> Vec<Node> {
        match stmt {
            Stmt::Let(node) => vec![node],
            Stmt::Call(g) => self.shared.groups[g].outputs.clone(),
        }
    }

    /// The tokens of a statement.
    fn tokens(&self, stmt: Stmt) -> Vec<TokenStream> {
        match stmt {
            Stmt::Let(node) => {
                self.plan
                    .let_statements(self.graph, &[node], self.guards, self.names)
            }
            Stmt::Call(g) => vec![self.shared.call(self.graph, self.plan, self.names, g)],
        }
    }

    /// The statements as a function body: one block when they are few, else blocks per section
    /// (a long section in equal chunks) that pass on what later code (or `after`) reads. Returns
    /// the body, the headings (first `let` of a section's first block, its doc) and what the
    /// body reads from outside.
    fn body<'s>(
        &self,
        stmts: &[Stmt],
        sections: &'s [Section],
        after: &Refs,
    ) -> (Vec<TokenStream>, Vec<(Ident, &'s str)>, Refs) {
        let blocks = if stmts.len() > MAX_LETS_PER_BLOCK {
            split(sections, stmts, |stmt| self.first_node(stmt))
        } else {
            vec![Block {
                doc: None,
                stmts: stmts.to_vec(),
            }]
        };
        let block_refs: Vec<Refs> = blocks
            .iter()
            .map(|block| {
                let mut refs = Refs::default();
                for &stmt in &block.stmts {
                    refs.extend(self.refs(stmt));
                }
                refs
            })
            .collect();
        let block_of: HashMap<Node, usize> = blocks
            .iter()
            .enumerate()
            .flat_map(|(k, block)| {
                block
                    .stmts
                    .iter()
                    .flat_map(|&stmt| self.defs(stmt))
                    .map(move |n| (n, k))
            })
            .collect();
        // each block passes on the values that a later block or `after` reads, in arena order
        let mut passed: Vec<BTreeSet<Node>> = vec![BTreeSet::new(); blocks.len()];
        for (k, read) in block_refs.iter().enumerate().chain([(blocks.len(), after)]) {
            for node in &read.bound {
                if let Some(&b) = block_of.get(node).filter(|&&b| b < k) {
                    passed[b].insert(*node);
                }
            }
        }
        let mut outside = after.clone();
        for read in &block_refs {
            outside.extend(read.clone());
        }
        outside.bound.retain(|n| !block_of.contains_key(n));

        let mut body = Vec::new();
        let mut headings = Vec::new();
        for (block, passed) in blocks.iter().zip(&passed) {
            let lets: Vec<TokenStream> = block
                .stmts
                .iter()
                .flat_map(|&stmt| self.tokens(stmt))
                .collect();
            if let Some(doc) = &block.doc {
                let first = block.stmts.iter().find_map(|stmt| match stmt {
                    Stmt::Let(node) => Some(self.names.local(*node)),
                    Stmt::Call(_) => None,
                });
                headings.extend(first.map(|name| (name, doc.as_str())));
            }
            if blocks.len() == 1 {
                body.extend(lets);
                continue;
            }
            let names: Vec<Ident> = passed.iter().map(|&n| self.names.local(n)).collect();
            body.push(match &names[..] {
                [] => quote! { { #(#lets)* } },
                [name] => quote! { let #name = { #(#lets)* #name }; },
                _ => quote! { let (#(#names),*) = { #(#lets)* (#(#names),*) }; },
            });
        }
        (body, headings, outside)
    }

    /// The first node a statement defines (its place in arena order).
    fn first_node(&self, stmt: &Stmt) -> Node {
        match *stmt {
            Stmt::Let(node) => node,
            Stmt::Call(g) => self.shared.groups[g].lets[0],
        }
    }
}

/// A block of a long function: its statements and, for the first block of a section, what it
/// computes.
struct Block<'s> {
    doc: Option<&'s String>,
    stmts: Vec<Stmt>,
}

/// The blocks of statements in arena order: one per section, a section of more than
/// [`MAX_LETS_PER_BLOCK`] statements in equal chunks.
fn split<'s>(
    sections: &'s [Section],
    stmts: &[Stmt],
    first: impl Fn(&Stmt) -> Node,
) -> Vec<Block<'s>> {
    let mut blocks = Vec::new();
    let mut rest = stmts;
    for (k, section) in sections.iter().enumerate() {
        let count = if k + 1 == sections.len() {
            rest.len()
        } else {
            rest.iter()
                .take_while(|s| first(s).index() < section.end)
                .count()
        };
        let (mine, later) = rest.split_at(count);
        rest = later;
        push_chunks(&mut blocks, Some(&section.doc), mine);
    }
    push_chunks(&mut blocks, None, rest);
    blocks
}

/// `stmts` as blocks of at most [`MAX_LETS_PER_BLOCK`], of equal size; the first one carries `doc`.
fn push_chunks<'s>(blocks: &mut Vec<Block<'s>>, doc: Option<&'s String>, stmts: &[Stmt]) {
    if stmts.is_empty() {
        return;
    }
    let chunks = stmts.len().div_ceil(MAX_LETS_PER_BLOCK);
    for (c, chunk) in stmts.chunks(stmts.len().div_ceil(chunks)).enumerate() {
        blocks.push(Block {
            doc: doc.filter(|_| c == 0),
            stmts: chunk.to_vec(),
        });
    }
}

/// How a function names the values it uses.
trait Names {
    /// The name of the `let` of `node`.
    fn local(&self, node: Node) -> Ident;
    /// The tokens of `node` where it is used, unless it is written as its operation: a bound
    /// node, an input or a constant.
    fn leaf(&self, plan: &Plan, graph: &Graph, node: Node) -> Option<Emitted>;
    /// What a failed guard of `node` returns.
    fn fail(&self, guard: &Guard) -> TokenStream;
}

/// A kernel's names: `xN` for `let`s, `q[3]` for inputs, literals for constants.
struct KernelNames;

impl Names for KernelNames {
    fn local(&self, node: Node) -> Ident {
        ident(&node.to_string())
    }

    fn leaf(&self, plan: &Plan, graph: &Graph, node: Node) -> Option<Emitted> {
        if plan.bound[node.index()] {
            return Some(atom(self.local(node)));
        }
        match graph.op(node) {
            Op::Const(bits) => Some(literal(f64::from_bits(bits))),
            Op::Var(var) => {
                let name = ident(var.arg.name());
                let i = index(var.index as usize);
                Some(atom(quote! { #name[#i] }))
            }
            _ => None,
        }
    }

    fn fail(&self, guard: &Guard) -> TokenStream {
        let row = index(guard.row);
        quote! { return Err(Singular { row: #row }); }
    }
}

/// `let q: &[f64; 98] = …;` for every input the kernel reads (fixed-size arrays from here on, so that
/// no index is checked again).
fn take_inputs(kernel: &Kernel, refs: &Refs) -> Vec<TokenStream> {
    kernel
        .inputs
        .iter()
        .filter(|(arg, _)| refs.args.contains(arg))
        .map(|&(arg, len)| {
            let name = ident(arg.name());
            let message = format!("{} has at least {len} entries", arg.name());
            let len = index(len);
            quote! { let #name: &[f64; #len] = #name.first_chunk().expect(#message); }
        })
        .collect()
}

/// `let out = &mut out[..len];` for every output.
fn take_outputs(kernel: &Kernel) -> Vec<TokenStream> {
    kernel
        .outputs
        .iter()
        .filter(|output| !output.values.is_empty())
        .map(|output| {
            let name = ident(&output.name);
            let len = index(output.values.len());
            quote! { let #name = &mut #name[..#len]; }
        })
        .collect()
}

/// `out[i] = …;` for every output entry.
fn write_outputs(graph: &Graph, plan: &Plan, kernel: &Kernel) -> Vec<TokenStream> {
    let mut body = Vec::new();
    for output in &kernel.outputs {
        let name = ident(&output.name);
        for (i, &value) in output.values.iter().enumerate() {
            let i = index(i);
            let value = plan.expr(graph, value, false, &KernelNames).tokens;
            body.push(quote! { #name[#i] = #value; });
        }
    }
    body
}

/// The public function around `body`: every input of the kernel's kind (those it does not read
/// with a leading `_`), then the outputs.
fn signature(kernel: &Kernel, refs: &Refs, body: Vec<TokenStream>) -> TokenStream {
    let inputs = kernel.inputs.iter().map(|&(arg, _)| {
        let name = if refs.args.contains(&arg) {
            ident(arg.name())
        } else {
            ident(&format!("_{}", arg.name()))
        };
        quote! { #name: &[f64] }
    });
    let outputs = kernel.outputs.iter().map(|output| {
        // an output with no entries (a derivative that is zero for this scene) is not written
        let name = if output.values.is_empty() {
            ident(&format!("_{}", output.name))
        } else {
            ident(&output.name)
        };
        quote! { #name: &mut [f64] }
    });
    let (returns, ok) = if kernel.fallible {
        (quote! { -> Result<(), Singular> }, quote! { Ok(()) })
    } else {
        (quote! {}, quote! {})
    };
    let name = ident(&kernel.name);
    let doc = &kernel.doc;
    quote! {
        #[doc = #doc]
        pub fn #name(#(#inputs,)* #(#outputs),*) #returns {
            #(#body)*
            #ok
        }
    }
}

/// What a piece of emitted code reads: `let`-bound nodes and arguments.
#[derive(Clone, Default)]
struct Refs {
    bound: BTreeSet<Node>,
    args: BTreeSet<Arg>,
}

impl Refs {
    fn extend(&mut self, other: Refs) {
        self.bound.extend(other.bound);
        self.args.extend(other.args);
    }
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

    /// Records what the `let` of `node` reads, with the bound of its guard.
    fn visit_definition(&self, graph: &Graph, node: Node, guards: &[Guard], refs: &mut Refs) {
        for child in graph.op(node).children() {
            self.visit(graph, child, refs);
        }
        for guard in guards.iter().filter(|g| g.value == node) {
            self.visit(graph, guard.bound, refs);
        }
    }

    /// Records what the expression of `node` reads where it is used.
    fn visit(&self, graph: &Graph, node: Node, refs: &mut Refs) {
        if self.bound[node.index()] {
            refs.bound.insert(node);
            return;
        }
        match graph.op(node) {
            Op::Var(var) => {
                refs.args.insert(var.arg);
            }
            op => {
                for child in op.children() {
                    self.visit(graph, child, refs);
                }
            }
        }
    }

    /// `let xN = …;` for `lets`, each guard right after its value.
    fn let_statements(
        &self,
        graph: &Graph,
        lets: &[Node],
        guards: &[Guard],
        names: &dyn Names,
    ) -> Vec<TokenStream> {
        let mut body = Vec::new();
        for &node in lets {
            let name = names.local(node);
            let value = self.expr(graph, node, true, names).tokens;
            body.push(quote! { let #name = #value; });
            for guard in guards.iter().filter(|g| g.value == node) {
                let bound = self.expr(graph, guard.bound, false, names).tokens;
                let fail = names.fail(guard);
                body.push(quote! {
                    if !(#name > #bound) {
                        #fail
                    }
                });
            }
        }
        body
    }

    /// The expression of `node`: as `names` writes it if it is bound (unless `define`), an input
    /// or a constant, else its operation with the unbound children inlined.
    fn expr(&self, graph: &Graph, node: Node, define: bool, names: &dyn Names) -> Emitted {
        if !define {
            if let Some(leaf) = names.leaf(self, graph, node) {
                return leaf;
            }
        }
        let child = |n: Node, min: u8| -> TokenStream {
            let e = self.expr(graph, n, false, names);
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
            Op::Const(_) | Op::Var(_) => unreachable!("leaves are written by their names"),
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
            Op::Step(a) => {
                // the lowest precedence: an operand gets parentheses, a definition none
                let a = child(a, 0);
                Emitted {
                    tokens: quote! { if #a > 0.0 { 1.0 } else { 0.0 } },
                    precedence: 0,
                }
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

    fn output(name: &str, values: Vec<Node>) -> Output {
        Output {
            name: name.into(),
            labels: (0..values.len()).map(|i| format!("row {i}")).collect(),
            values,
        }
    }

    fn kernel(inputs: Vec<(Arg, usize)>, values: Vec<Node>) -> Kernel {
        Kernel {
            name: "f".into(),
            doc: " test".into(),
            inputs,
            outputs: vec![output("out", values)],
            guards: Vec::new(),
            fallible: false,
            sections: Vec::new(),
        }
    }

    fn emit(graph: &Graph, values: Vec<Node>) -> (String, OpCounts) {
        emit_kernel(
            graph,
            &kernel(vec![(Arg::Q, 3), (Arg::U, 1)], values),
            Sharing::Auto,
        )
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
pub fn f(q: &[f64], _u: &[f64], out: &mut [f64]) {
    let q: &[f64; 3] = q.first_chunk().expect(\"q has at least 3 entries\");
    let out = &mut out[..2];
    let x2 = q[0] + q[1];
    out[0] = x2 * (x2 * 0.5); // row 0
    out[1] = x2; // row 1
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
        let t = g.var(Arg::Q, 2);
        let ab = g.sub(a, b);
        let left = g.sub(ab, t); // a - b - t
        let bt = g.sub(b, t);
        let right = g.sub(a, bt); // a - (b - t)
        let n = g.neg(ab);
        let sq = g.sqrt(ab);
        let (src, _) = emit(&g, vec![left, right]);
        assert!(src.contains("out[0] = q[0] - q[1] - q[2];"), "{src}");
        assert!(src.contains("out[1] = q[0] - (q[1] - q[2]);"), "{src}");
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
        let mut kernel = kernel(vec![(Arg::Q, 2)], vec![r]);
        kernel.name = "g".into();
        kernel.guards = vec![Guard {
            value: d,
            bound,
            row: 7,
        }];
        kernel.fallible = true;
        let (src, _) = emit_kernel(&g, &kernel, Sharing::Auto);
        let expected = "\
/// test
pub fn g(q: &[f64], out: &mut [f64]) -> Result<(), Singular> {
    let q: &[f64; 2] = q.first_chunk().expect(\"q has at least 2 entries\");
    let out = &mut out[..1];
    let x2 = q[0] - q[1];
    if !(x2 > q[1] * 0.001) {
        return Err(Singular { row: 7 });
    }
    out[0] = x2.recip(); // row 0
    Ok(())
}
";
        assert_eq!(src, expected);
    }

    /// A kernel longer than a block: one block per section and equal chunks of a long one, each
    /// passing on exactly the values read after it; the values and counts are those of one block.
    #[test]
    fn long_kernels_are_blocks_that_pass_on_what_is_read_later() {
        let mut g = Graph::new();
        let x = g.var(Arg::Q, 0);
        let y = g.var(Arg::Q, 1);
        // a chain of shared values: each used by the next and by one output
        let mut chain = vec![g.mul(x, y)];
        for _ in 0..MAX_LETS_PER_BLOCK + 10 {
            let last = *chain.last().unwrap();
            let next = g.add(last, y);
            chain.push(g.mul(next, next));
        }
        let end = g.len();
        let first = chain[0];
        let shared = g.sub(first, x); // in the last section, read by two outputs
        let outputs = vec![shared, g.mul(shared, y), *chain.last().unwrap()];
        let mut long = kernel(vec![(Arg::Q, 2)], outputs);
        long.sections = vec![
            Section {
                doc: "the chain".into(),
                end,
            },
            Section {
                doc: "the rest".into(),
                end: g.len(),
            },
        ];
        let (src, counts) = emit_kernel(&g, &long, Sharing::Auto);
        // the chain's section is two blocks of equal size, then one block for the rest
        assert_eq!(src.matches(" = {").count(), 3, "{src}");
        assert_eq!(src.matches("// the chain").count(), 1, "{src}");
        assert_eq!(src.matches("// the rest").count(), 1, "{src}");
        // the first block passes on its last link (read by the second) and the chain's first
        // value (read by the last block); the second passes on the last link (an output)
        let first_name = first.to_string();
        let passed = src
            .split(" = {")
            .next()
            .unwrap()
            .rsplit("let (")
            .next()
            .unwrap()
            .to_string();
        assert!(passed.contains(&format!("{first_name},")), "{passed}");
        assert_eq!(passed.matches('x').count(), 2, "{passed}");
        let (whole, whole_counts) = {
            let mut one = long.clone();
            one.sections.clear();
            emit_kernel(&g, &one, Sharing::Auto)
        };
        assert_eq!(counts, whole_counts);
        assert!(whole.matches(" = {").count() >= 2, "{whole}");
    }

    /// Two groups between marks with the same structure (different inputs, one constant that
    /// differs and one that does not) become one function called twice; a third group of another
    /// structure stays inline. The counts are those of the unrolled kernel.
    #[test]
    fn repeated_groups_become_one_function_called_per_instance() {
        let mut g = Graph::new();
        let mut outputs = Vec::new();
        let mut guards = Vec::new();
        for (k, scale, row) in [(0, 3.0, 7), (2, 5.0, 9)] {
            g.mark();
            let a = g.var(Arg::Q, k);
            let b = g.var(Arg::Q, k + 1);
            let mut x = g.mul(a, b);
            let tiny = g.constant(1e-9);
            guards.push(Guard {
                value: x,
                bound: tiny,
                row,
            });
            for _ in 0..MIN_SHARED_LETS {
                let c = g.constant(scale);
                let half = g.constant(0.5);
                let y = g.mul(x, c);
                let z = g.add(y, half);
                x = g.mul(z, z);
            }
            outputs.push(x);
        }
        g.mark();
        let a = g.var(Arg::Q, 0);
        let mut x = g.sqrt(a);
        for _ in 0..MIN_SHARED_LETS {
            x = g.mul(x, x);
            x = g.add(x, a);
        }
        outputs.push(x);
        let mut kernel = kernel(vec![(Arg::Q, 4)], outputs);
        kernel.guards = guards;
        kernel.fallible = true;
        let (unrolled, _) = emit_kernel(&g, &kernel, Sharing::Auto);
        assert!(!unrolled.contains("f_shared_"), "{unrolled}");
        let (src, _) = emit_kernel(&g, &kernel, Sharing::Always);
        assert_eq!(src.matches("fn f_shared_1(").count(), 1, "{src}");
        assert_eq!(src.matches("f_shared_").count(), 3, "{src}");
        assert!(
            src.contains("fn f_shared_1(i: &[f64; 2], c: &[f64; 1]) -> Result<[f64; 1], usize>"),
            "{src}"
        );
        assert!(src.contains("f_shared_1(&[q[0], q[1]], &[3.0])"), "{src}");
        assert!(src.contains("f_shared_1(&[q[2], q[3]], &[5.0])"), "{src}");
        assert!(
            src.contains(".map_err(|k| Singular { row: [7][k] })?"),
            "{src}"
        );
        assert!(
            src.contains(".map_err(|k| Singular { row: [9][k] })?"),
            "{src}"
        );
        assert!(src.contains("return Err(0);"), "{src}");
        assert!(
            src.contains("c[0] + 0.5"),
            "the common constant is a literal: {src}"
        );
    }
}
