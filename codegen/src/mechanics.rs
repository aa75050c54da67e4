//! The multibody system of a scene as expressions: Φ(q) from the joints' primitives and the
//! Euler-parameter normalizations, Φ_q and γ by differentiating Φ, the mass blocks, the velocity
//! terms and the applied forces. Ground-fixed quantities are constants, so everything a scene does
//! not need folds away as the expressions are built.

use std::collections::BTreeSet;

use model_spec::{BodyRef, Load, Primitive, Scene};
use nalgebra::{Matrix3, Vector3};

use crate::expr::{Arg, Graph, Node, Var};

/// A body's pose and velocity as expressions (constants for the ground).
#[derive(Clone, Debug)]
pub struct Frame {
    /// Centre of mass, world frame.
    pub r: [Node; 3],
    /// Euler parameters.
    pub p: [Node; 4],
    /// Euler-parameter rates.
    pub pd: [Node; 4],
    /// The rotation matrix `A = E Gᵀ` (the polynomial, also off the unit sphere), row-major.
    pub a: [[Node; 3]; 3],
    /// `G(p)` of Eq. (A.5), row-major 3×4.
    pub g: [[Node; 4]; 3],
}

/// The symbolic system of one scene.
#[derive(Debug)]
pub struct System {
    /// The arena holding every expression below.
    pub graph: Graph,
    /// Number of coordinates `n`.
    pub coordinates: usize,
    /// Number of joint rows.
    pub joint_rows: usize,
    /// Per moving body: its frame.
    pub frames: Vec<Frame>,
    /// Φ, `m` entries: joint rows then one normalization per body.
    pub phi: Vec<Node>,
    /// The structurally non-zero entries of Φ_q, `(row, column, value)`, row-major.
    pub jacobian: Vec<(usize, usize, Node)>,
    /// γ, `m` entries.
    pub gamma: Vec<Node>,
    /// `4 Gᵀ J′ G`, 16 per body, row-major.
    pub mass_blocks: Vec<Node>,
    /// `8 Ġᵀ J′ Ġ p`, 4 per body.
    pub velocity_terms: Vec<Node>,
    /// Generalized applied forces, `n` entries.
    pub applied_forces: Vec<Node>,
}

/// The variables of argument `arg` for all coordinates.
pub fn vars(arg: Arg, n: usize) -> Vec<Var> {
    (0..n)
        .map(|i| Var {
            arg,
            index: i as u32,
        })
        .collect()
}

struct Builder<'s> {
    scene: &'s Scene,
    g: Graph,
    frames: Vec<Frame>,
    ground: Frame,
}

impl System {
    /// Builds the system of `scene`.
    pub fn new(scene: &Scene) -> Self {
        let mut b = Builder::new(scene);
        let n = scene.coordinates();
        let phi = b.constraints();
        let jacobian = b.jacobian(&phi);
        let gamma = b.gamma(&phi);
        let mass_blocks = b.mass_blocks();
        let velocity_terms = b.velocity_terms();
        let applied_forces = b.applied_forces();
        System {
            graph: b.g,
            coordinates: n,
            joint_rows: scene.joint_equations(),
            frames: b.frames,
            phi,
            jacobian,
            gamma,
            mass_blocks,
            velocity_terms,
            applied_forces,
        }
    }
}

impl<'s> Builder<'s> {
    fn new(scene: &'s Scene) -> Self {
        let mut g = Graph::new();
        let frames = (0..scene.bodies.len())
            .map(|body| {
                let r = std::array::from_fn(|k| g.var(Arg::Q, 7 * body + k));
                let p = std::array::from_fn(|k| g.var(Arg::Q, 7 * body + 3 + k));
                let pd = std::array::from_fn(|k| g.var(Arg::Qd, 7 * body + 3 + k));
                frame(&mut g, r, p, pd)
            })
            .collect();
        let zero = g.zero();
        let one = g.constant(1.0);
        let ground = frame(&mut g, [zero; 3], [one, zero, zero, zero], [zero; 4]);
        Builder {
            scene,
            g,
            frames,
            ground,
        }
    }

    fn frame(&self, body: BodyRef) -> &Frame {
        match body {
            BodyRef::Ground => &self.ground,
            BodyRef::Body(i) => &self.frames[i],
        }
    }

    /// `A s` for a constant body-frame vector `s`.
    fn rotate(&mut self, body: BodyRef, s: &Vector3<f64>) -> [Node; 3] {
        let a = self.frame(body).a;
        let s = s.map(|x| self.g.constant(x));
        std::array::from_fn(|row| self.g.dot(&a[row], s.as_slice()))
    }

