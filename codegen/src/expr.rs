//! The expression graph: scalar nodes in an arena, interned so that equal subexpressions are one node,
//! simplified as they are made, differentiated with a memo per (node, variable).
//!
//! Rewrites are directional and never make code worse: constant folding, `x + 0 → x`, `x − 0 → x`,
//! `0 − x → −x`, `x − x → 0`, `x + (−y) → x − y`, `x − (−y) → x + y`, `x · 1 → x`, `x · (−1) → −x`,
//! `x · 0 → 0`, `0 / x → 0`, `x / 1 → x`, `−(−x) → x`, and constants move to the right of `+` and `·`.
//! The two operands of a `+` or `·` of non-constants are put in node order, so that `x·y` and `y·x`
//! are one node: IEEE 754 addition and multiplication of two operands are commutative to the bit, so
//! this is exact. There is no associativity (floating-point sums keep their grouping).
//! `x · 0 → 0` and `x − x → 0` are not exact for NaN or infinities; the generator's inputs (states,
//! forces) are finite, so they are treated as exact here. `−0.0` is folded to `0.0`.

use std::collections::HashMap;
use std::fmt;

use indexmap::IndexSet;

/// A node of a [`Graph`]: an index into its arena, printed as `xN`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Node(u32);

impl Node {
    /// Position in the arena (children come before parents).
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The node at position `index` of the arena.
    pub fn from_index(index: usize) -> Self {
        Node(u32::try_from(index).expect("expression graph exceeds u32::MAX nodes"))
    }
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "x{}", self.0)
    }
}

/// An input variable: element `index` of the function argument `arg` (`q[3]`, `u[0]`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Var {
    /// Which argument.
    pub arg: Arg,
    /// Element of the argument.
    pub index: u32,
}

/// The arguments of the generated kernels. Nothing a scene describes depends on time explicitly
/// (no driving constraints, no time-varying loads), so time is not one of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Arg {
    /// Generalized coordinates `q`.
    Q,
    /// Generalized velocities `q̇`.
    Qd,
    /// Actuator forces `u`, N.
    U,
    /// Generalized applied forces given to `accelerations`.
    Forces,
    /// Multipliers `λ, λᵖ` given to the geometric stiffness `(Φ_qᵀλ)_q`.
    Lambda,
    /// A coordinate-sized vector `a` (an acceleration) given to the derivatives of the products
    /// `Φ_q a` and `M a`.
    Vector,
}

impl Arg {
    /// The parameter name in the generated code.
    pub fn name(self) -> &'static str {
        match self {
            Arg::Q => "q",
            Arg::Qd => "qd",
            Arg::U => "u",
            Arg::Forces => "forces",
            Arg::Lambda => "lambda",
            Arg::Vector => "a",
        }
    }
}

/// One operation of the graph; children are nodes made before this one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// A finite constant, stored as its bits (never `−0.0`).
    Const(u64),
    /// An input.
    Var(Var),
    /// `a + b`.
    Add(Node, Node),
    /// `a − b`.
    Sub(Node, Node),
    /// `a · b`.
    Mul(Node, Node),
    /// `a / b`.
    Div(Node, Node),
    /// `−a`.
    Neg(Node),
    /// `a^n` for an integer `n ≥ 2`.
    Powi(Node, i32),
    /// `√a`.
    Sqrt(Node),
    /// `1 / a`.
    Recip(Node),
    /// `max(a, b)` (tension-only cables); its partials are [`Op::Step`]s.
    Max(Node, Node),
    /// `1` where `a > 0`, else `0`: the derivative of `max(a, 0)`, piecewise constant (its own
    /// derivative is zero).
    Step(Node),
}

impl Op {
    /// The children of the operation.
    pub fn children(&self) -> impl Iterator<Item = Node> {
        let (a, b) = match *self {
            Op::Const(_) | Op::Var(_) => (None, None),
            Op::Neg(a) | Op::Powi(a, _) | Op::Sqrt(a) | Op::Recip(a) | Op::Step(a) => {
                (Some(a), None)
            }
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Max(a, b) => {
                (Some(a), Some(b))
            }
        };
        a.into_iter().chain(b)
    }
}

