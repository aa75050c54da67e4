//! The stability study of the controller (docs/plant.md, Controller: "which combinations are stable at
//! T = 0.1 s, and from which period each becomes stable"), read from the results of a sweep: the
//! shipped `model-spec/sweeps/study.toml` runs the scene's `wind` run for every reference
//! (`extrapolate`, `hold`) × servo (`continuous`, `sampled`) × sampling period, and the effect of
//! measurement noise at the default combination, each case as `stewart run` runs it.
//!
//! A case is *bounded* when its verdict is: the run reaches its end without a solver failure,
//! every leg stays in its stroke (a leg leaving it stops the run at once) and the platform's
//! centre of mass stays within the sweep's `deviation_bound` of its ideal position (a case that
//! leaves it is diverged from the first output sample beyond it; the run itself goes on), and
//! its motion does not grow: a mode that grows by 0.1 % per period stays within any bound over a
//! 200 s run, so a case whose platform motion's envelope grows by more than
//! [`crate::report::GROWTH_TOLERANCE`] per period over the run's second half
//! ([`crate::report::GrowthCheck`]) is *growing*, not bounded.

use std::path::Path;

use model_spec::sweep::Sweep;
use plotters::prelude::*;

use crate::conditions::Conditions;
use crate::plot_style::{legend_background, line_color, PlotError, LEGEND_BORDER};
use crate::sweep::{CaseResult, CaseVerdict};
use serde::{Deserialize, Serialize};

/// One case of the study (`study.json` holds them, under `cases` and `noise`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Case {
    /// The ideal's mode, `extrapolate` or `hold` (the scene's `reference`; the JSON keeps the key).
    #[serde(rename = "reference")]
    pub ideal: String,
    /// `continuous` or `sampled`.
    pub servo: String,
    /// Sampling period, s.
    pub period: f64,
    /// Lag used, s.
    pub lag: f64,
    /// Measurement noise, m.
    pub noise: f64,
    /// Whether it stayed bounded (module documentation).
    pub bounded: bool,
    /// Why not, with the time.
    pub failure: Option<String>,
    /// When it diverged, else the end of the run, s.
    pub t_final: f64,
    /// Platform RMS deviation X, Y, Z over the whole run, m.
    pub platform_rms: [f64; 3],
    /// Base RMS deviation X, Y, Z, m.
    pub base_rms: [f64; 3],
    /// Largest platform deviation (norm), m, when the sweep has a deviation bound.
    pub max_platform_deviation: Option<f64>,
    /// The growth of the platform's motion per period over the run's second half
    /// ([`crate::report::GrowthCheck`]), when the result has it.
    pub growth_per_period: Option<f64>,
    /// Within its bounds to its end, but growing faster than the tolerance (then not
    /// [`Case::bounded`]).
    pub growing: bool,
    /// Wall-clock time, s, when the sweep keeps it.
    pub wall_s: Option<f64>,
}

/// The whole study.
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    /// Scene.
    pub scene: String,
    /// Run varied.
    pub run: String,
    /// Its end time, s.
    pub t_end: f64,
    /// Its controller's lag, s.
    pub lag: f64,
    /// Its own combination, `reference/servo`.
    pub own_combination: String,
    /// The sweep's simulation settings, in words.
    pub settings: String,
    /// The periods of the noise-free cases, ascending, s.
    pub periods: Vec<f64>,
    /// Every noise-free case, by combination (in sweep order) and period.
    pub cases: Vec<Case>,
    /// Per combination `reference/servo`: the largest of [`Study::periods`] up to which every
    /// period is bounded (`None`: not even the shortest).
    pub largest_stable_period: Vec<(String, Option<f64>)>,
    /// The cases with measurement noise, in sweep order.
    pub noise: Vec<Case>,
    /// The bound on the platform deviation, m.
    pub deviation_bound: Option<f64>,
    /// Where and under what load the cases that the command ran were measured (`None` when the
    /// results were all there from an earlier run).
    pub conditions: Option<Conditions>,
}

