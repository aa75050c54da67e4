//! Small hand-built scenes and a deterministic random generator for the unit tests (the TOML parser
//! is not needed for them).

use model_spec::kinematics::{e_matrix, from_axis_angle, rotation};

use crate::model::Model;
use crate::reference::ReferenceModel;
use model_spec::{Body, BodyRef, Joint, JointKind, Primitive, Scene, Settings};
use nalgebra::{Matrix3, Vector3, Vector4};

/// Random draws for the tests from the crate's deterministic generator, so that the random states
/// are the same in every run.
pub struct Draws(crate::control::noise::Rng);

impl Draws {
    pub fn new(seed: u64) -> Self {
        Draws(crate::control::noise::Rng::new(seed))
    }

    /// Uniform in [−1, 1).
    pub fn symmetric(&mut self) -> f64 {
        self.0.symmetric()
    }

    pub fn vector3(&mut self) -> Vector3<f64> {
        Vector3::new(self.symmetric(), self.symmetric(), self.symmetric())
    }

    pub fn unit_parameters(&mut self) -> Vector4<f64> {
        Vector4::new(
            1.0 + self.symmetric().abs(),
            self.symmetric(),
            self.symmetric(),
            self.symmetric(),
        )
        .normalize()
    }

    /// `n` entries uniform in [−1, 1).
    pub fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.symmetric()).collect()
    }
}

/// A body with a full (non-diagonal, positive definite) inertia tensor.
pub fn body(name: &str, mass: f64, position: Vector3<f64>, orientation: Vector4<f64>) -> Body {
    let inertia = Matrix3::new(0.5, 0.04, -0.03, 0.04, 0.7, 0.05, -0.03, 0.05, 0.9) * mass;
    Body {
        name: name.to_string(),
        mass,
        inertia,
        position,
        orientation,
    }
}

