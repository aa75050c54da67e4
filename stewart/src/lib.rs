//! `stewart` is the application on the `runtime` library: the command-line tool ([`cli`]), what a
//! run writes ([`output`]: the trajectory CSV and `summary.json`), the report of a run with its
//! plots ([`report`], drawn in the style of [`plot_style`]), its 3D animation page
//! ([`animation`]), what made a run ([`run_setup`]), the state files of `eval` and `run` ([`state_file`]), the evidence on the numerics ([`evidence`]: work–precision, the stress suite,
//! scaling), the controller's stability study ([`study`]), sweeps' results and reports ([`sweep`])
//! and the timing of the generated kernels
//! ([`bench`](mod@bench)); every command that times something records the [`conditions`] it ran
//! under. It is the only crate of the workspace that uses clap, indicatif and plotters.

#![forbid(unsafe_code)]

pub mod animation;
pub mod bench;
pub mod cli;
pub mod conditions;
pub mod evidence;
pub mod output;
pub mod plot_style;
pub mod report;
pub mod run_setup;
pub mod state_file;
pub mod study;
pub mod sweep;
