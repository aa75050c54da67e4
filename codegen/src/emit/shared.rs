//! Groups of a kernel's `let`s that repeat with the same structure (the `let`s between two of the
//! graph's marks, compared in canonical form: inputs, constants and `let`s numbered in the order of
//! first use), written once as functions that the kernel calls per instance with its inputs and
//! differing constants as arrays.

use std::collections::{BTreeSet, HashMap};

use proc_macro2::{Ident, TokenStream};
use quote::quote;

use super::{
    atom, ident, index, literal, Emitted, Function, Guard, Kernel, Names, Plan, Refs, Stmt,
};
use crate::expr::{Graph, Node, Op};

/// A repeated group (the `let`s between two of the graph's marks) is written once, as a function
/// the kernel calls per instance with its inputs and constants as data, only if it has at least
/// this many `let`s.
pub const MIN_SHARED_LETS: usize = 16;

/// With [`Sharing::Auto`], kernels of more than this many `let`s share their repeated groups and
/// smaller ones are unrolled: the faster choice on both sides as measured (module documentation of
/// `codegen`).
pub const SHARE_ABOVE_LETS: usize = 20_000;

/// Whether the groups of a kernel that repeat with the same structure are written once, as
/// functions called per instance, or unrolled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sharing {
    /// Shared in kernels of more than [`SHARE_ABOVE_LETS`] `let`s.
    #[default]
    Auto,
    /// Always shared.
    Always,
    /// Never shared: every kernel unrolled.
    Never,
}

impl Sharing {
    /// The variable that chooses the sharing of a build: `STEWART_SHARE_GROUPS`.
    pub const VARIABLE: &'static str = "STEWART_SHARE_GROUPS";

    /// The choice named by [`Sharing::VARIABLE`] (`auto`, `always` or `never`; unset: auto).
    ///
    /// # Errors
    /// Any other value, with the accepted ones.
    pub fn from_env() -> Result<Sharing, String> {
        match std::env::var(Self::VARIABLE).as_deref() {
            Err(_) | Ok("auto") => Ok(Sharing::Auto),
            Ok("always") => Ok(Sharing::Always),
            Ok("never") => Ok(Sharing::Never),
            Ok(other) => Err(format!(
                "{}={other}: expected auto, always or never",
                Self::VARIABLE
            )),
        }
    }

    pub(super) fn applies(self, lets: usize) -> bool {
        match self {
            Sharing::Auto => lets > SHARE_ABOVE_LETS,
            Sharing::Always => true,
            Sharing::Never => false,
        }
    }
}

/// The groups of a kernel's `let`s between the graph's marks, and those written once as shared
/// functions.
#[derive(Default)]
pub(super) struct Shared {
    /// Groups that are instances of a template, in arena order.
    pub(super) groups: Vec<Group>,
    /// The group of each `let` that belongs to one.
    pub(super) group_of: HashMap<Node, usize>,
    pub(super) templates: Vec<Template>,
}

/// One instance of a repeated group, in canonical form.
pub(super) struct Group {
    /// Its `let`s, in arena order.
    pub(super) lets: Vec<Node>,
    /// What it reads from outside (bound nodes and inputs), in the order of first use.
    pub(super) inputs: Vec<Node>,
    /// Its constants, in the order of first use.
    consts: Vec<f64>,
    /// Its `let`s that later code reads, in arena order.
    pub(super) outputs: Vec<Node>,
    /// The constraint row of each of its guards, in order.
    rows: Vec<usize>,
    template: usize,
}

/// A function shared by the groups of one structure.
pub(super) struct Template {
    name: Ident,
    /// The group the function is written from, then the others.
    instances: Vec<usize>,
    /// Per constant: its value when every instance has the same (written as a literal).
    literal: Vec<Option<f64>>,
}