/// A scene of `bodies` and `joints`, gravity 9.81 m/s² along −z, nothing else.
pub fn scene(bodies: Vec<Body>, joints: Vec<Joint>) -> Scene {
    Scene {
        name: "test".to_string(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        bodies,
        joints,
        springs: Vec::new(),
        actuators: Vec::new(),
        loads: Vec::new(),
        hexapod: None,
        settings: Settings::default(),
    }
}

/// One body on the ground held by a single dot-1 row between the ground's z axis and the body's,
/// the two aligned: the row is parallel to the normalization row, so the configuration is singular.
pub fn aligned_dot1_scene() -> Scene {
    let b = body("b", 1.0, Vector3::zeros(), Vector4::new(1.0, 0.0, 0.0, 0.0));
    let joint = Joint {
        name: "aligned".to_string(),
        kind: JointKind::Universal,
        body_i: BodyRef::Ground,
        body_j: BodyRef::Body(0),
        primitives: vec![Primitive::Dot1 {
            a_i: Vector3::z(),
            a_j: Vector3::z(),
        }],
        redundant: Vec::new(),
    };
    scene(vec![b], vec![joint])
}

/// The world point `w` in the frame of `body` at its initial pose.
pub fn local_point(bodies: &[Body], body: BodyRef, w: &Vector3<f64>) -> Vector3<f64> {
    match body {
        BodyRef::Ground => *w,
        BodyRef::Body(k) => rotation(&bodies[k].orientation).transpose() * (w - bodies[k].position),
    }
}

/// The world direction `w` in the frame of `body` at its initial pose.
pub fn local_vector(bodies: &[Body], body: BodyRef, w: &Vector3<f64>) -> Vector3<f64> {
    match body {
        BodyRef::Ground => *w,
        BodyRef::Body(k) => rotation(&bodies[k].orientation).transpose() * w,
    }
}

/// What a test joint is made of: a spec joint kind, or a lone dot-1 or dot-2 primitive.
#[derive(Clone, Copy, Debug)]
pub enum TestJoint {
    Kind(JointKind),
    Dot1,
    Dot2,
}

/// Every joint kind and the lone primitives.
pub const ALL_JOINTS: [TestJoint; 10] = [
    TestJoint::Kind(JointKind::Spherical),
    TestJoint::Kind(JointKind::Universal),
    TestJoint::Kind(JointKind::Cylindrical),
    TestJoint::Kind(JointKind::Revolute),
    TestJoint::Kind(JointKind::Translational),
    TestJoint::Kind(JointKind::Fixed),
    TestJoint::Kind(JointKind::Distance),
    TestJoint::Kind(JointKind::Planar),
    TestJoint::Dot1,
    TestJoint::Dot2,
];

/// A joint between `bi` and `bj`, assembled at their initial poses, at the world point `point` with
/// the world axis `axis` (the joint axis of cylindrical, revolute and translational joints; for a
/// distance joint the rod runs from `point` on `bi` to `point + axis` on `bj`).
pub fn joint(
    bodies: &[Body],
    name: &str,
    what: TestJoint,
    bi: BodyRef,
    bj: BodyRef,
    point: Vector3<f64>,
    axis: Vector3<f64>,
) -> Joint {
    let h = axis.normalize();
    let helper = if h.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let f = h.cross(&helper).normalize();
    let g = h.cross(&f);
    let vi = |w: &Vector3<f64>| local_vector(bodies, bi, w);
    let vj = |w: &Vector3<f64>| local_vector(bodies, bj, w);
    let sph = Primitive::Spherical {
        s_i: local_point(bodies, bi, &point),
        s_j: local_point(bodies, bj, &point),
    };
    let dot1 = |a: &Vector3<f64>, b: &Vector3<f64>| Primitive::Dot1 {
        a_i: vi(a),
        a_j: vj(b),
    };
    let dot2 = |a: &Vector3<f64>| Primitive::Dot2 {
        a_i: vi(a),
        s_i: local_point(bodies, bi, &point),
        s_j: local_point(bodies, bj, &point),
    };
    let cylindrical = vec![dot1(&f, &h), dot1(&g, &h), dot2(&f), dot2(&g)];
    let (kind, primitives) = match what {
        TestJoint::Kind(kind) => (
            kind,
            match kind {
                JointKind::Spherical => vec![sph],
                JointKind::Universal => vec![sph, dot1(&f, &g)],
                JointKind::Cylindrical => cylindrical,
                JointKind::Revolute => vec![sph, dot1(&f, &h), dot1(&g, &h)],
                JointKind::Translational => {
                    let mut p = cylindrical;
                    p.push(dot1(&f, &g));
                    p
                }
                JointKind::Fixed => vec![sph, dot1(&f, &g), dot1(&g, &h), dot1(&h, &f)],
                JointKind::Planar => vec![dot1(&f, &h), dot1(&g, &h), dot2(&h)],
                JointKind::Distance => vec![Primitive::Distance {
                    s_i: local_point(bodies, bi, &point),
                    s_j: local_point(bodies, bj, &(point + axis)),
                    length: axis.norm(),
                }],
            },
        ),
        TestJoint::Dot1 => (JointKind::Universal, vec![dot1(&f, &g)]),
        TestJoint::Dot2 => (JointKind::Cylindrical, vec![dot2(&f)]),
    };
    Joint {
        name: name.to_string(),
        kind,
        body_i: bi,
        body_j: bj,
        primitives,
        redundant: Vec::new(),
    }
}

/// Two tilted bodies and three joints of one type: ground–body 0, body 0–body 1, body 1–ground
/// (over-constrained for most types: for the kernel checks, not for dynamics).
pub fn chain_scene(what: TestJoint) -> Scene {
    let bodies = vec![
        body(
            "b0",
            2.0,
            Vector3::new(0.3, -0.2, 1.0),
            from_axis_angle(&Vector3::new(1.0, 2.0, 3.0).normalize(), 0.4),
        ),
        body(
            "b1",
            3.0,
            Vector3::new(-0.5, 0.4, 0.2),
            from_axis_angle(&Vector3::new(-2.0, 1.0, 0.5).normalize(), 1.1),
        ),
    ];
    let axis = Vector3::new(0.3, -0.4, 0.8);
    let joints = vec![
        joint(
            &bodies,
            "ground_b0",
            what,
            BodyRef::Ground,
            BodyRef::Body(0),
            Vector3::new(0.1, 0.0, 1.4),
            axis,
        ),
        joint(
            &bodies,
            "b0_b1",
            what,
            BodyRef::Body(0),
            BodyRef::Body(1),
            Vector3::new(-0.2, 0.1, 0.6),
            -axis,
        ),
        joint(
            &bodies,
            "b1_ground",
            what,
            BodyRef::Body(1),
            BodyRef::Ground,
            Vector3::new(-0.6, 0.5, -0.1),
            axis.cross(&Vector3::x()),
        ),
    ];
    scene(bodies, joints)
}

/// A state near the scene's initial pose but off the constraint manifold (Euler parameters not of
/// unit length), and a random velocity.
pub fn random_state(scene: &Scene, rng: &mut Draws) -> (Vec<f64>, Vec<f64>) {
    let mut q = scene.initial_coordinates();
    for (i, x) in q.iter_mut().enumerate() {
        *x += 0.1 * rng.symmetric();
        if i % 7 >= 3 {
            *x *= 1.0 + 0.1 * rng.symmetric().abs();
        }
    }
    let qd = rng.vec(q.len());
    (q, qd)
}

/// A body of mass 3 kg hanging 0.5 m below a spherical joint at the origin, tilted by `theta`
/// about the world x axis (a principal axis), spinning about it at `omega` rad/s.
pub fn pendulum(theta: f64, omega: f64) -> (ReferenceModel, Vec<f64>, Vec<f64>) {
    let arm = 0.5;
    let p = from_axis_angle(&Vector3::x(), theta);
    let mut hanging = body("bob", 3.0, Vector3::zeros(), p);
    hanging.inertia = Matrix3::from_diagonal(&Vector3::new(0.2, 0.3, 0.4));
    hanging.position = rotation(&p) * Vector3::new(0.0, 0.0, -arm);
    let joint = Joint {
        name: "pivot".to_string(),
        kind: JointKind::Spherical,
        body_i: BodyRef::Ground,
        body_j: BodyRef::Body(0),
        primitives: vec![Primitive::Spherical {
            s_i: Vector3::zeros(),
            s_j: Vector3::new(0.0, 0.0, arm),
        }],
        redundant: Vec::new(),
    };
    let rho = hanging.position;
    let w = Vector3::new(omega, 0.0, 0.0);
    let pd = 0.5 * e_matrix(&p).transpose() * w;
    let mut q = hanging.position.as_slice().to_vec();
    q.extend(p.iter());
    let mut qd = w.cross(&rho).as_slice().to_vec();
    qd.extend(pd.iter());
    (
        ReferenceModel::new(&scene(vec![hanging], vec![joint])),
        q,
        qd,
    )
}

/// Accelerations and multipliers of `model` at `(q, q̇)` with actuator forces `u` (panics if singular).
pub fn solve(model: &ReferenceModel, q: &[f64], qd: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (model.layout().coordinates(), model.layout().constraints());
    let mut forces = vec![0.0; n];
    model.applied_forces(q, qd, 0.0, u, &mut forces);
    let (mut qdd, mut lambda) = (vec![0.0; n], vec![0.0; m]);
    model
        .accelerations(q, qd, 0.0, &forces, &mut qdd, &mut lambda)
        .expect("regular system");
    (qdd, lambda)
}

/// The shipped fast-cabin scene of `docs/plant.md` (base, platform, 6 UCS legs, 12 cables, 6 actuators),
/// bodies in the order base, platform, upper1, lower1, …
pub fn fast_cabin() -> Scene {
    let path = model_spec::find_scene("fast-cabin").expect("fast-cabin is shipped");
    Scene::load(&path).expect("fast-cabin is valid")
}
