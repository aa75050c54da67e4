//! The stability study of the controller (docs/plant.md, Controller: "which combinations are stable at
//! T = 0.1 s, and from which period each becomes stable"): the scene's `wind` run for every
//! reference (`extrapolate`, `hold`) × servo (`continuous`, `sampled`) and sampling period of
//! [`PERIODS`], and the effect of measurement noise at the default combination.
//!
//! A case is *bounded* when the run reaches its end without a solver failure, every leg stays in
//! its stroke (a leg leaving it stops the run at once) and the platform's centre of mass stays
//! within [`DEVIATION_BOUND`] of its ideal position. The lag is the scene's (0.02 s), capped at
//! the period (for T = 0.01 s it is 0.01 s: the result takes effect at the next sample).

use std::path::Path;

use model_spec::settings::{IdealMode, Run, Servo};
use model_spec::{BodyRef, Scene};
use plotters::prelude::*;

use crate::conditions::Conditions;
use crate::plot_style::{legend_background, line_color, PlotError, LEGEND_BORDER};
use serde::Serialize;

use runtime::constraints::ConstraintHandling;
use runtime::integrate::Method;
use runtime::model::Model;
use runtime::sim::{prepare_experiment, ExperimentError};
use runtime::sim::{simulate, Observer, Sample, SimulationSettings};

/// The sampling periods studied, s.
pub const PERIODS: [f64; 8] = [0.01, 0.02, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2];
/// The measurement noise levels studied, m (the paper's tracking accuracy).
pub const NOISE_LEVELS: [f64; 2] = [0.001, 0.003];
/// The periods of the noise study, s.
pub const NOISE_PERIODS: [f64; 2] = [0.1, 0.02];
/// Largest deviation of the platform's centre of mass from its ideal position for a bounded run, m.
pub const DEVIATION_BOUND: f64 = 0.25;
/// Tolerance of the study's runs (DOPRI5 with partitioning, the settings it was measured with).
const TOLERANCE: f64 = 1e-6;

/// One run of the study.
#[derive(Clone, Debug, Serialize)]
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
    /// Time reached, s.
    pub t_final: f64,
    /// Platform RMS deviation X, Y, Z over the samples reached, m.
    pub platform_rms: [f64; 3],
    /// Base RMS deviation X, Y, Z, m.
    pub base_rms: [f64; 3],
    /// Largest platform deviation (norm), m.
    pub max_platform_deviation: f64,
    /// Wall-clock time, s.
    pub wall_s: f64,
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
    /// Its controller's lag, s (capped at each case's period).
    pub lag: f64,
    /// Its own combination, `reference/servo`.
    pub own_combination: String,
    /// Every (reference, servo, period) case, without noise.
    pub cases: Vec<Case>,
    /// Per combination `reference/servo`: the largest period of [`PERIODS`] up to which every
    /// period is bounded (`None`: not even the shortest).
    pub largest_stable_period: Vec<(String, Option<f64>)>,
    /// The noise cases (default combination).
    pub noise: Vec<Case>,
    /// The bound on the platform deviation, m.
    pub deviation_bound: f64,
    /// Where and under what load it was measured.
    pub conditions: Conditions,
}

/// RMS sums and the deviation bound, sample by sample.
struct Tracker {
    base: usize,
    platform: usize,
    base0: [f64; 3],
    platform0: [f64; 3],
    sums: [[f64; 3]; 2],
    samples: usize,
    max_deviation: f64,
    exceeded: Option<f64>,
}

impl Observer for Tracker {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        let mut norm = 0.0;
        for a in 0..3 {
            let db = s.q[7 * self.base + a] - self.base0[a];
            let dp = s.q[7 * self.platform + a] - self.platform0[a];
            self.sums[0][a] += db * db;
            self.sums[1][a] += dp * dp;
            norm += dp * dp;
        }
        let norm = norm.sqrt();
        self.max_deviation = self.max_deviation.max(norm);
        if norm > DEVIATION_BOUND && self.exceeded.is_none() {
            self.exceeded = Some(s.t);
        }
        self.samples += 1;
        if self.exceeded.is_some() {
            // stop the run: it is not bounded
            return Err(std::io::Error::other(format!(
                "platform deviation {norm:.3} m beyond {DEVIATION_BOUND} m at t = {:.2} s",
                s.t
            )));
        }
        Ok(())
    }
}