    /// The world position `r + A s` of the body point `s`.
    fn point(&mut self, body: BodyRef, s: &Vector3<f64>) -> [Node; 3] {
        let r = self.frame(body).r;
        let a_s = self.rotate(body, s);
        std::array::from_fn(|k| self.g.add(r[k], a_s[k]))
    }

    fn difference(&mut self, a: [Node; 3], b: [Node; 3]) -> [Node; 3] {
        std::array::from_fn(|k| self.g.sub(a[k], b[k]))
    }

    /// Φ: the joint rows (without the rows validation found redundant) then the normalizations.
    fn constraints(&mut self) -> Vec<Node> {
        let scene = self.scene;
        let mut phi = Vec::with_capacity(scene.constraint_equations());
        let mut written = Vec::new();
        for joint in &scene.joints {
            self.g.mark();
            let (bi, bj) = (joint.body_i, joint.body_j);
            written.clear();
            for prim in &joint.primitives {
                match prim {
                    Primitive::Dot1 { a_i, a_j } => {
                        let ai = self.rotate(bi, a_i);
                        let aj = self.rotate(bj, a_j);
                        written.push(self.g.dot(&ai, &aj));
                    }
                    Primitive::Dot2 { a_i, s_i, s_j } => {
                        let ai = self.rotate(bi, a_i);
                        let d = self.separation(bi, s_i, bj, s_j);
                        written.push(self.g.dot(&ai, &d));
                    }
                    Primitive::Spherical { s_i, s_j } => {
                        written.extend(self.separation(bi, s_i, bj, s_j));
                    }
                    Primitive::Distance { s_i, s_j, length } => {
                        let d = self.separation(bi, s_i, bj, s_j);
                        let dd = self.g.dot(&d, &d);
                        let l2 = self.g.constant(length * length);
                        written.push(self.g.sub(dd, l2));
                    }
                }
            }
            phi.extend(
                written
                    .iter()
                    .enumerate()
                    .filter(|(row, _)| joint.keeps(*row))
                    .map(|(_, &node)| node),
            );
        }
        for body in 0..scene.bodies.len() {
            self.g.mark();
            let p = self.frames[body].p;
            let pp = self.g.dot(&p, &p);
            let one = self.g.constant(1.0);
            phi.push(self.g.sub(pp, one));
        }
        phi
    }

    /// `d_ij = r_j + A_j s_j − r_i − A_i s_i`.
    fn separation(
        &mut self,
        bi: BodyRef,
        s_i: &Vector3<f64>,
        bj: BodyRef,
        s_j: &Vector3<f64>,
    ) -> [Node; 3] {
        let pj = self.point(bj, s_j);
        let pi = self.point(bi, s_i);
        self.difference(pj, pi)
    }

    /// The first row of each joint and each normalization row: where the derivatives of another
    /// instance start (see [`Graph::mark`]).
    fn instance_rows(&self) -> BTreeSet<usize> {
        let scene = self.scene;
        let mut starts = BTreeSet::new();
        let mut row = 0;
        for joint in &scene.joints {
            starts.insert(row);
            row += joint.equations();
        }
        starts.extend(row..row + scene.bodies.len());
        starts
    }

    fn jacobian(&mut self, phi: &[Node]) -> Vec<(usize, usize, Node)> {
        let q = vars(Arg::Q, self.scene.coordinates());
        let mut entries = Vec::new();
        let starts = self.instance_rows();
        for (row, &f) in phi.iter().enumerate() {
            if starts.contains(&row) {
                self.g.mark();
            }
            for (col, &var) in q.iter().enumerate() {
                let d = self.g.derivative(f, var);
                if !self.g.is_zero(d) {
                    entries.push((row, col, d));
                }
            }
        }
        entries
    }

    /// γ = −(Φ_q q̇)_q q̇, by differentiation: the second total time derivative
    /// of Φ along the motion with `q̈ = 0` (forward mode, see [`Graph::time_derivative`]), which is
    /// that expression term by term and costs a small multiple of Φ instead of a Hessian.
    fn gamma(&mut self, phi: &[Node]) -> Vec<Node> {
        let starts = self.instance_rows();
        phi.iter()
            .enumerate()
            .map(|(row, &f)| {
                if starts.contains(&row) {
                    self.g.mark();
                }
                let rate = self.g.time_derivative(f);
                let acceleration = self.g.time_derivative(rate);
                self.g.neg(acceleration)
            })
            .collect()
    }

