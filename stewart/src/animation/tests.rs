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
