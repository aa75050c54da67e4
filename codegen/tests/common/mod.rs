//! Scenes built by hand for the generator's tests (independent of the TOML parser): a small chain
//! with every primitive and force element, and the fast-cabin hexapod of SCENE.md.

#![allow(dead_code)]

use model_spec::kinematics::{rotation, z_onto};
use model_spec::{
    Actuator, Body, BodyRef, Joint, JointKind, Load, Primitive, Scene, Settings, Spring,
};
use nalgebra::{Matrix3, Vector3, Vector4};

fn body(name: &str, mass: f64, j: [f64; 3], position: Vector3<f64>, p: Vector4<f64>) -> Body {
    Body {
        name: name.into(),
        mass,
        inertia: Matrix3::from_diagonal(&Vector3::from(j)),
        position,
        orientation: p,
    }
}

/// Three bodies: a spherical joint to ground, a revolute-like pair (dot-1, dot-2), a distance rod,
/// a cable, a damper, an actuator and both kinds of load.
pub fn chain(gravity: Vector3<f64>) -> Scene {
    let p1 = Vector4::new(0.9, 0.1, -0.2, 0.3).normalize();
    let p2 = Vector4::new(0.8, -0.3, 0.1, 0.2).normalize();
    let p3 = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let mut inertia = Matrix3::from_diagonal(&Vector3::new(2.0, 3.0, 4.0));
    inertia[(0, 1)] = 0.3;
    inertia[(1, 0)] = 0.3;
    let mut b1 = body("b1", 5.0, [1.0, 1.5, 0.7], Vector3::new(0.0, 0.0, -1.0), p1);
    b1.inertia = inertia;
    let b2 = body("b2", 2.0, [0.2, 0.3, 0.1], Vector3::new(0.5, 0.2, -2.0), p2);
    let b3 = body(
        "b3",
        1.0,
        [0.05, 0.05, 0.02],
        Vector3::new(1.0, 0.0, -2.5),
        p3,
    );
    let v = Vector3::new;
    let joints = vec![
        Joint {
            name: "S0".into(),
            kind: JointKind::Spherical,
            body_i: BodyRef::Ground,
            body_j: BodyRef::Body(0),
            primitives: vec![Primitive::Spherical {
                s_i: v(0.0, 0.0, 0.0),
                s_j: v(0.1, 0.2, 1.0),
            }],
        },
        Joint {
            name: "R1".into(),
            kind: JointKind::Revolute,
            body_i: BodyRef::Body(0),
            body_j: BodyRef::Body(1),
            primitives: vec![
                Primitive::Spherical {
                    s_i: v(0.3, -0.1, -0.5),
                    s_j: v(0.0, 0.2, 0.4),
                },
                Primitive::Dot1 {
                    a_i: v(1.0, 0.0, 0.0),
                    a_j: v(0.0, 0.0, 1.0),
                },
                Primitive::Dot2 {
                    a_i: v(0.0, 1.0, 0.0),
                    s_i: v(0.1, 0.0, 0.0),
                    s_j: v(0.0, 0.3, 0.0),
                },
            ],
        },
        Joint {
            name: "D2".into(),
            kind: JointKind::Distance,
            body_i: BodyRef::Body(1),
            body_j: BodyRef::Body(2),
            primitives: vec![Primitive::Distance {
                s_i: v(0.1, 0.1, -0.3),
                s_j: v(0.0, 0.0, 0.2),
                length: 0.8,
            }],
        },
    ];
    let springs = vec![
        Spring {
            name: "cable".into(),
            body_i: BodyRef::Ground,
            point_i: v(3.0, 1.0, 2.0),
            body_j: BodyRef::Body(2),
            point_j: v(0.1, 0.0, 0.0),
            stiffness: 100.0,
            damping: 3.0,
            rest_length: 4.0,
            tension_only: true,
        },
        Spring {
            name: "damper".into(),
            body_i: BodyRef::Body(0),
            point_i: v(0.0, 0.1, 0.0),
            body_j: BodyRef::Body(2),
            point_j: v(0.0, 0.0, -0.1),
            stiffness: 10.0,
            damping: 1.5,
            rest_length: 1.0,
            tension_only: false,
        },
    ];
    let actuators = vec![Actuator {
        name: "act".into(),
        body_i: BodyRef::Body(0),
        point_i: v(0.2, 0.0, 0.0),
        body_j: BodyRef::Body(1),
        point_j: v(0.0, -0.1, 0.1),
    }];
    let loads = vec![
        Load::Force {
            name: "push".into(),
            body: 1,
            point: v(0.1, 0.2, 0.3),
            force: v(1.0, -2.0, 0.5),
        },
        Load::Torque {
            name: "twist".into(),
            body: 2,
            torque: v(0.3, 0.0, -0.2),
        },
    ];
    Scene {
        name: "chain".into(),
        gravity,
        bodies: vec![b1, b2, b3],
        joints,
        springs,
        actuators,
        loads,
        hexapod: None,
        settings: Settings::default(),
    }
}