/// Why a sweep's results do not make a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A case has no result yet.
    #[error("case {index} ({label}) has no result: run the sweep to its end")]
    Missing {
        /// The case's place.
        index: usize,
        /// Its label.
        label: String,
    },
    /// A case lacks what the study needs.
    #[error("case {index} ({label}): {problem}")]
    Unfit {
        /// The case's place.
        index: usize,
        /// Its label.
        label: String,
        /// What is missing.
        problem: String,
    },
}

impl Study {
    /// The study of `sweep`'s `results` (one per case, any order), run under `conditions`: its
    /// cases with a controller, noise-free ones by `reference/servo` and period, the others as
    /// the noise cases.
    pub fn from_results(
        sweep: &Sweep,
        results: &[CaseResult],
        conditions: Option<Conditions>,
    ) -> Result<Study, StudyError> {
        let mut cases = Vec::new();
        let mut noise = Vec::new();
        let mut combinations: Vec<String> = Vec::new();
        for case in &sweep.cases {
            let unfit = |problem: &str| StudyError::Unfit {
                index: case.index,
                label: case.label(),
                problem: problem.to_string(),
            };
            let result =
                results
                    .iter()
                    .find(|r| r.id == case.id)
                    .ok_or_else(|| StudyError::Missing {
                        index: case.index,
                        label: case.label(),
                    })?;
            if let Some(error) = &result.error {
                return Err(unfit(&format!("failed: {error}")));
            }
            let controller = case
                .run
                .controller
                .as_ref()
                .ok_or_else(|| unfit("no controller"))?;
            let rms = result.rms.as_ref().ok_or_else(|| unfit("no rms kept"))?;
            let verdict = result
                .verdict
                .as_ref()
                .ok_or_else(|| unfit("no verdict kept"))?;
            let growing = result.growth.as_ref().filter(|g| g.growing);
            let (bounded, failure, t_final) = match (verdict, growing) {
                (CaseVerdict::Bounded, None) => (true, None, case.run.t_end),
                (CaseVerdict::Bounded, Some(g)) => (
                    false,
                    Some(format!(
                        "growing {:.4} per period over {:.0}–{:.0} s",
                        g.per_period, g.span[0], g.span[1]
                    )),
                    case.run.t_end,
                ),
                (CaseVerdict::Diverged { t, reason, .. }, _) => (false, Some(reason.clone()), *t),
            };
            let study_case = Case {
                ideal: controller.ideal.name().to_string(),
                servo: controller.servo.name().to_string(),
                period: controller.period,
                lag: controller.lag,
                noise: controller.measurement_noise,
                bounded,
                failure,
                t_final,
                platform_rms: std::array::from_fn(|a| rms.rms.platform[a]),
                base_rms: std::array::from_fn(|a| rms.rms.base[a]),
                max_platform_deviation: result.platform_deviation.as_ref().map(|d| d.max),
                growth_per_period: result.growth.as_ref().map(|g| g.per_period),
                growing: growing.is_some() && matches!(verdict, CaseVerdict::Bounded),
                wall_s: result.wall_s,
            };
            if study_case.noise > 0.0 {
                noise.push(study_case);
            } else {
                let combination = combination_of(&study_case);
                if !combinations.contains(&combination) {
                    combinations.push(combination);
                }
                cases.push(study_case);
            }
        }
        let mut periods: Vec<f64> = Vec::new();
        for c in &cases {
            if !periods.contains(&c.period) {
                periods.push(c.period);
            }
        }
        periods.sort_by(f64::total_cmp);
        cases.sort_by(|a, b| {
            let place = |c: &Case| combinations.iter().position(|k| *k == combination_of(c));
            place(a).cmp(&place(b)).then(a.period.total_cmp(&b.period))
        });
        let largest_stable_period = combinations
            .iter()
            .map(|k| {
                let mut stable_up_to = None;
                for p in &periods {
                    let all_bounded = cases
                        .iter()
                        .filter(|c| combination_of(c) == *k && c.period == *p)
                        .all(|c| c.bounded);
                    if !all_bounded {
                        break;
                    }
                    stable_up_to = Some(*p);
                }
                (k.clone(), stable_up_to)
            })
            .collect();
        let s = &sweep.settings;
        let name = |v: &Option<model_spec::sweep::Located<String>>, default: &str| {
            v.as_ref().map_or(default.to_string(), |v| v.value.clone())
        };
        let settings = format!(
            "integrator {}, constraints {}, tolerance {}",
            name(&s.integrator, "default"),
            name(&s.constraints, "default"),
            s.tol.map_or("default".to_string(), |t| format!("{t:e}"))
        );
        let base = sweep
            .cases
            .first()
            .and_then(|c| sweep.scene.run(&c.base).ok());
        let base_controller = base.and_then(|r| r.controller.as_ref());
        Ok(Study {
            scene: sweep.scene.name.clone(),
            run: base.map_or(String::new(), |r| r.name.clone()),
            t_end: base.map_or(0.0, |r| r.t_end),
            lag: base_controller.map_or(0.0, |c| c.lag),
            own_combination: base_controller.map_or(String::new(), |c| {
                format!("{}/{}", c.ideal.name(), c.servo.name())
            }),
            settings,
            periods,
            cases,
            largest_stable_period,
            noise,
            deviation_bound: sweep.deviation_bound,
            conditions,
        })
    }
}

