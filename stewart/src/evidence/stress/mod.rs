//! The stress suite (`stewart stress`): stiff and extreme variants of fast-cabin (scene files in
//! `model-spec/scenes/stress/`, compiled by `generated` like the shipped scenes), each
//! run with every integrator inside a [`runtime::sim::Budget`] of evaluations and wall time and the step-size
//! floor of [`runtime::integrate::StepSettings::min_step`], so that a method that cannot cope ends with a located error
//! (time and reason) and finite output instead of hanging.
//!
//! The cases with the wind and the controller (`stiff-servo`, `long`, `storm`) are runs of
//! fast-cabin itself, simulated with [`runtime::sim::prepare_experiment`] as `stewart run` does, except that a leg
//! leaving its stroke is reported, not a stop.
//!
//! Each result reports: completed or the error, the time reached, wall time, steps, the smallest
//! step, max ‖Φ‖ (joint rows), max |pᵀp − 1|, the energy drift where the run is conservative, the
//! cables' slack/taut events, whether a leg left its stroke, and the pose error against a
//! tight solution (Radau IIA at a tight tolerance) where that completed. (The JSON keys `reference`,
//! `reference_tol` and `reference_failure` name that solution; "reference" in the code is the
//! reference assembler.)

//!
//! The parts: the suite itself as Rust literals and its options (suite.rs), running a case with
//! every integrator (runner.rs), and the table of the results (markdown.rs).

mod markdown;
mod runner;
mod suite;
#[cfg(test)]
mod tests;

pub use runner::{
    leg_jacobian_condition, run_case, run_stress_case, run_suite, settings, CaseReport,
    StressReport, StressResult, SuiteProgress,
};
pub use suite::{expectation, CaseTime, Expectation, StressCase, StressOptions};
