use super::*;

#[test]
fn frames_take_the_first_sample_at_or_after_each_frame_time_and_the_last() {
    let t: Vec<f64> = (0..=50).map(|k| 0.02 * k as f64).collect();
    let picked = frame_samples(&t, 25.0);
    assert_eq!(picked.len(), 26);
    assert!(picked.iter().zip(0..).all(|(&i, k)| i == 2 * k));
    // a last sample off the frame grid is kept
    let t = [0.0, 0.02, 0.04, 0.05];
    assert_eq!(frame_samples(&t, 25.0), vec![0, 2, 3]);
}

#[test]
fn the_default_magnification_is_1_2_or_5_times_a_power_of_ten() {
    let body = |position: [f64; 3]| BodyData {
        name: "b".to_string(),
        position,
        rotation: [0.0; 3],
        shape: Shape::Sphere { radius: 0.5 },
    };
    let bodies = [body([0.0; 3]), body([9.0, 0.0, 0.0])];
    let still = BodyPose {
        position: Vector3::zeros(),
        orientation: nalgebra::Rotation3::identity(),
    };
    let moved = |x: f64| BodyPose {
        position: Vector3::new(x, 0.0, 0.0),
        ..still
    };
    // size: the diagonal of 10 × 1 × 1 m; the largest displacement 3 mm → 0.1 size / 3 mm ≈ 335
    let poses = vec![vec![still, moved(0.003)], vec![still, still]];
    assert_eq!(default_magnify(&bodies, &poses), 200.0);
    // motion larger than a tenth of the size: true scale
    let poses = vec![vec![still, moved(3.0)], vec![still, still]];
    assert_eq!(default_magnify(&bodies, &poses), 1.0);
    let poses = vec![vec![still, still], vec![still, still]];
    assert_eq!(default_magnify(&bodies, &poses), 1.0);
}

fn shipped(name: &str) -> Scene {
    Scene::load(&model_spec::find_scene(name).unwrap()).unwrap()
}

fn cylinder(shape: &Shape) -> ([f64; 3], [f64; 3], f64) {
    match shape {
        Shape::Cylinder { from, to, radius } => (*from, *to, *radius),
        other => panic!("not a cylinder: {other:?}"),
    }
}

#[test]
fn fast_cabin_is_drawn_as_a_box_a_disc_and_telescoping_legs() {
    let scene = shipped("fast-cabin");
    let h = scene.hexapod.as_ref().unwrap();
    // the cabin: a box holding the cable corners (±7.5, ±4, 0) and the U joints
    match shapes::shape_of(&scene, 0) {
        Shape::Box { min, max } => {
            assert_eq!((min[0], max[0]), (-7.5, 7.5));
            assert!(min[1] <= -4.0 && max[1] >= 4.0);
            assert!(min[2] < 0.0 && max[2] > 0.0, "{min:?} {max:?}");
        }
        other => panic!("the cabin is {other:?}"),
    }
    // the platform: a disc through its joint points (radius 1.8 m)
    let (from, to, radius) = cylinder(&shapes::shape_of(&scene, h.platform));
    assert!((radius - 1.8).abs() < 1e-9);
    assert!(from[2] < 0.0 && to[2] > 0.0);
    // a leg: the sleeve from the U joint (z = 2 m in the upper part), the rod from the S joint
    // (z = −0.2 m in the lower part), the rod's top inside the sleeve over the whole stroke
    let (upper, lower) = h.legs[0];
    let (u_from, u_to, u_radius) = cylinder(&shapes::shape_of(&scene, upper));
    let (l_from, l_to, l_radius) = cylinder(&shapes::shape_of(&scene, lower));
    assert_eq!(u_from[2], 2.0);
    assert!(l_radius < u_radius);
    assert_eq!(l_from[2], -0.2);
    let sleeve = u_from[2] - u_to[2];
    for length in h.stroke {
        // in the lower part's frame the U joint is at z = −0.2 + length
        let u_joint = l_from[2] + length;
        assert!(
            l_to[2] > u_joint - sleeve && l_to[2] < u_joint,
            "leg of {length} m: rod top {} outside the sleeve {}…{u_joint}",
            l_to[2],
            u_joint - sleeve
        );
    }
}

#[test]
fn a_body_without_a_hexapod_is_its_inertia_box_grown_to_its_joints() {
    let scene = shipped("pendulum");
    match shapes::shape_of(&scene, 0) {
        Shape::Box { min, max } => {
            // the hinge is 1 m above the bob's centre of mass
            assert_eq!(max[2], 1.0);
            // inertia [0.1, 0.1, 0.02] kg m², 2 kg: sides sqrt(6 (J2 + J3 − J1) / m)
            let side = (6.0 * 0.02_f64 / 2.0).sqrt();
            assert!((max[0] - min[0] - side).abs() < 1e-12);
            assert!((-min[2] - 0.5 * (6.0 * 0.18_f64 / 2.0).sqrt()).abs() < 1e-12);
        }
        other => panic!("the bob is {other:?}"),
    }
}
