//! The fast-cabin scene of docs/plant.md through the whole foundation: parsed from its file, assembled by
//! the reference, held by the static solve, and released.

use model_spec::{find_scene, Scene};
use runtime::reference::ReferenceModel;
use runtime::statics::static_actuator_forces;
use runtime::Model;

fn fast_cabin() -> Scene {
    let path = find_scene("fast-cabin").expect("fast-cabin is shipped");
    Scene::load(&path).expect("fast-cabin is valid")
}

/// Accelerations of the scene at its initial pose, at rest, with actuator forces `u`.
fn accelerations_at_rest(model: &ReferenceModel, q: &[f64], u: &[f64]) -> Vec<f64> {
    let layout = model.layout();
    let qd = vec![0.0; layout.coordinates()];
    let mut forces = vec![0.0; layout.coordinates()];
    model.applied_forces(q, &qd, 0.0, u, &mut forces);
    let mut qdd = vec![0.0; layout.coordinates()];
    let mut lambda = vec![0.0; layout.constraints()];
    model
        .accelerations(q, &qd, 0.0, &forces, &mut qdd, &mut lambda)
        .expect("the initial pose is regular");
    qdd
}

#[test]
fn counts_match_scene_md() {
    let scene = fast_cabin();
    assert_eq!(scene.bodies.len(), 14);
    assert_eq!(scene.coordinates(), 98);
    assert_eq!(scene.joint_equations(), 66);
    assert_eq!(scene.constraint_equations(), 80);
    assert_eq!(scene.degrees_of_freedom(), 18);
    assert_eq!(scene.actuators.len(), 6);
    assert_eq!(scene.springs.len(), 12);
}

#[test]
fn initial_pose_satisfies_constraints_with_full_rank() {
    let scene = fast_cabin();
    let model = ReferenceModel::new(&scene);
    let q = scene.initial_coordinates();
    let mut phi = vec![0.0; 80];
    model.constraints(&q, 0.0, &mut phi);
    let residual = phi.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(residual <= 1e-9, "initial residual {residual:e}");
    let sv = model.jacobian_dense(&q, 0.0).singular_values();
    assert!(sv.min() > 1e-6 * sv.max(), "Φ_q is rank deficient: {sv}");
}

#[test]
fn static_forces_are_equal_and_hold_the_whole_system() {
    let scene = fast_cabin();
    let model = ReferenceModel::new(&scene);
    let q = scene.initial_coordinates();
    let statics = static_actuator_forces(&model, &q, 0.0).expect("static solve");
    let u = &statics.forces;
    assert_eq!(u.len(), 6);
    // docs/plant.md: all six equal and negative (the legs pull), about −8.9 kN.
    for f in u {
        assert!(
            (f - u[0]).abs() <= 1e-6 * u[0].abs(),
            "forces differ: {u:?}"
        );
    }
    assert!((-9.5e3..-8.3e3).contains(&u[0]), "static force {} N", u[0]);
    // The rest lengths of the cables put the whole system in equilibrium once the legs hold.
    let qdd = accelerations_at_rest(&model, &q, u);
    let largest = qdd.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(largest <= 1e-6, "remaining acceleration {largest:e}");
    assert!(
        statics.residual <= 1e-6,
        "reported residual {:e}",
        statics.residual
    );
}

#[test]
fn released_platform_falls_and_pulls_the_base_down() {
    let scene = fast_cabin();
    let model = ReferenceModel::new(&scene);
    let q = scene.initial_coordinates();
    let qdd = accelerations_at_rest(&model, &q, &[0.0; 6]);
    let base = scene.body_index("base").expect("base") * 7;
    let platform = scene.body_index("platform").expect("platform") * 7;
    assert!(
        qdd[platform + 2] < -0.1,
        "platform z̈ = {}",
        qdd[platform + 2]
    );
    // The cables were tensioned for the whole weight; released, the legs no longer pull the base
    // down by the platform's weight, so the base accelerates upwards.
    assert!(qdd[base + 2] > 0.0, "base z̈ = {}", qdd[base + 2]);
    // Symmetry: no horizontal acceleration of the platform.
    assert!(qdd[platform].abs() < 1e-9 && qdd[platform + 1].abs() < 1e-9);
}