/// Floating-point operations, by kind: the physical cost of a kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    /// Additions and subtractions.
    pub adds: usize,
    /// Multiplications (a `powi` counts its multiplications).
    pub muls: usize,
    /// Divisions and reciprocals.
    pub divs: usize,
    /// Square roots.
    pub sqrts: usize,
    /// Negations, maxima and steps (sign flips and selects, not arithmetic).
    pub others: usize,
    /// The longest chain of dependent operations from the inputs to an output, weighted by
    /// [`latency`]: cycles that no schedule of the kernel can go below.
    pub critical_path: u32,
    /// Cycles of the kernel's operations in the order the emitter writes them, in the model of
    /// `emit::timing` (a window of `emit::timing::WINDOW` operations on two units).
    pub modelled_cycles: u32,
}

impl OpCounts {
    /// Adds, muls, divs and sqrts together.
    pub fn flops(&self) -> usize {
        self.adds + self.muls + self.divs + self.sqrts
    }

    /// Counts one operation.
    pub fn count(&mut self, op: &Op) {
        match *op {
            Op::Const(_) | Op::Var(_) => {}
            Op::Add(..) | Op::Sub(..) => self.adds += 1,
            Op::Mul(..) => self.muls += 1,
            Op::Powi(_, n) => {
                let n = n.unsigned_abs();
                self.muls += (n.ilog2() + n.count_ones() - 1) as usize;
            }
            Op::Div(..) | Op::Recip(_) => self.divs += 1,
            Op::Sqrt(_) => self.sqrts += 1,
            Op::Neg(_) | Op::Max(..) | Op::Step(_) => self.others += 1,
        }
    }
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} adds, {} muls, {} divs, {} sqrts ({} flops), critical path {} cycles, {} cycles in \
             the emitted order",
            self.adds,
            self.muls,
            self.divs,
            self.sqrts,
            self.flops(),
            self.critical_path,
            self.modelled_cycles
        )
    }
}

/// Cycles from an operation's operands to its result on a current x86-64 core in scalar `f64`
/// (Agner Fog's instruction tables, rounded): 4 for an add, a multiplication or a maximum, 14 for a
/// division or reciprocal, 18 for a square root, 1 for a negation (a sign flip), 2 for a step (a
/// compare and a select), and a `powi` its chain of multiplications.
pub fn latency(op: &Op) -> u32 {
    match *op {
        Op::Const(_) | Op::Var(_) => 0,
        Op::Add(..) | Op::Sub(..) | Op::Mul(..) | Op::Max(..) => 4,
        Op::Div(..) | Op::Recip(_) => 14,
        Op::Sqrt(_) => 18,
        Op::Neg(_) => 1,
        Op::Step(_) => 2,
        Op::Powi(_, n) => {
            let n = n.unsigned_abs();
            4 * (n.ilog2() + u32::from(n.count_ones() > 1))
        }
    }
}

