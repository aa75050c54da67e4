//! The generated file of one scene: metadata constants, the kernels and a `KERNELS` table, as the
//! `generated` crate includes it (inside `mod <scene>`, beside `Kernels`, `OpCount` and `Singular`).

use model_spec::Scene;
use proc_macro2::TokenStream;
use quote::quote;

use crate::emit::{emit_kernel, float_literal, format_file, index, Kernel};
use crate::expr::{Arg, OpCounts};
use crate::mechanics::System;
use crate::solve::Solve;

/// The generated source of a scene and what it costs.
#[derive(Clone, Debug)]
pub struct Generated {
    /// Scene name, e.g. `fast-cabin`.
    pub scene: String,
    /// Module and file name, e.g. `fast_cabin`.
    pub module: String,
    /// The formatted Rust source, starting with the `// @generated` header.
    pub source: String,
    /// Operation counts per kernel, in emission order.
    pub op_counts: Vec<(String, OpCounts)>,
}

/// The module name of a scene: lower case, `_` for anything not alphanumeric, and a `scene_` prefix
/// when it would not start with a letter (`fast-cabin` → `fast_cabin`).
pub fn module_name(scene: &str) -> String {
    let name: String = scene
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if name.starts_with(|c: char| c.is_ascii_lowercase()) {
        name
    } else {
        format!("scene_{name}")
    }
}

/// Generates the kernels of `scene`; `spec` names the spec file in the header.
pub fn generate(scene: &Scene, spec: &str) -> Generated {
    let mut system = System::new(scene);
    let solve = Solve::new(scene, &mut system);
    let n = scene.coordinates();
    let (q, qd, t, u, forces) = (
        (Arg::Q, n),
        (Arg::Qd, n),
        (Arg::T, 1),
        (Arg::U, scene.actuators.len()),
        (Arg::Forces, n),
    );
    let kernel =
        |name: &str, doc: &str, inputs: Vec<(Arg, usize)>, outputs: Vec<(&str, Vec<_>)>| Kernel {
            name: name.into(),
            doc: format!(" {doc}"),
            inputs,
            outputs: outputs
                .into_iter()
                .map(|(name, values)| (name.to_string(), values))
                .collect(),
            guards: Vec::new(),
            fallible: false,
        };
    let jacobian_values: Vec<_> = system.jacobian.iter().map(|e| e.2).collect();
    let mut kernels = vec![
        kernel(
            "constraints",
            "Φ(q, t): joint rows, then `pᵀp − 1` per body.",
            vec![q, t],
            vec![("out", system.phi.clone())],
        ),
        kernel(
            "jacobian",
            "Φ_q(q, t) at the entries `(JACOBIAN_ROWS[k], JACOBIAN_COLS[k])`.",
            vec![q, t],
            vec![("values", jacobian_values)],
        ),
        kernel(
            "gamma",
            "γ(q, q̇, t) = −(Φ_q q̇)_q q̇ − 2 Φ_qt q̇ − Φ_tt.",
            vec![q, qd, t],
            vec![("out", system.gamma.clone())],
        ),
        kernel(
            "mass_blocks",
            "`4 Gᵀ J′ G` per body, row-major 4×4.",
            vec![q],
            vec![("out", system.mass_blocks.clone())],
        ),
        kernel(
            "velocity_terms",
            "`8 Ġᵀ J′ Ġ p` per body.",
            vec![q, qd],
            vec![("out", system.velocity_terms.clone())],
        ),
        kernel(
            "applied_forces",
            "Generalized applied forces: gravity, springs, actuator forces `u` (N), constant loads.",
            vec![q, qd, t, u],
            vec![("out", system.applied_forces.clone())],
        ),
    ];
    let mut accelerations = kernel(
        "accelerations",
        "Solves Eq. (3) for `q̈` and `λ, λᵖ` given the generalized applied forces (velocity terms are \
         added here). Structured: per-body elimination, then the sparse `L D Lᵀ` of the joint-row \
         Schur complement in the order `ELIMINATION_ORDER`. A pivot below its threshold returns the \
         constraint row.",
        vec![q, qd, t, forces],
        vec![("qdd", solve.qdd.clone()), ("lambda", solve.lambda.clone())],
    );
    accelerations.guards = solve.guards.clone();
    accelerations.fallible = true;
    kernels.push(accelerations);

    let mut functions = Vec::new();
    let mut op_counts = Vec::new();
    for kernel in &kernels {
        let (tokens, counts) = emit_kernel(&system.graph, kernel);
        functions.push(tokens);
        op_counts.push((kernel.name.clone(), counts));
    }
    let metadata = metadata(scene, &system, &solve, &op_counts);
    let tokens = quote! {
        use super::{Kernels, OpCount, Singular};
        #metadata
        #(#functions)*
        /// The kernels and metadata of this scene.
        pub static KERNELS: Kernels = Kernels {
            name: NAME,
            coordinates: COORDINATES,
            constraint_rows: CONSTRAINT_ROWS,
            joint_rows: JOINT_ROWS,
            body_names: BODY_NAMES,
            body_masses: BODY_MASSES,
            coordinate_names: COORDINATE_NAMES,
            constraint_names: CONSTRAINT_NAMES,
            joint_names: JOINT_NAMES,
            joint_row_ranges: JOINT_ROW_RANGES,
            actuator_names: ACTUATOR_NAMES,
            jacobian_rows: JACOBIAN_ROWS,
            jacobian_cols: JACOBIAN_COLS,
            op_counts: OP_COUNTS,
            constraints,
            jacobian,
            gamma,
            mass_blocks,
            velocity_terms,
            applied_forces,
            accelerations,
        };
    };
    let header = format!("// @generated by codegen from {spec}\n\n");
    Generated {
        scene: scene.name.clone(),
        module: module_name(&scene.name),
        source: header + &format_file(tokens),
        op_counts,
    }
}

