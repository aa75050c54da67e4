//! `cargo run -p codegen -- SCENE`: prints the generated source of a scene (a path, or the name of a
//! shipped scene) on standard output and, per kernel on standard error, its operation counts, the
//! latency-weighted critical path and the cycles of the emitted order in the model of
//! `codegen::emit::timing`, with the sharing of repeated groups that `STEWART_SHARE_GROUPS` chooses
//! (as in a build).

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene] = args.as_slice() else {
        eprintln!("usage: codegen SCENE   (a scene file, or a name in model-spec/scenes/)");
        return ExitCode::FAILURE;
    };
    let sharing = match codegen::Sharing::from_env() {
        Ok(sharing) => sharing,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::FAILURE;
        }
    };
    let generated =
        model_spec::find_scene(scene).and_then(|path| codegen::generate_file(&path, sharing));
    match generated {
        Ok(generated) => {
            print!("{}", generated.source);
            eprintln!("operation counts of {}:", generated.scene);
            for (kernel, counts) in &generated.op_counts {
                eprintln!("  {kernel:<15} {counts}");
            }
            ExitCode::SUCCESS
        }
        Err(errors) => {
            eprintln!("{errors}");
            ExitCode::FAILURE
        }
    }
}
