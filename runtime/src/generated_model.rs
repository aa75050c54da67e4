//! [`GeneratedModel`]: the build-time generated kernels of a compiled scene (crate `generated`) behind
//! the [`Model`] trait, so that everything generic over a model can run on them. The kernels are
//! straight-line code specialised to the scene; `accelerations` is the structured solve the generator
//! derived (per-body elimination, sparse `L D Lᵀ` of the joint-row Schur complement). Nothing a
//! scene describes depends on time explicitly, so the kernels take no `t` and the model ignores it.

use generated::Kernels;

use crate::derivatives::ModelDerivatives;
use crate::model::{Layout, Model, ModelError};

/// A compiled scene's generated kernels as a [`Model`].
#[derive(Clone, Debug)]
pub struct GeneratedModel {
    kernels: &'static Kernels,
    layout: Layout,
    pattern: Vec<(usize, usize)>,
}

impl GeneratedModel {
    /// The model of one generated kernel table.
    pub fn new(kernels: &'static Kernels) -> Self {
        let strings = |names: &[&str]| names.iter().map(|s| s.to_string()).collect();
        let layout = Layout {
            scene: kernels.name.to_string(),
            body_names: strings(kernels.body_names),
            body_masses: kernels.body_masses.to_vec(),
            coordinate_names: strings(kernels.coordinate_names),
            constraint_names: strings(kernels.constraint_names),
            joint_names: strings(kernels.joint_names),
            joint_rows: kernels
                .joint_row_ranges
                .iter()
                .map(|&(a, b)| a..b)
                .collect(),
            actuator_names: strings(kernels.actuator_names),
        };
        let pattern = kernels
            .jacobian_rows
            .iter()
            .copied()
            .zip(kernels.jacobian_cols.iter().copied())
            .collect();
        GeneratedModel {
            kernels,
            layout,
            pattern,
        }
    }

    /// The generated model of the scene called `name` (e.g. `fast-cabin`), if it was compiled in
    /// (the shipped scenes and those listed in `STEWART_SCENES` at build time).
    pub fn find(name: &str) -> Option<Self> {
        generated::find(name).map(Self::new)
    }

    /// Names of the compiled scenes.
    pub fn scene_names() -> impl Iterator<Item = &'static str> {
        generated::SCENES.iter().map(|k| k.name)
    }

    /// The kernel table (sizes, names, op counts, function pointers).
    pub fn kernels(&self) -> &'static Kernels {
        self.kernels
    }
}

impl Model for GeneratedModel {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn constraints(&self, q: &[f64], _t: f64, out: &mut [f64]) {
        (self.kernels.constraints)(q, out);
    }

    fn jacobian_pattern(&self) -> &[(usize, usize)] {
        &self.pattern
    }

    fn jacobian_values(&self, q: &[f64], _t: f64, values: &mut [f64]) {
        (self.kernels.jacobian)(q, values);
    }

    fn gamma(&self, q: &[f64], qd: &[f64], _t: f64, out: &mut [f64]) {
        (self.kernels.gamma)(q, qd, out);
    }

    fn mass_blocks(&self, q: &[f64], out: &mut [f64]) {
        (self.kernels.mass_blocks)(q, out);
    }

    fn velocity_terms(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        (self.kernels.velocity_terms)(q, qd, out);
    }

    fn applied_forces(&self, q: &[f64], qd: &[f64], _t: f64, u: &[f64], out: &mut [f64]) {
        (self.kernels.applied_forces)(q, qd, u, out);
    }

    fn derivatives(&self) -> Option<ModelDerivatives> {
        Some(ModelDerivatives::new(self.kernels))
    }

    fn accelerations(
        &self,
        q: &[f64],
        qd: &[f64],
        t: f64,
        forces: &[f64],
        qdd: &mut [f64],
        lambda: &mut [f64],
    ) -> Result<(), ModelError> {
        self.layout
            .check_acceleration_arguments(q, qd, forces, qdd, lambda)?;
        (self.kernels.accelerations)(q, qd, forces, qdd, lambda).map_err(|e| ModelError::Singular {
            t,
            detail: format!(
                "pivot of constraint row {} ({}) not above {:e} of its diagonal",
                e.row, self.layout.constraint_names[e.row], self.kernels.pivot_tolerance
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_scenes_are_compiled_with_their_layout() {
        for name in ["fast-cabin", "rigid-base", "fast-cabin-wide"] {
            let model = GeneratedModel::find(name).expect("shipped scene compiled in");
            let path = model_spec::find_scene(name).expect("shipped scene");
            let scene = model_spec::Scene::load(&path).expect("valid scene");
            assert_eq!(model.layout(), &Layout::of_scene(&scene));
        }
        assert!(GeneratedModel::find("no-such-scene").is_none());
    }

    #[test]
    fn wrong_sizes_are_reported() {
        let model = GeneratedModel::find("fast-cabin").expect("compiled in");
        let (n, m) = (model.layout().coordinates(), model.layout().constraints());
        let mut qdd = vec![0.0; n];
        let mut lambda = vec![0.0; m];
        let err = model
            .accelerations(
                &vec![0.0; n - 1],
                &vec![0.0; n],
                0.0,
                &vec![0.0; n],
                &mut qdd,
                &mut lambda,
            )
            .unwrap_err();
        assert_eq!(
            err,
            ModelError::Size {
                what: "q",
                got: n - 1,
                expected: n
            }
        );
    }
}