impl Shared {
    /// The groups between the graph's marks that repeat with the same structure (the same
    /// operations on inputs, constants and each other, the same outputs and guards) at least twice
    /// and have at least [`MIN_SHARED_LETS`] `let`s.
    pub(super) fn find(
        graph: &Graph,
        plan: &Plan,
        kernel: &Kernel,
        lets: &[Node],
        after: &Refs,
    ) -> Shared {
        let mut bounds: Vec<usize> = graph.marks().to_vec();
        bounds.extend(kernel.sections.iter().map(|s| s.end));
        bounds.sort_unstable();
        let mut groups: Vec<Vec<Node>> = Vec::new();
        for &node in lets {
            let starts = groups.last().is_none_or(|last: &Vec<Node>| {
                let prev = last[last.len() - 1].index();
                let next = bounds.partition_point(|&b| b <= prev);
                bounds.get(next).is_some_and(|&b| b <= node.index())
            });
            if starts {
                groups.push(Vec::new());
            }
            groups.last_mut().expect("a group").push(node);
        }
        // what is read after each group
        let group_refs: Vec<Refs> = groups
            .iter()
            .map(|lets| {
                let mut refs = Refs::default();
                for &node in lets {
                    plan.visit_definition(graph, node, &kernel.guards, &mut refs);
                }
                refs
            })
            .collect();
        let mut read_after: Vec<BTreeSet<Node>> = vec![BTreeSet::new(); groups.len()];
        let mut later = after.bound.clone();
        for k in (0..groups.len()).rev() {
            read_after[k] = groups[k]
                .iter()
                .copied()
                .filter(|n| later.contains(n))
                .collect();
            later.extend(group_refs[k].bound.iter().copied());
        }

        let mut by_key: HashMap<String, Vec<usize>> = HashMap::new();
        let mut forms = Vec::new();
        for (k, lets) in groups.iter().enumerate() {
            if lets.len() < MIN_SHARED_LETS {
                continue;
            }
            let form = Form::of(graph, plan, &kernel.guards, lets, &read_after[k]);
            let key = form.key(graph, plan, &kernel.guards, lets);
            by_key.entry(key).or_default().push(forms.len());
            forms.push((k, form));
        }
        let mut classes: Vec<Vec<usize>> = by_key.into_values().filter(|c| c.len() >= 2).collect();
        classes.sort_by_key(|c| forms[c[0]].0);

        let mut shared = Shared::default();
        let mut template_of: HashMap<usize, usize> = HashMap::new();
        for (t, class) in classes.iter().enumerate() {
            for &f in class {
                template_of.insert(f, t);
            }
        }
        let mut group_index: HashMap<usize, usize> = HashMap::new();
        for (f, (k, form)) in forms.into_iter().enumerate() {
            let Some(&template) = template_of.get(&f) else {
                continue;
            };
            group_index.insert(f, shared.groups.len());
            for &node in &groups[k] {
                shared.group_of.insert(node, shared.groups.len());
            }
            shared.groups.push(Group {
                lets: groups[k].clone(),
                inputs: form.inputs,
                consts: form.consts,
                outputs: read_after[k].iter().copied().collect(),
                rows: form.rows,
                template,
            });
        }
        for (t, class) in classes.iter().enumerate() {
            let instances: Vec<usize> = class.iter().map(|f| group_index[f]).collect();
            let first = &shared.groups[instances[0]];
            let literal = (0..first.consts.len())
                .map(|c| {
                    let value = first.consts[c];
                    instances
                        .iter()
                        .all(|&g| shared.groups[g].consts[c].to_bits() == value.to_bits())
                        .then_some(value)
                })
                .collect();
            shared.templates.push(Template {
                name: ident(&format!("{}_shared_{}", kernel.name, t + 1)),
                instances,
                literal,
            });
        }
        shared
    }