/// The arena of interned nodes.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    nodes: IndexSet<Op>,
    derivatives: HashMap<(Node, Var), Node>,
    rates: HashMap<Node, Node>,
    marks: Vec<usize>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Marks the start of another instance of a repeated construction (a joint, a body, a
    /// supernode of the factorization): the emitter compares the groups of nodes between marks and
    /// writes those of the same structure once.
    pub fn mark(&mut self) {
        let n = self.nodes.len();
        if self.marks.last() != Some(&n) {
            self.marks.push(n);
        }
    }

    /// The marks, as arena positions in increasing order.
    pub fn marks(&self) -> &[usize] {
        &self.marks
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The operation of a node.
    pub fn op(&self, node: Node) -> Op {
        self.nodes[node.index()]
    }

    fn intern(&mut self, op: Op) -> Node {
        let (index, _) = self.nodes.insert_full(op);
        Node::from_index(index)
    }

    /// The constant `value` (finite; `−0.0` becomes `0.0`).
    pub fn constant(&mut self, value: f64) -> Node {
        assert!(
            value.is_finite(),
            "non-finite constant {value} in the expression graph"
        );
        let value = if value == 0.0 { 0.0 } else { value };
        self.intern(Op::Const(value.to_bits()))
    }

    /// The constant 0.
    pub fn zero(&mut self) -> Node {
        self.constant(0.0)
    }

    /// The input `arg[index]`.
    pub fn var(&mut self, arg: Arg, index: usize) -> Node {
        let index = u32::try_from(index).expect("argument index exceeds u32::MAX");
        self.intern(Op::Var(Var { arg, index }))
    }

    /// The value of a constant node, if it is one.
    pub fn value(&self, node: Node) -> Option<f64> {
        match self.op(node) {
            Op::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// Whether `node` is the constant 0.
    pub fn is_zero(&self, node: Node) -> bool {
        self.value(node) == Some(0.0)
    }

    fn neg_inner(&self, node: Node) -> Option<Node> {
        match self.op(node) {
            Op::Neg(a) => Some(a),
            _ => None,
        }
    }

    /// The operands of a commutative operation in canonical order: by node for two non-constants,
    /// otherwise as given (a constant is already on the right).
    fn commutative_order(&self, a: Node, b: Node) -> (Node, Node) {
        if b < a && self.value(a).is_none() && self.value(b).is_none() {
            (b, a)
        } else {
            (a, b)
        }
    }

    /// `a + b`.
    pub fn add(&mut self, a: Node, b: Node) -> Node {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) => return self.constant(x + y),
            (Some(_), None) => return self.add(b, a),
            (None, Some(0.0)) => return a,
            _ => {}
        }
        if let Some(c) = self.neg_inner(b) {
            return self.sub(a, c);
        }
        if let Some(c) = self.neg_inner(a) {
            return self.sub(b, c);
        }
        let (a, b) = self.commutative_order(a, b);
        self.intern(Op::Add(a, b))
    }

    /// `a − b`.
    pub fn sub(&mut self, a: Node, b: Node) -> Node {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) => return self.constant(x - y),
            (None, Some(0.0)) => return a,
            (Some(0.0), None) => return self.neg(b),
            _ => {}
        }
        if a == b {
            return self.zero();
        }
        if let Some(c) = self.neg_inner(b) {
            return self.add(a, c);
        }
        self.intern(Op::Sub(a, b))
    }

    /// `a · b`.
    pub fn mul(&mut self, a: Node, b: Node) -> Node {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (Some(_), None) => return self.mul(b, a),
            (None, Some(0.0)) => return self.zero(),
            (None, Some(1.0)) => return a,
            (None, Some(-1.0)) => return self.neg(a),
            _ => {}
        }
        // x·(−c) → −(x·c) and (−x)·y → −(x·y): the sign moves up to where a sum absorbs it as a
        // subtraction, and x·c is shared between both signs
        if let Some(c) = self.value(b).filter(|&c| c < 0.0) {
            let magnitude = self.constant(-c);
            let p = self.mul(a, magnitude);
            return self.neg(p);
        }
        match (self.neg_inner(a), self.neg_inner(b)) {
            (Some(x), Some(y)) => return self.mul(x, y),
            (Some(x), None) => {
                let p = self.mul(x, b);
                return self.neg(p);
            }
            (None, Some(y)) => {
                let p = self.mul(a, y);
                return self.neg(p);
            }
            (None, None) => {}
        }
        let (a, b) = self.commutative_order(a, b);
        self.intern(Op::Mul(a, b))
    }

    /// `a / b` (`b` a non-zero constant is turned into a multiplication only when its reciprocal is
    /// exact, a power of two, so that the rounding does not change).
    pub fn div(&mut self, a: Node, b: Node) -> Node {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) if y != 0.0 => return self.constant(x / y),
            (Some(0.0), _) => return self.zero(),
            (_, Some(1.0)) => return a,
            (_, Some(-1.0)) => return self.neg(a),
            (_, Some(y)) if y != 0.0 && is_power_of_two(y) => {
                let r = self.constant(1.0 / y);
                return self.mul(a, r);
            }
            _ => {}
        }
        if self.value(a) == Some(1.0) {
            return self.recip(b);
        }
        if let Some(x) = self.neg_inner(a) {
            let q = self.div(x, b);
            return self.neg(q);
        }
        self.intern(Op::Div(a, b))
    }

    /// `−a`.
    pub fn neg(&mut self, a: Node) -> Node {
        if let Some(x) = self.value(a) {
            return self.constant(-x);
        }
        if let Some(x) = self.neg_inner(a) {
            return x;
        }
        self.intern(Op::Neg(a))
    }

    /// `a^n` (`n = 0` gives 1, `n = 1` gives `a`, negative `n` a reciprocal of the power).
    pub fn powi(&mut self, a: Node, n: i32) -> Node {
        if let Some(x) = self.value(a) {
            return self.constant(x.powi(n));
        }
        match n {
            0 => self.constant(1.0),
            1 => a,
            _ if n < 0 => {
                let p = self.powi(a, -n);
                self.recip(p)
            }
            _ => self.intern(Op::Powi(a, n)),
        }
    }

    /// `√a`.
    pub fn sqrt(&mut self, a: Node) -> Node {
        match self.value(a) {
            Some(x) if x >= 0.0 => self.constant(x.sqrt()),
            _ => self.intern(Op::Sqrt(a)),
        }
    }

    /// `1 / a`.
    pub fn recip(&mut self, a: Node) -> Node {
        match self.value(a) {
            Some(x) if x != 0.0 => self.constant(1.0 / x),
            _ => self.intern(Op::Recip(a)),
        }
    }

    /// `max(a, b)`.
    pub fn max(&mut self, a: Node, b: Node) -> Node {
        match (self.value(a), self.value(b)) {
            (Some(x), Some(y)) => self.constant(x.max(y)),
            (Some(_), None) => self.max(b, a),
            _ if a == b => a,
            _ => self.intern(Op::Max(a, b)),
        }
    }

    /// `1` where `a > 0`, else `0`.
    pub fn step(&mut self, a: Node) -> Node {
        match self.value(a) {
            Some(x) => self.constant(if x > 0.0 { 1.0 } else { 0.0 }),
            None => self.intern(Op::Step(a)),
        }
    }

    /// The [`latency`]-weighted longest path from the inputs to any of `roots`, in cycles.
    pub fn critical_path(&self, roots: &[Node]) -> u32 {
        let len = roots.iter().map(|n| n.index() + 1).max().unwrap_or(0);
        // children come before parents, so one pass in arena order finishes every node
        let mut finish = vec![0u32; len];
        for i in 0..len {
            let op = self.nodes[i];
            let ready = op.children().map(|c| finish[c.index()]).max().unwrap_or(0);
            finish[i] = ready + latency(&op);
        }
        roots.iter().map(|n| finish[n.index()]).max().unwrap_or(0)
    }

    /// `Σ aₖ bₖ`, skipping the terms that fold to zero.
    pub fn dot(&mut self, a: &[Node], b: &[Node]) -> Node {
        let mut sum = self.zero();
        for (&x, &y) in a.iter().zip(b) {
            let term = self.mul(x, y);
            sum = self.add(sum, term);
        }
        sum
    }

    /// `Σ aₖ`, in order.
    pub fn sum(&mut self, terms: impl IntoIterator<Item = Node>) -> Node {
        let mut sum = self.zero();
        for term in terms {
            sum = self.add(sum, term);
        }
        sum
    }

    /// The partial derivative `∂node/∂var`, memoized. One table of local partials per operation
    /// (`Graph::local_partials`) feeds this one chain rule.
    pub fn derivative(&mut self, node: Node, var: Var) -> Node {
        if let Some(&d) = self.derivatives.get(&(node, var)) {
            return d;
        }
        let op = self.op(node);
        let d = match op {
            Op::Const(_) => self.zero(),
            Op::Var(v) => self.constant(if v == var { 1.0 } else { 0.0 }),
            _ => {
                let mut total = self.zero();
                for (child, partial) in self.local_partials(node) {
                    let dchild = self.derivative(child, var);
                    if self.is_zero(dchild) {
                        continue;
                    }
                    let term = self.mul(partial, dchild);
                    total = self.add(total, term);
                }
                total
            }
        };
        self.derivatives.insert((node, var), d);
        d
    }

    /// The total time derivative of `node` along the motion, `Σₖ ∂node/∂qₖ q̇ₖ`, with `q̇`, `u` and
    /// `forces` held constant (so applied twice to Φ it gives `−γ`: the `q̈` term is left
    /// out). Forward mode through the same table of local partials as [`Graph::derivative`],
    /// memoized per node.
    pub fn time_derivative(&mut self, node: Node) -> Node {
        if let Some(&d) = self.rates.get(&node) {
            return d;
        }
        let d = match self.op(node) {
            Op::Const(_) => self.zero(),
            Op::Var(v) => match v.arg {
                Arg::Q => self.var(Arg::Qd, v.index as usize),
                Arg::Qd | Arg::U | Arg::Forces | Arg::Lambda | Arg::Vector => self.zero(),
            },
            _ => {
                let mut total = self.zero();
                for (child, partial) in self.local_partials(node) {
                    let dchild = self.time_derivative(child);
                    if self.is_zero(dchild) {
                        continue;
                    }
                    let term = self.mul(partial, dchild);
                    total = self.add(total, term);
                }
                total
            }
        };
        self.rates.insert(node, d);
        d
    }

    /// The local partial derivative of `node` with respect to each child, in child order (none for
    /// a step, which is piecewise constant). The one place that knows the calculus of each
    /// operation.
    fn local_partials(&mut self, node: Node) -> Vec<(Node, Node)> {
        match self.op(node) {
            Op::Const(_) | Op::Var(_) => Vec::new(),
            Op::Add(a, b) => {
                let one = self.constant(1.0);
                vec![(a, one), (b, one)]
            }
            Op::Sub(a, b) => {
                let one = self.constant(1.0);
                let minus_one = self.constant(-1.0);
                vec![(a, one), (b, minus_one)]
            }
            Op::Mul(a, b) => vec![(a, b), (b, a)],
            Op::Div(a, b) => {
                // ∂(a/b)/∂a = 1/b, ∂(a/b)/∂b = −(a/b)/b
                let rb = self.recip(b);
                let q = self.div(node, b);
                let nq = self.neg(q);
                vec![(a, rb), (b, nq)]
            }
            Op::Neg(a) => {
                let minus_one = self.constant(-1.0);
                vec![(a, minus_one)]
            }
            Op::Powi(a, n) => {
                let p = self.powi(a, n - 1);
                let c = self.constant(f64::from(n));
                let d = self.mul(p, c);
                vec![(a, d)]
            }
            Op::Sqrt(a) => {
                // ∂√a/∂a = 0.5 / √a
                let half = self.constant(0.5);
                let d = self.div(half, node);
                vec![(a, d)]
            }
            Op::Recip(a) => {
                // ∂(1/a)/∂a = −(1/a)²
                let sq = self.mul(node, node);
                let d = self.neg(sq);
                vec![(a, d)]
            }
            Op::Max(a, b) => {
                // ∂max(a, b)/∂a = step(a − b), ∂max(a, b)/∂b = step(b − a) (0 for both at a tie)
                let ab = self.sub(a, b);
                let ba = self.sub(b, a);
                let da = self.step(ab);
                let db = self.step(ba);
                vec![(a, da), (b, db)]
            }
            Op::Step(_) => Vec::new(),
        }
    }

    /// Evaluates every node up to the largest of `outputs` with the inputs given by `input`, and
    /// returns the values of `outputs` (an interpreter for tests and for checks at generation time).
    pub fn eval(&self, outputs: &[Node], input: impl Fn(Var) -> f64) -> Vec<f64> {
        let last = outputs.iter().map(|n| n.index() + 1).max().unwrap_or(0);
        let mut values: Vec<f64> = Vec::with_capacity(last);
        for op in self.nodes.iter().take(last) {
            let v = |n: Node| values[n.index()];
            let x = match *op {
                Op::Const(bits) => f64::from_bits(bits),
                Op::Var(var) => input(var),
                Op::Add(a, b) => v(a) + v(b),
                Op::Sub(a, b) => v(a) - v(b),
                Op::Mul(a, b) => v(a) * v(b),
                Op::Div(a, b) => v(a) / v(b),
                Op::Neg(a) => -v(a),
                Op::Powi(a, n) => v(a).powi(n),
                Op::Sqrt(a) => v(a).sqrt(),
                Op::Recip(a) => 1.0 / v(a),
                Op::Max(a, b) => v(a).max(v(b)),
                Op::Step(a) => {
                    if v(a) > 0.0 {
                        1.0
                    } else {
                        0.0
                    }
                }
            };
            values.push(x);
        }
        outputs.iter().map(|n| values[n.index()]).collect()
    }
}