/// The fast-cabin plant of SCENE.md (base radius 4.9 m, platform radius 1.8 m), or its base welded
/// to the ground and without cables (`rigid_base`).
pub fn fast_cabin(base_radius: f64, rigid_base: bool) -> Scene {
    let deg = std::f64::consts::PI / 180.0;
    let base_angles = [-15.0, 15.0, 105.0, 135.0, 225.0, 255.0];
    let platform_angles = [-45.0, 45.0, 75.0, 165.0, 195.0, 285.0];
    let platform_z = -7.0;
    let identity = Vector4::new(1.0, 0.0, 0.0, 0.0);
    let mut bodies = Vec::new();
    let base = if rigid_base {
        BodyRef::Ground
    } else {
        bodies.push(body(
            "base",
            46_300.0,
            [266_688.0, 266_688.0, 533_376.0],
            Vector3::zeros(),
            identity,
        ));
        BodyRef::Body(0)
    };
    let platform = bodies.len();
    bodies.push(body(
        "platform",
        4_600.0,
        [2_944.0, 2_944.0, 5_888.0],
        Vector3::new(0.0, 0.0, platform_z),
        identity,
    ));
    let mut joints = Vec::new();
    let mut actuators = Vec::new();
    for leg in 0..6 {
        let (sa, ca) = (base_angles[leg] * deg).sin_cos();
        let (sb, cb) = (platform_angles[leg] * deg).sin_cos();
        let a = Vector3::new(base_radius * ca, base_radius * sa, 0.0);
        let b = Vector3::new(1.8 * cb, 1.8 * sb, 0.0);
        let b_world = b + Vector3::new(0.0, 0.0, platform_z);
        let d = (a - b_world).normalize();
        let p = z_onto(&d);
        let rot = rotation(&p);
        let upper = bodies.len();
        bodies.push(body(
            &format!("upper{}", leg + 1),
            500.0,
            [625.0, 625.0, 2.5],
            a - 2.0 * d,
            p,
        ));
        let lower = bodies.len();
        bodies.push(body(
            &format!("lower{}", leg + 1),
            20.0,
            [5.0, 5.0, 0.5],
            b_world + 0.2 * d,
            p,
        ));
        let h1 = Vector3::z().cross(&d).normalize();
        let h2 = rot.transpose() * d.cross(&h1);
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        let top = Vector3::new(0.0, 0.0, 2.0);
        let bottom = Vector3::new(0.0, 0.0, -0.2);
        joints.push(Joint {
            name: format!("U{}", leg + 1),
            kind: JointKind::Universal,
            body_i: base,
            body_j: BodyRef::Body(upper),
            primitives: vec![
                Primitive::Spherical { s_i: a, s_j: top },
                Primitive::Dot1 { a_i: h1, a_j: h2 },
            ],
        });
        joints.push(Joint {
            name: format!("C{}", leg + 1),
            kind: JointKind::Cylindrical,
            body_i: BodyRef::Body(upper),
            body_j: BodyRef::Body(lower),
            primitives: vec![
                Primitive::Dot1 { a_i: x, a_j: z },
                Primitive::Dot1 { a_i: y, a_j: z },
                Primitive::Dot2 {
                    a_i: x,
                    s_i: Vector3::zeros(),
                    s_j: Vector3::zeros(),
                },
                Primitive::Dot2 {
                    a_i: y,
                    s_i: Vector3::zeros(),
                    s_j: Vector3::zeros(),
                },
            ],
        });
        joints.push(Joint {
            name: format!("S{}", leg + 1),
            kind: JointKind::Spherical,
            body_i: BodyRef::Body(lower),
            body_j: BodyRef::Body(platform),
            primitives: vec![Primitive::Spherical {
                s_i: bottom,
                s_j: b,
            }],
        });
        actuators.push(Actuator {
            name: format!("leg{}", leg + 1),
            body_i: BodyRef::Body(upper),
            point_i: top,
            body_j: BodyRef::Body(lower),
            point_j: bottom,
        });
    }
    let mut springs = Vec::new();
    if !rigid_base {
        let corners = [(7.5, 4.0), (-7.5, 4.0), (-7.5, -4.0), (7.5, -4.0)];
        let mut k = 0;
        let mut cable =
            |corner: (f64, f64), azimuth: f64, elevation: f64, length: f64, rest: f64| {
                k += 1;
                let point = Vector3::new(corner.0, corner.1, 0.0);
                let (sa, ca) = (azimuth * deg).sin_cos();
                let (se, ce) = (elevation * deg).sin_cos();
                springs.push(Spring {
                    name: format!("cable{k}"),
                    body_i: BodyRef::Ground,
                    point_i: point + length * Vector3::new(ce * ca, ce * sa, se),
                    body_j: base,
                    point_j: point,
                    stiffness: 20_000.0,
                    damping: 1_591.5,
                    rest_length: rest,
                    tension_only: true,
                });
            };
        for (c, corner) in corners.iter().enumerate() {
            let dir = 45.0 + 90.0 * c as f64;
            cable(*corner, dir - 22.5, 30.0, 300.0, 291.210734);
            cable(*corner, dir + 22.5, 30.0, 300.0, 291.210734);
        }
        for (c, corner) in corners.iter().enumerate() {
            cable(*corner, 45.0 + 90.0 * c as f64, -60.0, 150.0, 147.5);
        }
    }
    Scene {
        name: if rigid_base {
            "rigid-base".into()
        } else {
            "fast-cabin".into()
        },
        gravity: Vector3::new(0.0, 0.0, -9.81),
        bodies,
        joints,
        springs,
        actuators,
        loads: Vec::new(),
        hexapod: None,
        settings: Settings::default(),
    }
}