    fn mass_blocks(&mut self) -> Vec<Node> {
        let mut out = Vec::with_capacity(16 * self.frames.len());
        for (body, spec) in self.scene.bodies.iter().enumerate() {
            let g = self.frames[body].g;
            let jg = self.const_times(&(spec.inertia * 4.0), &g);
            let mut block = [[self.g.zero(); 4]; 4];
            for a in 0..4 {
                for b in a..4 {
                    let column_a: Vec<Node> = (0..3).map(|k| g[k][a]).collect();
                    let column_b: Vec<Node> = (0..3).map(|k| jg[k][b]).collect();
                    block[a][b] = self.g.dot(&column_a, &column_b);
                    block[b][a] = block[a][b];
                }
            }
            out.extend(block.iter().flatten());
        }
        out
    }

    /// `C X` for a constant 3×3 `C` and a 3×4 `X`.
    fn const_times(&mut self, c: &Matrix3<f64>, x: &[[Node; 4]; 3]) -> [[Node; 4]; 3] {
        let c: Vec<Node> = c.iter().map(|&v| self.g.constant(v)).collect(); // column-major
        std::array::from_fn(|row| {
            std::array::from_fn(|col| {
                let c_row = [c[row], c[row + 3], c[row + 6]];
                let x_col = [x[0][col], x[1][col], x[2][col]];
                self.g.dot(&c_row, &x_col)
            })
        })
    }

    fn velocity_terms(&mut self) -> Vec<Node> {
        let mut out = Vec::with_capacity(4 * self.frames.len());
        for (body, spec) in self.scene.bodies.iter().enumerate() {
            let Frame { p, pd, .. } = self.frames[body];
            let gd = g_matrix(&mut self.g, pd);
            let gd_p: [Node; 3] = std::array::from_fn(|k| self.g.dot(&gd[k], &p));
            let w = self.const_vec(&(spec.inertia * 8.0), gd_p);
            out.extend(transpose_times(&mut self.g, &gd, w));
        }
        out
    }

    /// `C v` for a constant 3×3 `C`.
    fn const_vec(&mut self, c: &Matrix3<f64>, v: [Node; 3]) -> [Node; 3] {
        std::array::from_fn(|row| {
            let c_row = [row, row + 3, row + 6].map(|i| self.g.constant(c[i]));
            self.g.dot(&c_row, &v)
        })
    }

    fn applied_forces(&mut self) -> Vec<Node> {
        let scene = self.scene;
        let zero = self.g.zero();
        let mut force = vec![[zero; 3]; scene.bodies.len()];
        let mut torque = vec![[zero; 3]; scene.bodies.len()]; // body frame
        for (body, spec) in scene.bodies.iter().enumerate() {
            force[body] = (spec.mass * scene.gravity)
                .map(|x| self.g.constant(x))
                .into();
        }
        for load in &scene.loads {
            match load {
                Load::Force {
                    body,
                    point,
                    force: f,
                    ..
                } => {
                    let f = f.map(|x| self.g.constant(x)).into();
                    self.apply(&mut force, &mut torque, BodyRef::Body(*body), point, f, 1.0);
                }
                Load::Torque {
                    body, torque: n, ..
                } => {
                    let n = n.map(|x| self.g.constant(x)).into();
                    let n_body = self.in_body_frame(*body, n);
                    add_to(&mut self.g, &mut torque[*body], n_body);
                }
            }
        }
        for spring in &scene.springs {
            let pi = self.point(spring.body_i, &spring.point_i);
            let pj = self.point(spring.body_j, &spring.point_j);
            let d = self.difference(pj, pi);
            let dd = self.g.dot(&d, &d);
            let l = self.g.sqrt(dd);
            let d_rate: [Node; 3] = std::array::from_fn(|k| self.g.time_derivative(d[k]));
            let d_dot_rate = self.g.dot(&d, &d_rate);
            let l_rate = self.g.div(d_dot_rate, l);
            let k = self.g.constant(spring.stiffness);
            let c = self.g.constant(spring.damping);
            let l0 = self.g.constant(spring.rest_length);
            let stretch = self.g.sub(l, l0);
            let elastic = self.g.mul(k, stretch);
            let viscous = self.g.mul(c, l_rate);
            let mut tension = self.g.add(elastic, viscous);
            if spring.tension_only {
                tension = self.g.max(tension, zero);
            }
            let per_length = self.g.div(tension, l);
            let f: [Node; 3] = std::array::from_fn(|k| self.g.mul(d[k], per_length));
            self.apply(
                &mut force,
                &mut torque,
                spring.body_i,
                &spring.point_i,
                f,
                1.0,
            );
            self.apply(
                &mut force,
                &mut torque,
                spring.body_j,
                &spring.point_j,
                f,
                -1.0,
            );
        }
        for (k, actuator) in scene.actuators.iter().enumerate() {
            let pi = self.point(actuator.body_i, &actuator.point_i);
            let pj = self.point(actuator.body_j, &actuator.point_j);
            let d = self.difference(pi, pj);
            let dd = self.g.dot(&d, &d);
            let l = self.g.sqrt(dd);
            let u = self.g.var(Arg::U, k);
            let per_length = self.g.div(u, l);
            let f: [Node; 3] = std::array::from_fn(|k| self.g.mul(d[k], per_length));
            self.apply(
                &mut force,
                &mut torque,
                actuator.body_i,
                &actuator.point_i,
                f,
                1.0,
            );
            self.apply(
                &mut force,
                &mut torque,
                actuator.body_j,
                &actuator.point_j,
                f,
                -1.0,
            );
        }
        let mut out = Vec::with_capacity(scene.coordinates());
        for (body, (f, n)) in force.iter().zip(&torque).enumerate() {
            out.extend(f);
            // 2 Gᵀ n′
            let g = self.frames[body].g;
            let n2 = n.map(|x| {
                let two = self.g.constant(2.0);
                self.g.mul(x, two)
            });
            out.extend(transpose_times(&mut self.g, &g, n2));
        }
        out
    }

