//! The choice of a scene's model ([`SceneModels`]): its generated kernels when they are compiled in
//! and were generated from this very scene (the same [`model_spec::fingerprint`](fn@model_spec::fingerprint)), else the
//! reference assembler, with the reason ([`GeneratedUnavailable`]: the note a program shows, naming
//! the command that compiles the kernels in). Asking for the generated kernels of a scene that has
//! none is an error. The reference with the generated kernels' method of solving at run time
//! ([`ReferenceSolve::Sparse`]) is there when asked for: the generic baseline of the generated
//! route, never the default.

use std::str::FromStr;

use model_spec::Scene;

use crate::generated_model::GeneratedModel;
use crate::reference::{ReferenceModel, ReferenceSolve};
use crate::Model;

/// Which implementation of Eq. (3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// The kernels `codegen` generated for the scene at build time.
    Generated,
    /// The run-time reference assembler (Haug's closed forms, dense LU).
    Reference,
    /// The reference assembler's kernels with the generated kernels' method of solving, at run
    /// time (per-body elimination, fixed-pattern sparse LU of the Schur complement).
    ReferenceSparse,
}

impl ModelKind {
    /// All, in the order of their names.
    pub const ALL: [ModelKind; 3] = [
        ModelKind::Generated,
        ModelKind::Reference,
        ModelKind::ReferenceSparse,
    ];

    /// `generated`, `reference` or `reference-sparse`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Generated => "generated",
            ModelKind::Reference => "reference",
            ModelKind::ReferenceSparse => "reference-sparse",
        }
    }
}

/// A model name other than those of [`ModelKind::ALL`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unknown model {0:?} (generated, reference or reference-sparse)")]
pub struct UnknownModelKind(pub String);

impl FromStr for ModelKind {
    type Err = UnknownModelKind;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        ModelKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| UnknownModelKind(name.to_string()))
    }
}

/// Why a scene's generated kernels cannot be used (what to do about it included).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeneratedUnavailable {
    /// The scene was not compiled in.
    #[error(
        "scene `{scene}` is not compiled in (compiled: {}); to compile it in, rebuild with its \
         file listed: `STEWART_SCENES=path/to/{scene}.toml cargo build --release`",
        compiled.join(", ")
    )]
    NotCompiled {
        /// The scene's name.
        scene: String,
        /// The scenes that are.
        compiled: Vec<String>,
    },
    /// Kernels of that name were generated from another version of the scene.
    #[error(
        "the generated kernels of `{scene}` were generated from another version of the scene \
         (its file was edited since the build); rebuild to regenerate them: `cargo build \
         --release` (with `STEWART_SCENES=path/to/{scene}.toml` for a file outside \
         model-spec/scenes/)"
    )]
    Stale {
        /// The scene's name.
        scene: String,
    },
}

/// A scene's models: the reference assembler with each solve, always, and the generated kernels
/// when they are compiled in and current.
pub struct SceneModels {
    reference: ReferenceModel,
    reference_sparse: ReferenceModel,
    generated: Result<GeneratedModel, GeneratedUnavailable>,
}

impl SceneModels {
    /// The models of `scene`.
    pub fn of(scene: &Scene) -> Self {
        let generated = match GeneratedModel::find(&scene.name) {
            Some(g) if g.kernels().fingerprint == model_spec::fingerprint(scene) => Ok(g),
            Some(_) => Err(GeneratedUnavailable::Stale {
                scene: scene.name.clone(),
            }),
            None => Err(GeneratedUnavailable::NotCompiled {
                scene: scene.name.clone(),
                compiled: GeneratedModel::scene_names().map(str::to_string).collect(),
            }),
        };
        SceneModels {
            reference: ReferenceModel::new(scene),
            reference_sparse: ReferenceModel::with_solve(scene, ReferenceSolve::Sparse),
            generated,
        }
    }

    /// The reference assembler (dense solve).
    pub fn reference(&self) -> &ReferenceModel {
        &self.reference
    }

    /// The reference assembler with the generated kernels' method of solving at run time.
    pub fn reference_sparse(&self) -> &ReferenceModel {
        &self.reference_sparse
    }

    /// The generated kernels, or why there are none.
    pub fn generated(&self) -> Result<&GeneratedModel, &GeneratedUnavailable> {
        self.generated.as_ref()
    }

    /// Why the generated kernels cannot be used, when they cannot.
    pub fn note(&self) -> Option<&GeneratedUnavailable> {
        self.generated.as_ref().err()
    }

    /// The faster model: the generated kernels when available, else the reference.
    pub fn fastest(&self) -> (&dyn Model, ModelKind) {
        match &self.generated {
            Ok(g) => (g, ModelKind::Generated),
            Err(_) => (&self.reference, ModelKind::Reference),
        }
    }

    /// The model `asked` names, or the fastest when it names none; asking for generated kernels
    /// that cannot be used is an error.
    pub fn choose(
        &self,
        asked: Option<ModelKind>,
    ) -> Result<(&dyn Model, ModelKind), GeneratedUnavailable> {
        match (asked, &self.generated) {
            (Some(ModelKind::Reference), _) => Ok((&self.reference, ModelKind::Reference)),
            (Some(ModelKind::ReferenceSparse), _) => {
                Ok((&self.reference_sparse, ModelKind::ReferenceSparse))
            }
            (Some(ModelKind::Generated), Err(why)) => Err(why.clone()),
            _ => Ok(self.fastest()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model_spec::Primitive;

    fn fast_cabin() -> Scene {
        Scene::load(&model_spec::find_scene("fast-cabin").expect("shipped")).expect("valid")
    }

    #[test]
    fn a_shipped_scene_runs_on_its_generated_kernels() {
        let models = SceneModels::of(&fast_cabin());
        assert!(models.note().is_none());
        assert_eq!(models.fastest().1, ModelKind::Generated);
        for kind in [ModelKind::Reference, ModelKind::ReferenceSparse] {
            assert_eq!(models.choose(Some(kind)).expect("always").1, kind);
        }
    }

    /// A joint point moved without a rebuild: the kernels of that name are stale, so the
    /// reference is used, with a note naming the rebuild; asking for the kernels is an error.
    #[test]
    fn a_moved_joint_point_makes_the_kernels_stale() {
        let mut scene = fast_cabin();
        let Primitive::Spherical { s_j, .. } = &mut scene.joints[0].primitives[0] else {
            panic!("U1 starts with its spherical primitive");
        };
        s_j.y += 0.01;
        let models = SceneModels::of(&scene);
        let note = models.note().expect("stale").to_string();
        assert!(
            note.contains("another version") && note.contains("cargo build --release"),
            "{note}"
        );
        assert_eq!(models.fastest().1, ModelKind::Reference);
        assert_eq!(
            models.choose(None).expect("fallback").1,
            ModelKind::Reference
        );
        assert!(matches!(
            models.choose(Some(ModelKind::Generated)),
            Err(GeneratedUnavailable::Stale { .. })
        ));
    }

    #[test]
    fn a_scene_not_compiled_in_names_the_compiled_ones() {
        let mut scene = fast_cabin();
        scene.name = "my-cabin".to_string();
        let models = SceneModels::of(&scene);
        let note = models.note().expect("not compiled").to_string();
        assert!(
            note.contains("my-cabin")
                && note.contains("fast-cabin")
                && note.contains("STEWART_SCENES"),
            "{note}"
        );
    }

    #[test]
    fn model_names_read_back() {
        for kind in ModelKind::ALL {
            assert_eq!(kind.name().parse::<ModelKind>(), Ok(kind));
        }
        assert!("fast".parse::<ModelKind>().is_err());
    }
}