    /// The call of group `g`'s shared function, binding its outputs.
    pub(super) fn call(
        &self,
        graph: &Graph,
        plan: &Plan,
        names: &dyn Names,
        g: usize,
    ) -> TokenStream {
        let group = &self.groups[g];
        let template = &self.templates[group.template];
        let name = &template.name;
        let inputs = group
            .inputs
            .iter()
            .map(|&n| plan.expr(graph, n, false, names).tokens);
        let mut args = vec![quote! { &[#(#inputs),*] }];
        let consts: Vec<Emitted> = group
            .consts
            .iter()
            .zip(&template.literal)
            .filter(|(_, l)| l.is_none())
            .map(|(&c, _)| literal(c))
            .collect();
        if !consts.is_empty() {
            let consts = consts.into_iter().map(|e| e.tokens);
            args.push(quote! { &[#(#consts),*] });
        }
        let mut call = quote! { #name(#(#args),*) };
        if !group.rows.is_empty() {
            let rows = group.rows.iter().map(|&r| index(r));
            call = quote! { #call.map_err(|k| Singular { row: [#(#rows),*][k] })? };
        }
        let outputs = group.outputs.iter().map(|&n| names.local(n));
        quote! { let [#(#outputs),*] = #call; }
    }

    /// The shared function of `template`, written from its first instance.
    pub(super) fn function(
        &self,
        graph: &Graph,
        plan: &Plan,
        kernel: &Kernel,
        template: &Template,
    ) -> TokenStream {
        let first = &self.groups[template.instances[0]];
        let form = Form::of(
            graph,
            plan,
            &kernel.guards,
            &first.lets,
            &first.outputs.iter().copied().collect(),
        );
        let names = form.names(template.literal.clone());
        let nobody = Shared::default();
        let function = Function {
            graph,
            plan,
            guards: &kernel.guards,
            names: &names,
            shared: &nobody,
        };
        let stmts: Vec<Stmt> = first.lets.iter().map(|&n| Stmt::Let(n)).collect();
        let after = Refs {
            bound: first.outputs.iter().copied().collect(),
            args: BTreeSet::new(),
        };
        let (body, _, _) = function.body(&stmts, &[], &after);
        let outputs: Vec<Ident> = first.outputs.iter().map(|&n| names.local(n)).collect();
        let (inputs, outs) = (index(first.inputs.len()), index(outputs.len()));
        let consts = template.literal.iter().filter(|l| l.is_none()).count();
        let mut params = vec![quote! { i: &[f64; #inputs] }];
        if consts > 0 {
            let consts = index(consts);
            params.push(quote! { c: &[f64; #consts] });
        }
        let (returns, result) = if first.rows.is_empty() {
            (quote! { [f64; #outs] }, quote! { [#(#outputs),*] })
        } else {
            (
                quote! { Result<[f64; #outs], usize> },
                quote! { Ok([#(#outputs),*]) },
            )
        };
        let doc = format!(
            " A group of `{}` that repeats with the same structure {} times: its inputs `i` \
             and constants `c` per instance, its outputs in order{}.",
            kernel.name,
            template.instances.len(),
            if first.rows.is_empty() {
                ""
            } else {
                "; a failed pivot returns its number in the group"
            }
        );
        let name = &template.name;
        quote! {
            #[doc = #doc]
            #[inline(never)]
            fn #name(#(#params),*) -> #returns {
                #(#body)*
                #result
            }
        }
    }
}

/// A group in canonical form: its inputs, constants and `let`s numbered in the order of first use.
struct Form {
    inputs: Vec<Node>,
    consts: Vec<f64>,
    rows: Vec<usize>,
    input_of: HashMap<Node, usize>,
    const_of: HashMap<Node, usize>,
    temp_of: HashMap<Node, usize>,
    guard_of: HashMap<Node, usize>,
    outputs: Vec<Node>,
}

impl Form {
    fn of(
        graph: &Graph,
        plan: &Plan,
        guards: &[Guard],
        lets: &[Node],
        outputs: &BTreeSet<Node>,
    ) -> Form {
        let mut form = Form {
            inputs: Vec::new(),
            consts: Vec::new(),
            rows: Vec::new(),
            input_of: HashMap::new(),
            const_of: HashMap::new(),
            temp_of: HashMap::new(),
            guard_of: HashMap::new(),
            outputs: outputs.iter().copied().collect(),
        };
        for &node in lets {
            form.walk(graph, plan, node, true);
            form.temp_of.insert(node, form.temp_of.len());
            for guard in guards.iter().filter(|g| g.value == node) {
                form.walk(graph, plan, guard.bound, false);
                form.guard_of.insert(node, form.rows.len());
                form.rows.push(guard.row);
            }
        }
        form
    }

    /// Numbers the inputs and constants of `node`'s expression in the order `Plan::expr` writes
    /// them.
    fn walk(&mut self, graph: &Graph, plan: &Plan, node: Node, define: bool) {
        let op = graph.op(node);
        let bound = plan.bound[node.index()] && !define;
        if bound || matches!(op, Op::Var(_)) {
            if !self.temp_of.contains_key(&node) && !self.input_of.contains_key(&node) {
                self.input_of.insert(node, self.inputs.len());
                self.inputs.push(node);
            }
            return;
        }
        if let Op::Const(bits) = op {
            if !self.const_of.contains_key(&node) {
                self.const_of.insert(node, self.consts.len());
                self.consts.push(f64::from_bits(bits));
            }
            return;
        }
        for child in op.children() {
            self.walk(graph, plan, child, false);
        }
    }

    /// The names of the group's function (constants with a value in `literal` written as literals).
    fn names(&self, literal: Vec<Option<f64>>) -> TemplateNames<'_> {
        let mut slot = Vec::with_capacity(literal.len());
        let mut next = 0;
        for l in &literal {
            slot.push(next);
            if l.is_none() {
                next += 1;
            }
        }
        TemplateNames {
            form: self,
            literal,
            slot,
        }
    }

    /// What makes two groups the same function: the text of the function written with every
    /// constant as data, and which `let`s it returns.
    fn key(&self, graph: &Graph, plan: &Plan, guards: &[Guard], lets: &[Node]) -> String {
        let outputs: Vec<usize> = self.outputs.iter().map(|n| self.temp_of[n]).collect();
        let literal = vec![None; self.consts.len()];
        let names = self.names(literal);
        let text = plan.let_statements(graph, lets, guards, &names);
        let text: TokenStream = text.into_iter().collect();
        format!("{text} => {outputs:?}")
    }
}

/// A shared function's names: `vK` for its `let`s, `i[K]` for its inputs, `c[K]` for its
/// constants (or their literal when every instance has the same).
struct TemplateNames<'f> {
    form: &'f Form,
    literal: Vec<Option<f64>>,
    /// Per constant, its index in `c`.
    slot: Vec<usize>,
}

impl Names for TemplateNames<'_> {
    fn local(&self, node: Node) -> Ident {
        ident(&format!("v{}", self.form.temp_of[&node]))
    }

    fn leaf(&self, plan: &Plan, graph: &Graph, node: Node) -> Option<Emitted> {
        if let Some(&k) = self.form.input_of.get(&node) {
            let k = index(k);
            return Some(atom(quote! { i[#k] }));
        }
        if plan.bound[node.index()] {
            return Some(atom(self.local(node)));
        }
        let &k = self.form.const_of.get(&node)?;
        debug_assert!(matches!(graph.op(node), Op::Const(_)));
        Some(match self.literal[k] {
            Some(value) => literal(value),
            None => {
                let slot = index(self.slot[k]);
                atom(quote! { c[#slot] })
            }
        })
    }

    fn fail(&self, guard: &Guard) -> TokenStream {
        let k = index(self.form.guard_of[&guard.value]);
        quote! { return Err(#k); }
    }
}