/// A case of the study beside the linear analysis of its loop (`stewart stability --study`).
#[derive(Clone, Debug, Serialize)]
pub struct Reconciled {
    /// `extrapolate` or `hold`.
    pub reference: String,
    /// `continuous` or `sampled`.
    pub servo: String,
    /// Sampling period, s.
    pub period: f64,
    /// Lag, s.
    pub lag: f64,
    /// The spectral radius of the loop's period map: the growth of an increment per period.
    pub spectral_radius: f64,
    /// The dominant multiplier's frequency, Hz.
    pub frequency: f64,
    /// The study's verdict in words: bounded, growing or diverged (with the time).
    pub study: String,
    /// Whether the study called the case bounded.
    pub bounded: bool,
    /// The study's measured growth of the platform's motion per period over the run's second half
    /// (`None` when the run stopped too early for it).
    pub study_growth: Option<f64>,
    /// Whether the two agree: the analysis stable (spectral radius below 1) exactly when the study
    /// calls the case bounded.
    pub agree: bool,
}

impl Reconciled {
    /// `case` beside the spectral radius and dominant frequency (Hz) of its loop.
    pub fn new(case: &Case, spectral_radius: f64, frequency: f64) -> Self {
        let study = if case.bounded {
            "bounded".to_string()
        } else if case.growing {
            "growing".to_string()
        } else {
            format!("diverged at {:.1} s", case.t_final)
        };
        Reconciled {
            reference: case.ideal.clone(),
            servo: case.servo.clone(),
            period: case.period,
            lag: case.lag,
            spectral_radius,
            frequency,
            study,
            bounded: case.bounded,
            study_growth: case.growth_per_period,
            agree: (spectral_radius < 1.0) == case.bounded,
        }
    }
}

/// The table of `cells` (the noise-free cases of the study of `scene` / `run`, runs of `t_end`
/// s, each beside its loop's analysis), with a note on every cell where the two disagree.
pub fn reconciled_markdown(scene: &str, run: &str, t_end: f64, cells: &[Reconciled]) -> String {
    let agreeing = cells.iter().filter(|c| c.agree).count();
    let mut out = format!(
        "The stability study of `{scene}` / `{run}` ({t_end} s runs) beside the linear analysis \
         of each case's loop: the spectral radius of its period map (the growth of an increment \
         per period, stable below 1) against the study's verdict and its measured growth per \
         period (the envelope of the platform's motion over the run's second half; – where the run \
         stopped too early). The two agree on {agreeing} of {} cases.\n\n\
         | reference / servo | T (s) | spectral radius | analysis | study: growth per period | \
         study | agree |\n|---|---:|---:|---|---:|---|---|\n",
        cells.len()
    );
    for c in cells {
        out += &format!(
            "| {} / {} | {} | {:.5} ({:.2} Hz) | {} | {} | {} | {} |\n",
            c.reference,
            c.servo,
            c.period,
            c.spectral_radius,
            c.frequency,
            if c.spectral_radius < 1.0 {
                "stable"
            } else {
                "unstable"
            },
            c.study_growth
                .map_or("–".to_string(), |g| format!("{g:.5}")),
            c.study,
            if c.agree { "yes" } else { "**no**" }
        );
    }
    for c in cells.iter().filter(|c| !c.agree) {
        let over_half = c.spectral_radius.powf(0.5 * t_end / c.period);
        let measured = c.study_growth.map_or(String::new(), |g| {
            format!(", measured growth {g:.5} per period")
        });
        let which = if c.spectral_radius >= 1.0 {
            format!(
                "the analysis is right about small increments: a growth of {:.5} per period is a \
                 factor {over_half:.3} over the run's second half, {} the study's tolerance of {} \
                 per period",
                c.spectral_radius,
                if c.spectral_radius - 1.0 <= crate::report::GROWTH_TOLERANCE {
                    "within"
                } else {
                    "beyond"
                },
                1.0 + crate::report::GROWTH_TOLERANCE
            )
        } else {
            "the study is right about its run: the analysis holds for small increments about the \
             trim, and the run left them"
                .to_string()
        };
        out += &format!(
            "\n- {} / {} T = {} s: the study {}{measured}; {which}.",
            c.reference, c.servo, c.period, c.study
        );
    }
    if cells.iter().any(|c| !c.agree) {
        out.push('\n');
    }
    out
}

