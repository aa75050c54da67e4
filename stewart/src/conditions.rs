//! The conditions a timed command ran under, written beside its wall times so that a table of
//! timings says itself where and under what load it was measured: the processor, the number of
//! cores, the build profile and the load average at the start and at the end.

use serde::Serialize;

/// Where and under what load a timed command ran.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conditions {
    /// The processor, as `/proc/cpuinfo` names it (`unknown` where it cannot be read).
    pub cpu: String,
    /// Cores available to the process.
    pub cores: usize,
    /// `release` or `debug`: the profile the command was built with.
    pub profile: &'static str,
    /// One-minute load average when the command started (`None` where it cannot be read).
    pub load_start: Option<f64>,
    /// One-minute load average when it finished.
    pub load_end: Option<f64>,
}

/// The one-minute load average, from `/proc/loadavg`.
fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// The processor's model name, from `/proc/cpuinfo`.
fn cpu_name() -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, name)| name.trim().to_string())
}

impl Conditions {
    /// The conditions now, at the start of a measurement.
    pub fn start() -> Self {
        Conditions {
            cpu: cpu_name().unwrap_or_else(|| "unknown".to_string()),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            profile: if cfg!(debug_assertions) {
                "debug"
            } else {
                "release"
            },
            load_start: load_average(),
            load_end: None,
        }
    }

    /// Records the load average at the end of the measurement.
    pub fn finish(mut self) -> Self {
        self.load_end = load_average();
        self
    }

    /// One sentence for a markdown report: "Measured on CPU (N cores), release build; load
    /// average A at the start, B at the end."
    pub fn sentence(&self) -> String {
        let load = |v: Option<f64>| v.map_or("unknown".to_string(), |v| format!("{v:.2}"));
        format!(
            "Measured on {} ({} cores), {} build; load average {} at the start, {} at the end.",
            self.cpu,
            self.cores,
            self.profile,
            load(self.load_start),
            load(self.load_end)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sentence_names_what_was_read() {
        let c = Conditions {
            cpu: "Some CPU".to_string(),
            cores: 2,
            profile: "release",
            load_start: Some(1.5),
            load_end: None,
        };
        assert_eq!(
            c.sentence(),
            "Measured on Some CPU (2 cores), release build; load average 1.50 at the start, \
             unknown at the end."
        );
        let now = Conditions::start().finish();
        assert!(now.cores >= 1 && !now.cpu.is_empty());
    }
}
