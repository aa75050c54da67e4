//! Loads a scene (name or path) and prints its counts, or its errors.
//!
//! `cargo run -p model-spec --example check_scene -- fast-cabin`

use model_spec::{find_scene, validate::initial_rank, Scene};

fn main() {
    let arg = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fast-cabin".into());
    let scene = find_scene(&arg).and_then(|path| Scene::load(&path));
    match scene {
        Ok(s) => {
            let (rank, _) = initial_rank(&s);
            println!(
                "{}: {} bodies, {} coordinates, {} constraints (rank {rank}), {} dof",
                s.name,
                s.bodies.len(),
                s.coordinates(),
                s.constraint_equations(),
                s.degrees_of_freedom()
            );
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