fn metadata(
    scene: &Scene,
    system: &System,
    solve: &Solve,
    op_counts: &[(String, OpCounts)],
) -> TokenStream {
    let strings = |names: Vec<String>| quote! { &[#(#names),*] };
    let indices = |values: Vec<usize>| {
        let values = values.into_iter().map(index);
        quote! { &[#(#values),*] }
    };
    let name = &scene.name;
    let n = index(scene.coordinates());
    let m = index(scene.constraint_equations());
    let rows = index(scene.joint_equations());
    let body_names = strings(scene.bodies.iter().map(|b| b.name.clone()).collect());
    let masses = scene.bodies.iter().map(|b| float_literal(b.mass));
    let coordinate_names = strings(scene.coordinate_names());
    let constraint_names = strings(scene.constraint_names());
    let joint_names = strings(scene.joints.iter().map(|j| j.name.clone()).collect());
    let mut start = 0;
    let ranges = scene.joints.iter().map(|j| {
        let (a, b) = (index(start), index(start + j.equations()));
        start += j.equations();
        quote! { (#a, #b) }
    });
    let ranges: Vec<TokenStream> = ranges.collect();
    let actuator_names = strings(scene.actuators.iter().map(|a| a.name.clone()).collect());
    let jac_rows = indices(system.jacobian.iter().map(|e| e.0).collect());
    let jac_cols = indices(system.jacobian.iter().map(|e| e.1).collect());
    let nnz = index(system.jacobian.len());
    let order = indices(solve.order.clone());
    let (s_nonzeros, l_nonzeros) = (index(solve.nonzeros.0), index(solve.nonzeros.1));
    let counts = op_counts.iter().map(|(kernel, c)| {
        let (adds, muls, divs, sqrts) =
            (index(c.adds), index(c.muls), index(c.divs), index(c.sqrts));
        quote! { OpCount { kernel: #kernel, adds: #adds, muls: #muls, divs: #divs, sqrts: #sqrts } }
    });
    quote! {
        /// Scene name.
        pub const NAME: &str = #name;
        /// Number of coordinates `n` (7 per moving body).
        pub const COORDINATES: usize = #n;
        /// Number of constraint rows `m` (joint rows, then one normalization per body).
        pub const CONSTRAINT_ROWS: usize = #m;
        /// Number of joint rows.
        pub const JOINT_ROWS: usize = #rows;
        /// Moving bodies in coordinate order.
        pub const BODY_NAMES: &[&str] = #body_names;
        /// Body masses, kg.
        pub const BODY_MASSES: &[f64] = &[#(#masses),*];
        /// Coordinate names.
        pub const COORDINATE_NAMES: &[&str] = #coordinate_names;
        /// Constraint row names.
        pub const CONSTRAINT_NAMES: &[&str] = #constraint_names;
        /// Joint names in row order.
        pub const JOINT_NAMES: &[&str] = #joint_names;
        /// Rows `start..end` of each joint.
        pub const JOINT_ROW_RANGES: &[(usize, usize)] = &[#(#ranges),*];
        /// Actuator names, in the order of `u`.
        pub const ACTUATOR_NAMES: &[&str] = #actuator_names;
        /// Number of structurally non-zero entries of Φ_q.
        pub const JACOBIAN_NONZEROS: usize = #nnz;
        /// Row of each value `jacobian` writes.
        pub const JACOBIAN_ROWS: &[usize] = #jac_rows;
        /// Column of each value `jacobian` writes.
        pub const JACOBIAN_COLS: &[usize] = #jac_cols;
        /// Joint rows in the (minimum-degree) order `accelerations` eliminates them.
        pub const ELIMINATION_ORDER: &[usize] = #order;
        /// Non-zeros of the lower triangle of the Schur complement `S`, before and after fill.
        pub const SCHUR_NONZEROS: (usize, usize) = (#s_nonzeros, #l_nonzeros);
        /// Floating-point operations of each kernel.
        pub const OP_COUNTS: &[OpCount] = &[#(#counts),*];
    }
}