/// `reference/servo` of a case.
fn combination_of(case: &Case) -> String {
    format!("{}/{}", case.ideal, case.servo)
}

fn cell(case: &Case) -> String {
    if case.bounded {
        let [x, y, z] = case.platform_rms.map(|v| v * 1e3);
        format!("{x:.2} / {y:.2} / {z:.3}")
    } else if let (true, Some(g)) = (case.growing, case.growth_per_period) {
        format!("growing {g:.4} per period")
    } else {
        format!("diverged at {:.1} s", case.t_final)
    }
}

impl Study {
    /// The study as markdown: the stability table, the largest stable periods, the noise table.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "# Stability study: {} / {}\n\nEach cell: the run bounded (no solver failure, \
             legs within the stroke, platform within {} m of its ideal position, the envelope \
             of its motion over the run's second half growing by at most {} per period) with \
             the platform's RMS deviation X / Y / Z in mm, or the time it diverged, or the growth \
             per period of a bounded run that grows. Settings: {}; \
             each case's lag is in study.json. {}\n\n| reference / servo |",
            self.scene,
            self.run,
            self.deviation_bound
                .map_or("no bound".to_string(), |b| b.to_string()),
            1.0 + crate::report::GROWTH_TOLERANCE,
            self.settings,
            self.conditions
                .as_ref()
                .map_or(String::new(), Conditions::sentence)
        );
        for p in &self.periods {
            out += &format!(" T = {p} s |");
        }
        out += "\n|---|";
        out += &"---|".repeat(self.periods.len());
        out += "\n";
        for (combination, _) in &self.largest_stable_period {
            out += &format!("| {combination} |");
            for case in self
                .cases
                .iter()
                .filter(|c| &combination_of(c) == combination)
            {
                out += &format!(" {} |", cell(case));
            }
            out += "\n";
        }
        out += "\n## Largest stable period (every shorter period of the list bounded too)\n\n";
        for (combination, period) in &self.largest_stable_period {
            out += &match period {
                Some(p) => format!("- {combination}: T = {p} s\n"),
                None => format!(
                    "- {combination}: none (unstable already at T = {} s)\n",
                    self.periods.first().copied().unwrap_or(f64::NAN)
                ),
            };
        }
        out += "\n## Measurement noise (extrapolate / continuous)\n\n| T (s) | noise σ (mm) | outcome: platform RMS X / Y / Z (mm) |\n|---|---|---|\n";
        for case in &self.noise {
            out += &format!(
                "| {} | {} | {} |\n",
                case.period,
                case.noise * 1e3,
                cell(case)
            );
        }
        let noise_free = |period: f64| {
            self.cases
                .iter()
                .find(|c| c.ideal == "extrapolate" && c.servo == "continuous" && c.period == period)
        };
        let mut noise_periods: Vec<f64> = Vec::new();
        for c in &self.noise {
            if !noise_periods.contains(&c.period) {
                noise_periods.push(c.period);
            }
        }
        for period in noise_periods {
            if let Some(case) = noise_free(period) {
                out += &format!("| {period} | 0 | {} |\n", cell(case));
            }
        }
        out += "\n![platform RMS against the period](study.svg)\n";
        for case in self.cases.iter().chain(&self.noise) {
            if let Some(f) = &case.failure {
                out += &format!(
                    "\n- {}/{} T = {} s, noise {} mm: {f}",
                    case.ideal,
                    case.servo,
                    case.period,
                    case.noise * 1e3
                );
            }
        }
        out += "\n";
        out
    }

    /// The summary the README embeds (`study-summary.md`): per combination the largest stable
    /// period and the first unstable one with how (the time it diverged, or its growth), the range of the bounded
    /// cases' platform RMS, and the noise cases.
    pub fn summary(&self) -> String {
        let periods: Vec<String> = self.periods.iter().map(|p| p.to_string()).collect();
        let mut out =
            format!(
            "`{}` run `{}` ({} s) for every reference × servo at the periods T = {} s, unstable \
             from the first time a leg leaves its stroke (the run stops), the solver fails or the \
             platform strays {} m from its ideal position, or growing when the envelope of its \
             motion over the run's second half grows by more than {} per period ({}; lag min({} \
             s, T)). {}\n\n\
             | reference / servo | largest stable T (s) | first unstable T (s) |\n\
             |---|---|---|\n",
            self.scene,
            self.run,
            self.t_end,
            periods.join(", "),
            self.deviation_bound
                .map_or("an unbounded distance".to_string(), |b| b.to_string()),
            1.0 + crate::report::GROWTH_TOLERANCE,
            self.settings,
            self.lag,
            self.conditions.as_ref().map_or(String::new(), Conditions::sentence)
        );
        for (combination, largest) in &self.largest_stable_period {
            let first_unstable = self
                .cases
                .iter()
                .filter(|c| &combination_of(c) == combination)
                .find(|c| !c.bounded);
            out += &format!(
                "| {}{} | {} | {} |\n",
                combination.replace('/', " / "),
                if *combination == self.own_combination {
                    " (the run's own)"
                } else {
                    ""
                },
                largest.map_or("none".to_string(), |p| p.to_string()),
                first_unstable.map_or("none".to_string(), |c| format!(
                    "{} ({})",
                    c.period,
                    cell(c)
                ))
            );
        }
        let bounded: Vec<&Case> = self.cases.iter().filter(|c| c.bounded).collect();
        if !bounded.is_empty() {
            let range = |a: usize| {
                let values = bounded.iter().map(|c| c.platform_rms[a] * 1e3);
                let lo = values.clone().fold(f64::INFINITY, f64::min);
                let hi = values.fold(f64::NEG_INFINITY, f64::max);
                format!("{lo:.3}–{hi:.3}")
            };
            out += &format!(
                "\nThe {} bounded cases keep the platform's RMS deviation at X {} mm, Y {} mm, \
                 Z {} mm.\n",
                bounded.len(),
                range(0),
                range(1),
                range(2)
            );
        }
        out += "\nMeasurement noise on the base pose (extrapolate / continuous):\n\n\
                | T (s) | noise σ (mm) | platform RMS X / Y / Z (mm), or when it diverged |\n\
                |---|---|---|\n";
        let noise_free = self
            .cases
            .iter()
            .filter(|c| c.ideal == "extrapolate" && c.servo == "continuous")
            .filter(|c| self.noise.iter().any(|n| n.period == c.period));
        let mut rows: Vec<&Case> = noise_free.chain(&self.noise).collect();
        rows.sort_by(|a, b| {
            b.period
                .total_cmp(&a.period)
                .then(a.noise.total_cmp(&b.noise))
        });
        for case in rows {
            out += &format!(
                "| {} | {} | {} |\n",
                case.period,
                case.noise * 1e3,
                cell(case)
            );
        }
        out
    }

    /// Draws the platform's RMS deviation (norm of X, Y, Z, mm, log scale) against the period per
    /// combination; diverged cases are left out of the lines and marked at the top.
    pub fn plot(&self, path: &Path) -> Result<(), PlotError> {
        let fail = |e: &dyn std::fmt::Display| PlotError::at(path, e);
        let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let norm = |c: &Case| c.platform_rms.iter().map(|v| v * v).sum::<f64>().sqrt() * 1e3;
        let values: Vec<f64> = self
            .cases
            .iter()
            .filter(|c| c.bounded)
            .map(norm)
            .filter(|v| *v > 0.0)
            .collect();
        let lo = values
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            .min(1.0)
            * 0.5;
        let hi = values.iter().cloned().fold(0.0, f64::max).max(10.0) * 4.0;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "platform RMS deviation under wind against the sampling period",
                ("sans-serif", 18),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                0.0..self.periods.last().copied().unwrap_or(0.2) * 1.05,
                (lo..hi).log_scale(),
            )
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("sampling period T (s)")
            .y_desc("platform RMS |X, Y, Z| (mm)")
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, (combination, _)) in self.largest_stable_period.iter().enumerate() {
            let color = line_color(k);
            let cases: Vec<&Case> = self
                .cases
                .iter()
                .filter(|c| &combination_of(c) == combination)
                .collect();
            let points: Vec<(f64, f64)> = cases
                .iter()
                .filter(|c| c.bounded)
                .map(|c| (c.period, norm(c)))
                .collect();
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(combination.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series(
                    cases
                        .iter()
                        .filter(|c| !c.bounded)
                        .map(|c| Cross::new((c.period, hi / 1.5), 6, color.stroke_width(2))),
                )
                .map_err(|e| fail(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(legend_background())
            .border_style(LEGEND_BORDER)
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::RmsTable;
    use crate::sweep::{CaseStatus, RmsResults};

    const SWEEP: &str = r#"
scene = "fast-cabin"
run = "wind"
deviation_bound = 0.25
[[cases]]
reference = ["extrapolate", "hold"]
period = [0.02, 0.05, 0.1]
[[cases]]
period = 0.02
measurement_noise = 0.001
"#;

    /// A result for `case`: bounded with platform RMS `x` m in X, or diverged at `t`.
    fn result(sweep: &Sweep, index: usize, diverged_at: Option<f64>, x: f64) -> CaseResult {
        let mut r = CaseResult::failed(sweep, &sweep.cases[index], String::new());
        r.status = CaseStatus::Done;
        r.error = None;
        let table = RmsTable {
            base: [0.2; 6],
            platform: [x, 0.02, 0.001, 0.0, 0.0, 0.0],
        };
        r.rms = Some(RmsResults {
            rms: table,
            rms_after: None,
            reduction: table.reduction(),
            reduction_after: None,
        });
        r.verdict = Some(match diverged_at {
            None => CaseVerdict::Bounded,
            Some(t) => CaseVerdict::Diverged {
                t,
                reason: format!("platform beyond 0.25 m at t = {t:.2} s"),
                frequency_hz: Some(0.7),
            },
        });
        r
    }

    #[test]
    fn the_table_has_a_row_per_combination_and_the_largest_stable_periods() {
        let sweep = Sweep::from_toml_str(SWEEP, Path::new("s.toml")).expect("a sweep");
        // cases: period slowest, then reference; the noise case last
        let outcomes = [None, None, None, Some(54.1), Some(57.0), Some(20.9), None];
        let results: Vec<CaseResult> = outcomes
            .iter()
            .enumerate()
            .rev()
            .map(|(k, t)| result(&sweep, k, *t, 0.023))
            .collect();
        let study = Study::from_results(&sweep, &results, Some(Conditions::start().finish()))
            .expect("a study");
        assert_eq!(study.periods, [0.02, 0.05, 0.1]);
        assert_eq!(
            study.largest_stable_period,
            [
                ("extrapolate/continuous".to_string(), Some(0.05)),
                ("hold/continuous".to_string(), Some(0.02)),
            ]
        );
        assert_eq!(study.noise.len(), 1);
        let md = study.markdown();
        assert!(
            md.contains("| extrapolate/continuous | 23.00 / 20.00 / 1.000 | 23.00 / 20.00 / 1.000 | diverged at 57.0 s |"),
            "{md}"
        );
        assert!(
            md.contains("| hold/continuous | 23.00 / 20.00 / 1.000 | diverged at 54.1 s | diverged at 20.9 s |"),
            "{md}"
        );
        assert!(md.contains("| 0.02 | 1 | 23.00 / 20.00 / 1.000 |"), "{md}");

        let missing =
            Study::from_results(&sweep, &results[1..], Some(Conditions::start().finish()))
                .map(|_| ());
        assert!(
            matches!(missing, Err(StudyError::Missing { index: 6, .. })),
            "{missing:?}"
        );
    }

    /// A case of `combination` at `period`: bounded with the platform RMS `rms` mm, or diverged
    /// at `t` s.
    fn case(ideal: &str, servo: &str, period: f64, noise: f64, diverged_at: Option<f64>) -> Case {
        let rms = [0.023 + period * 1e-3, 0.022, 0.001 + noise];
        Case {
            ideal: ideal.to_string(),
            servo: servo.to_string(),
            period,
            lag: 0.02_f64.min(period),
            noise,
            bounded: diverged_at.is_none(),
            failure: diverged_at.map(|t| format!("leg3 left the stroke at t = {t} s")),
            t_final: diverged_at.unwrap_or(200.0),
            platform_rms: rms,
            base_rms: [0.2; 3],
            max_platform_deviation: Some(0.05),
            growth_per_period: None,
            growing: false,
            wall_s: Some(1.0),
        }
    }

    /// extrapolate/continuous bounded up to 0.08 s and diverging at 0.1 s; hold/continuous
    /// bounded at 0.01 s, diverging at 0.02 s and bounded again at 0.05 s (the largest stable
    /// period is the last of an unbroken run from the shortest); sampled diverging at once.
    fn study() -> Study {
        let mut cases = Vec::new();
        let periods = [0.01, 0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2];
        for p in periods {
            cases.push(case(
                "extrapolate",
                "continuous",
                p,
                0.0,
                (p > 0.09).then_some(57.0),
            ));
            cases.push(case(
                "hold",
                "continuous",
                p,
                0.0,
                (p == 0.02 || p > 0.06).then_some(54.0),
            ));
            cases.push(case("extrapolate", "sampled", p, 0.0, Some(1.4)));
        }
        Study {
            scene: "fast-cabin".to_string(),
            run: "wind".to_string(),
            t_end: 200.0,
            lag: 0.02,
            own_combination: "extrapolate/continuous".to_string(),
            settings: "integrator dopri5, constraints partitioning, tolerance 1e-6".to_string(),
            periods: periods.to_vec(),
            cases,
            largest_stable_period: vec![
                ("extrapolate/continuous".to_string(), Some(0.08)),
                ("hold/continuous".to_string(), Some(0.01)),
                ("extrapolate/sampled".to_string(), None),
            ],
            noise: vec![
                case("extrapolate", "continuous", 0.02, 0.001, None),
                case("extrapolate", "continuous", 0.1, 0.003, Some(63.0)),
            ],
            deviation_bound: Some(0.25),
            conditions: Some(Conditions::start().finish()),
        }
    }

    #[test]
    fn the_summary_gives_each_combinations_stable_and_first_unstable_period() {
        let text = study().summary();
        let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(
            rows[1],
            "| extrapolate / continuous (the run's own) | 0.08 | 0.1 (diverged at 57.0 s) |"
        );
        assert_eq!(
            rows[2],
            "| hold / continuous | 0.01 | 0.02 (diverged at 54.0 s) |"
        );
        assert_eq!(
            rows[3],
            "| extrapolate / sampled | none | 0.01 (diverged at 1.4 s) |"
        );
        // the bounded cases' platform RMS: X from the shortest to the longest bounded period
        assert!(
            text.contains(
                "The 6 bounded cases keep the platform's RMS deviation at X 23.010–23.080 mm"
            ),
            "{text}"
        );
        // the noise table: the noise-free cases beside the noisy ones, longest period first
        let noise: Vec<&str> = rows.iter().skip(5).copied().collect();
        assert_eq!(
            noise,
            [
                "| 0.1 | 0 | diverged at 57.0 s |",
                "| 0.1 | 3 | diverged at 63.0 s |",
                "| 0.02 | 0 | 23.02 / 22.00 / 1.000 |",
                "| 0.02 | 1 | 23.02 / 22.00 / 2.000 |",
            ],
            "{text}"
        );
    }
}