    /// `Aᵀ v` of a moving body: a world vector in its frame.
    fn in_body_frame(&mut self, body: usize, v: [Node; 3]) -> [Node; 3] {
        let a = self.frames[body].a;
        std::array::from_fn(|col| {
            let a_col = [a[0][col], a[1][col], a[2][col]];
            self.g.dot(&a_col, &v)
        })
    }

    /// Adds `sign · f` (world) at the body point `s` to the body's force and body-frame torque
    /// `s × Aᵀ f` (nothing for the ground).
    fn apply(
        &mut self,
        force: &mut [[Node; 3]],
        torque: &mut [[Node; 3]],
        body: BodyRef,
        s: &Vector3<f64>,
        f: [Node; 3],
        sign: f64,
    ) {
        let BodyRef::Body(body) = body else {
            return;
        };
        let f = if sign < 0.0 {
            f.map(|x| self.g.neg(x))
        } else {
            f
        };
        add_to(&mut self.g, &mut force[body], f);
        let f_body = self.in_body_frame(body, f);
        let s = s.map(|x| self.g.constant(x));
        let n = cross(&mut self.g, [s[0], s[1], s[2]], f_body);
        add_to(&mut self.g, &mut torque[body], n);
    }
}

fn add_to(g: &mut Graph, acc: &mut [Node; 3], v: [Node; 3]) {
    for k in 0..3 {
        acc[k] = g.add(acc[k], v[k]);
    }
}

fn cross(g: &mut Graph, a: [Node; 3], b: [Node; 3]) -> [Node; 3] {
    std::array::from_fn(|k| {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let x = g.mul(a[i], b[j]);
        let y = g.mul(a[j], b[i]);
        g.sub(x, y)
    })
}

/// `Mᵀ v` for a 3×4 `M`: 4 entries.
pub fn transpose_times(g: &mut Graph, m: &[[Node; 4]; 3], v: [Node; 3]) -> [Node; 4] {
    std::array::from_fn(|col| {
        let m_col = [m[0][col], m[1][col], m[2][col]];
        g.dot(&m_col, &v)
    })
}

/// `G(p)` of Eq. (A.5), row-major 3×4.
pub fn g_matrix(g: &mut Graph, p: [Node; 4]) -> [[Node; 4]; 3] {
    let [e0, e1, e2, e3] = p;
    let n = |g: &mut Graph, x| g.neg(x);
    [
        [n(g, e1), e0, e3, n(g, e2)],
        [n(g, e2), n(g, e3), e0, e1],
        [n(g, e3), e2, n(g, e1), e0],
    ]
}

/// `E(p)` of Eq. (A.4), row-major 3×4.
fn e_matrix(g: &mut Graph, p: [Node; 4]) -> [[Node; 4]; 3] {
    let [e0, e1, e2, e3] = p;
    let n = |g: &mut Graph, x| g.neg(x);
    [
        [n(g, e1), e0, n(g, e3), e2],
        [n(g, e2), e3, e0, n(g, e1)],
        [n(g, e3), n(g, e2), e1, e0],
    ]
}

fn frame(g: &mut Graph, r: [Node; 3], p: [Node; 4], pd: [Node; 4]) -> Frame {
    let e = e_matrix(g, p);
    let gm = g_matrix(g, p);
    let a = std::array::from_fn(|row| std::array::from_fn(|col| g.dot(&e[row], &gm[col])));
    Frame { r, p, pd, a, g: gm }
}