fn is_power_of_two(y: f64) -> bool {
    let m = y.abs();
    m.is_normal() && m.to_bits() & ((1u64 << 52) - 1) == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x(g: &mut Graph) -> Node {
        g.var(Arg::Q, 0)
    }

    #[test]
    fn constants_fold() {
        let mut g = Graph::new();
        let a = g.constant(1.5);
        let b = g.constant(2.0);
        let s = g.add(a, b);
        let p = g.mul(s, b);
        let r = g.sqrt(p);
        assert_eq!(g.value(r), Some(7.0f64.sqrt()));
        let m = g.neg(a);
        assert_eq!(g.value(m), Some(-1.5));
        let minus_zero = g.constant(-0.0);
        assert_eq!(minus_zero, g.zero());
    }

    #[test]
    fn identities_simplify() {
        let mut g = Graph::new();
        let x = x(&mut g);
        let zero = g.zero();
        let one = g.constant(1.0);
        let minus_one = g.constant(-1.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.add(zero, x), x);
        assert_eq!(g.sub(x, zero), x);
        assert_eq!(g.mul(x, one), x);
        assert_eq!(g.mul(one, x), x);
        assert_eq!(g.mul(x, zero), zero);
        assert_eq!(g.div(zero, x), zero);
        assert_eq!(g.div(x, one), x);
        assert_eq!(g.sub(x, x), zero);
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        assert_eq!(g.mul(x, minus_one), nx);
        assert_eq!(g.sub(zero, x), nx);
        let y = g.var(Arg::Q, 1);
        let ny = g.neg(y);
        assert_eq!(g.add(x, ny), g.sub(x, y));
        assert_eq!(g.sub(x, ny), g.add(x, y));
        assert_eq!(g.mul(nx, ny), g.mul(x, y));
    }

    #[test]
    fn constants_go_right_and_commutative_operands_are_ordered() {
        let mut g = Graph::new();
        let x = x(&mut g);
        let y = g.var(Arg::Q, 1);
        let two = g.constant(2.0);
        let product = g.mul(two, x);
        let sum = g.add(two, x);
        assert_eq!(g.op(product), Op::Mul(x, two));
        assert_eq!(g.op(sum), Op::Add(x, two));
        // commutative operations of non-constants are one node whatever the operand order
        assert_eq!(g.mul(x, y), g.mul(y, x));
        assert_eq!(g.add(y, x), g.add(x, y));
        // but no associativity: (x + y) + y and x + (y + y) stay different
        let xy = g.add(x, y);
        let yy = g.add(y, y);
        assert_ne!(g.add(xy, y), g.add(x, yy));
    }

    #[test]
    fn equal_subexpressions_are_one_node() {
        let mut g = Graph::new();
        let x = x(&mut g);
        let y = g.var(Arg::Qd, 0);
        let a = g.mul(x, y);
        let len = g.len();
        let b = g.mul(x, y);
        assert_eq!(a, b);
        assert_eq!(g.len(), len);
        assert_eq!(g.var(Arg::Q, 0), x);
    }

    #[test]
    fn division_by_a_power_of_two_becomes_exact_multiplication() {
        let mut g = Graph::new();
        let x = x(&mut g);
        let four = g.constant(4.0);
        let three = g.constant(3.0);
        let q = g.div(x, four);
        let quarter = g.constant(0.25);
        assert_eq!(g.op(q), Op::Mul(x, quarter));
        let third = g.div(x, three);
        assert!(matches!(g.op(third), Op::Div(..)));
    }

    /// Derivatives of every operation against central differences (relative tolerance 1e-7).
    #[test]
    fn derivatives_match_finite_differences() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let ab = g.mul(a, b);
        let s = g.sub(ab, b);
        let d = g.div(s, a);
        let sq = g.powi(d, 3);
        let r = g.sqrt(ab);
        let rc = g.recip(r);
        let n = g.neg(rc);
        let e1 = g.add(sq, n);
        let f = g.powi(e1, -2);
        let point = [1.3, 0.7];
        for (k, var) in [(0, a), (1, b)] {
            let Op::Var(var) = g.op(var) else {
                unreachable!()
            };
            let df = g.derivative(f, var);
            let exact = g.eval(&[df], |v| point[v.index as usize])[0];
            let h = 1e-6;
            let at = |delta: f64| {
                g.eval(&[f], |v| {
                    point[v.index as usize] + if v.index as usize == k { delta } else { 0.0 }
                })[0]
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            assert!(
                (exact - fd).abs() <= 1e-7 * exact.abs().max(1.0),
                "d/dq{k}: {exact} vs {fd}"
            );
        }
    }

    /// The time derivative against a central difference along `q + τ q̇` (relative 1e-7).
    #[test]
    fn time_derivative_matches_finite_differences() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let ab = g.mul(a, b);
        let s = g.sqrt(ab);
        let sb = g.div(s, b);
        let f = g.sub(sb, b);
        let df = g.time_derivative(f);
        let (q, qd) = ([1.3, 0.7], [0.4, -0.9]);
        let input = |tau: f64| {
            move |v: Var| match v.arg {
                Arg::Q => q[v.index as usize] + tau * qd[v.index as usize],
                _ => qd[v.index as usize],
            }
        };
        let exact = g.eval(&[df], input(0.0))[0];
        let h = 1e-6;
        let fd = (g.eval(&[f], input(h))[0] - g.eval(&[f], input(-h))[0]) / (2.0 * h);
        assert!(
            (exact - fd).abs() <= 1e-7 * exact.abs().max(1.0),
            "{exact} vs {fd}"
        );
    }

    #[test]
    fn derivatives_are_memoized() {
        let mut g = Graph::new();
        let a = x(&mut g);
        let sq = g.mul(a, a);
        let var = Var {
            arg: Arg::Q,
            index: 0,
        };
        let d1 = g.derivative(sq, var);
        let len = g.len();
        let d2 = g.derivative(sq, var);
        assert_eq!(d1, d2);
        assert_eq!(g.len(), len);
    }

    #[test]
    fn op_counts_count_each_kind() {
        let mut counts = OpCounts::default();
        let n = Node(0);
        for op in [
            Op::Add(n, n),
            Op::Sub(n, n),
            Op::Mul(n, n),
            Op::Powi(n, 3),
            Op::Div(n, n),
            Op::Recip(n),
            Op::Sqrt(n),
            Op::Neg(n),
        ] {
            counts.count(&op);
        }
        assert_eq!(
            counts,
            OpCounts {
                adds: 2,
                muls: 3,
                divs: 2,
                sqrts: 1,
                others: 1,
                critical_path: 0,
                modelled_cycles: 0
            }
        );
    }

    #[test]
    fn the_critical_path_is_the_slowest_chain() {
        let mut g = Graph::new();
        let a = g.var(Arg::Q, 0);
        let b = g.var(Arg::Q, 1);
        let s = g.add(a, b); // 4
        let r = g.sqrt(s); // 4 + 18
        let p = g.mul(a, b); // 4
        let d = g.div(p, r); // 22 + 14
        let n = g.neg(p); // 5
        assert_eq!(g.critical_path(&[n]), 5);
        assert_eq!(g.critical_path(&[n, d]), 36);
        assert_eq!(g.critical_path(&[a]), 0);
        let cube = g.powi(a, 3); // a·a, then ·a
        assert_eq!(g.critical_path(&[cube]), 8);
    }
}
