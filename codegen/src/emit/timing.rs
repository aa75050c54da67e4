//! A model of how fast a kernel's operations run in the order the emitter writes them, to tell a
//! kernel that is latency-bound by its program order from one that is bound by the work itself.
//!
//! The operations enter, in program order, a window of at most [`WINDOW`] operations (a core's
//! reorder buffer, counted in floating-point operations), start when their operands are ready and
//! a unit is free (two pipelined units for adds and multiplications; one divider, busy 4 cycles
//! per division and 6 per square root), take their [`latency`], and leave the window in order.
//! Loads, stores and the front end are not modelled: the model is a lower bound for that order.

use std::collections::HashMap;

use super::Plan;
use crate::expr::{latency, Graph, Node, Op};

/// The model's window, in floating-point operations: a 512-entry reorder buffer at about 1.45
/// instructions per operation (what the emitted `accelerations` of fast-cabin compiles to).
pub const WINDOW: usize = 350;

/// The operations of a kernel in the order its code evaluates them: each `let` in turn with its
/// inlined operands (left before right), then the outputs.
pub(super) fn program_order(
    graph: &Graph,
    plan: &Plan,
    lets: &[Node],
    outputs: &[Node],
) -> Vec<Node> {
    let mut order = Vec::new();
    for &node in lets {
        push_tree(graph, plan, node, &mut order);
    }
    for &node in outputs {
        if !plan.bound[node.index()] {
            push_tree(graph, plan, node, &mut order);
        }
    }
    order
}

fn push_tree(graph: &Graph, plan: &Plan, node: Node, order: &mut Vec<Node>) {
    let op = graph.op(node);
    if matches!(op, Op::Const(_) | Op::Var(_)) {
        return;
    }
    for child in op.children() {
        if !plan.bound[child.index()] {
            push_tree(graph, plan, child, order);
        }
    }
    order.push(node);
}

/// Cycles the operations `order` (children before parents) take in the model with a window of
/// `window` operations.
pub fn cycles(graph: &Graph, order: &[Node], window: usize) -> u32 {
    let mut ready: HashMap<Node, u32> = HashMap::with_capacity(order.len());
    let mut busy: HashMap<u32, u8> = HashMap::new();
    let mut divider_free = 0u32;
    let mut retired: Vec<u32> = Vec::with_capacity(order.len());
    for (i, &node) in order.iter().enumerate() {
        let op = graph.op(node);
        let enters = if i >= window { retired[i - window] } else { 0 };
        let operands = op
            .children()
            .map(|c| ready.get(&c).copied().unwrap_or(0))
            .max()
            .unwrap_or(0);
        let mut start = enters.max(operands);
        match op {
            Op::Div(..) | Op::Recip(_) | Op::Sqrt(_) => {
                start = start.max(divider_free);
                divider_free = start + if matches!(op, Op::Sqrt(_)) { 6 } else { 4 };
            }
            _ => {
                while busy.get(&start).copied().unwrap_or(0) >= 2 {
                    start += 1;
                }
                *busy.entry(start).or_default() += 1;
            }
        }
        let done = start + latency(&op);
        ready.insert(node, done);
        retired.push(retired.last().copied().unwrap_or(0).max(done));
    }
    retired.last().copied().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Arg;

    /// `chains` chains of `length` dependent additions each, one chain after the other.
    fn chains(g: &mut Graph, chains: usize, length: usize) -> Vec<Node> {
        let mut order = Vec::new();
        for c in 0..chains {
            let mut x = g.var(Arg::Q, c);
            let y = g.var(Arg::Qd, c);
            for _ in 0..length {
                x = g.add(x, y);
                order.push(x);
            }
        }
        order
    }

    #[test]
    fn a_chain_takes_its_latency_and_independent_chains_overlap_in_the_window() {
        let mut g = Graph::new();
        let one = chains(&mut g, 1, 10);
        assert_eq!(cycles(&g, &one, WINDOW), 40);
        let mut g = Graph::new();
        let eight = chains(&mut g, 8, 10);
        // the window holds all 80: eight chains at once, the last one starting in the fourth
        // cycle (two starts per cycle)
        assert_eq!(cycles(&g, &eight, WINDOW), 43);
        // a window of one operation runs them one after the other; one of ten overlaps a chain
        // only with its neighbours
        assert_eq!(cycles(&g, &eight, 1), 8 * 40);
        let sequential = cycles(&g, &eight, 10);
        assert!(sequential >= 160, "{sequential}");
        // interleaved, the same window overlaps them all
        let interleaved: Vec<Node> = (0..10)
            .flat_map(|k| (0..8).map(move |c| 10 * c + k))
            .map(|i| eight[i])
            .collect();
        assert!(cycles(&g, &interleaved, 10) <= 60);
    }

    #[test]
    fn divisions_share_one_divider() {
        let mut g = Graph::new();
        let order: Vec<Node> = (0..10)
            .map(|k| {
                let x = g.var(Arg::Q, k);
                g.recip(x)
            })
            .collect();
        assert_eq!(cycles(&g, &order, WINDOW), 9 * 4 + 14);
    }
}
