//! A scene built by hand for the generator's tests: a small chain with every primitive, force element
//! and load kind (the shipped scenes have no distance joint, damper or loads).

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
            redundant: Vec::new(),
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
            redundant: Vec::new(),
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
            redundant: Vec::new(),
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