fn name_of_ideal(mode: IdealMode) -> &'static str {
    match mode {
        IdealMode::Extrapolate => "extrapolate",
        IdealMode::Hold => "hold",
    }
}

fn name_of_servo(s: Servo) -> &'static str {
    match s {
        Servo::Continuous => "continuous",
        Servo::Sampled => "sampled",
    }
}

/// Runs one case: `run` with the controller's ideal mode, servo, period and noise replaced.
pub fn run_case(
    model: &dyn Model,
    scene: &Scene,
    run: &Run,
    (ideal, servo, period, noise): (IdealMode, Servo, f64, f64),
) -> Result<Case, ExperimentError> {
    let mut run = run.clone();
    let misfit = |message: &str| ExperimentError::Scene {
        run: run.name.clone(),
        message: message.to_string(),
    };
    let controller = run
        .controller
        .as_mut()
        .ok_or_else(|| misfit("the study needs a run with a controller"))?;
    controller.ideal = ideal;
    controller.servo = servo;
    controller.period = period;
    controller.lag = controller.lag.min(period);
    controller.measurement_noise = noise;
    let lag = controller.lag;
    let hexapod = scene.hexapod.as_ref().ok_or_else(|| misfit("no hexapod"))?;
    let BodyRef::Body(base) = hexapod.base else {
        return Err(misfit("the study needs a moving base"));
    };
    let platform = hexapod.platform;
    let mut experiment = prepare_experiment(model, scene, &run)?;
    experiment.inputs.stop_outside_stroke(scene);
    let q0 = &experiment.start.q;
    let at = |k: usize| [q0[7 * k], q0[7 * k + 1], q0[7 * k + 2]];
    let mut tracker = Tracker {
        base,
        platform,
        base0: at(base),
        platform0: at(platform),
        sums: [[0.0; 3]; 2],
        samples: 0,
        max_deviation: 0.0,
        exceeded: None,
    };
    let mut settings = SimulationSettings {
        method: Method::Dopri5,
        handling: ConstraintHandling::Partitioning,
        t_end: run.t_end,
        ..SimulationSettings::default()
    };
    settings.step.rtol = TOLERANCE;
    settings.step.atol = TOLERANCE;
    let start = experiment.start.clone();
    let wall = std::time::Instant::now();
    let result = simulate(
        model,
        scene,
        &mut experiment.inputs,
        &start,
        &settings,
        &mut tracker,
    );
    let (failure, t_final) = match &result {
        Ok(done) => (None, done.state.t),
        Err(f) => (Some(f.to_string()), f.last_good.state.t),
    };
    let n = tracker.samples.max(1) as f64;
    let rms = |i: usize| std::array::from_fn(|a| (tracker.sums[i][a] / n).sqrt());
    Ok(Case {
        ideal: name_of_ideal(ideal).to_string(),
        servo: name_of_servo(servo).to_string(),
        period,
        lag,
        noise,
        bounded: failure.is_none(),
        failure,
        t_final,
        platform_rms: rms(1),
        base_rms: rms(0),
        max_platform_deviation: tracker.max_deviation,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// Runs the whole study on `run` of `scene`; `progress` hears of every case as it finishes.
pub fn run_study(
    model: &dyn Model,
    scene: &Scene,
    run: &Run,
    mut progress: impl FnMut(&Case),
) -> Result<Study, ExperimentError> {
    let conditions = Conditions::start();
    let combinations = [
        (IdealMode::Extrapolate, Servo::Continuous),
        (IdealMode::Extrapolate, Servo::Sampled),
        (IdealMode::Hold, Servo::Continuous),
        (IdealMode::Hold, Servo::Sampled),
    ];
    let mut cases = Vec::new();
    let mut largest = Vec::new();
    for (ideal, servo) in combinations {
        let mut stable_up_to = None;
        let mut all_so_far = true;
        for period in PERIODS {
            let case = run_case(model, scene, run, (ideal, servo, period, 0.0))?;
            progress(&case);
            all_so_far &= case.bounded;
            if all_so_far {
                stable_up_to = Some(period);
            }
            cases.push(case);
        }
        largest.push((
            format!("{}/{}", name_of_ideal(ideal), name_of_servo(servo)),
            stable_up_to,
        ));
    }
    let mut noise = Vec::new();
    for period in NOISE_PERIODS {
        for sigma in NOISE_LEVELS {
            let case = run_case(
                model,
                scene,
                run,
                (IdealMode::Extrapolate, Servo::Continuous, period, sigma),
            )?;
            progress(&case);
            noise.push(case);
        }
    }
    let own = run.controller.as_ref().map_or(String::new(), |c| {
        format!("{}/{}", name_of_ideal(c.ideal), name_of_servo(c.servo))
    });
    Ok(Study {
        scene: scene.name.clone(),
        run: run.name.clone(),
        t_end: run.t_end,
        lag: run.controller.as_ref().map_or(0.0, |c| c.lag),
        own_combination: own,
        cases,
        largest_stable_period: largest,
        noise,
        deviation_bound: DEVIATION_BOUND,
        conditions: conditions.finish(),
    })
}

fn cell(case: &Case) -> String {
    if case.bounded {
        let [x, y, z] = case.platform_rms.map(|v| v * 1e3);
        format!("{x:.2} / {y:.2} / {z:.3}")
    } else {
        format!("diverged at {:.1} s", case.t_final)
    }
}

impl Study {
    /// The study as markdown: the stability table, the largest stable periods, the noise table.
    pub fn markdown(&self) -> String {
        let mut out = format!(
            "# Stability study: {} / {}\n\nEach cell: the {} s run bounded (no solver failure, \
             legs within the stroke, platform within {} m of its ideal position) with the \
             platform's RMS deviation X / Y / Z in mm, or the time it diverged. Dopri5 at \
             tolerance {TOLERANCE:e}; lag min({} s, T). {}\n\n| reference / servo |",
            self.scene,
            self.run,
            self.t_end,
            self.deviation_bound,
            self.lag,
            self.conditions.sentence()
        );
        for p in PERIODS {
            out += &format!(" T = {p} s |");
        }
        out += "\n|---|";
        out += &"---|".repeat(PERIODS.len());
        out += "\n";
        for (combination, _) in &self.largest_stable_period {
            out += &format!("| {combination} |");
            for case in self
                .cases
                .iter()
                .filter(|c| &format!("{}/{}", c.ideal, c.servo) == combination)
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
                    PERIODS[0]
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
        for period in NOISE_PERIODS {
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
    /// period and the first unstable one with the time it diverged, the range of the bounded
    /// cases' platform RMS, and the noise cases.
    pub fn summary(&self) -> String {
        let periods: Vec<String> = PERIODS.iter().map(|p| p.to_string()).collect();
        let mut out = format!(
            "`{}` run `{}` ({} s) for every reference × servo at the periods T = {} s, stopped as \
             soon as a leg leaves its stroke, the solver fails or the platform strays {} m from its \
             ideal position (Dopri5 at tolerance {TOLERANCE:e}, lag min({} s, T)). {}\n\n\
             | reference / servo | largest stable T (s) | first unstable T (s), diverged at |\n\
             |---|---|---|\n",
            self.scene,
            self.run,
            self.t_end,
            periods.join(", "),
            self.deviation_bound,
            self.lag,
            self.conditions.sentence()
        );
        for (combination, largest) in &self.largest_stable_period {
            let first_unstable = self
                .cases
                .iter()
                .filter(|c| &format!("{}/{}", c.ideal, c.servo) == combination)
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
                    "{} ({:.1} s)",
                    c.period, c.t_final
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
            .filter(|c| NOISE_PERIODS.contains(&c.period));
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
            .build_cartesian_2d(0.0..0.21, (lo..hi).log_scale())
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
                .filter(|c| &format!("{}/{}", c.ideal, c.servo) == combination)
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
            max_platform_deviation: 0.05,
            wall_s: 1.0,
        }
    }

    /// extrapolate/continuous bounded up to 0.08 s and diverging at 0.1 s; hold/continuous
    /// bounded at 0.01 s, diverging at 0.02 s and bounded again at 0.05 s (the largest stable
    /// period is the last of an unbroken run from the shortest); sampled diverging at once.
    fn study() -> Study {
        let mut cases = Vec::new();
        for p in PERIODS {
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
            deviation_bound: DEVIATION_BOUND,
            conditions: Conditions::start().finish(),
        }
    }

    #[test]
    fn the_summary_gives_each_combinations_stable_and_first_unstable_period() {
        let text = study().summary();
        let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(
            rows[1],
            "| extrapolate / continuous (the run's own) | 0.08 | 0.1 (57.0 s) |"
        );
        assert_eq!(rows[2], "| hold / continuous | 0.01 | 0.02 (54.0 s) |");
        assert_eq!(rows[3], "| extrapolate / sampled | none | 0.01 (1.4 s) |");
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
