//! The closed loop's transmissibility (`runtime::linear::response`) against the nonlinear
//! simulation of fast-cabin's `wind-fast` run, with the generated model.
//!
//! The run's wind is replaced by its mean plus one sinusoid along X at a chosen frequency (the
//! wind's own synthesis with a single harmonic in a band of zero width): the wind force's
//! spectrum is then one line, far above any noise, and the ratio of the platform's X
//! displacement's spectrum to the wind's at that line is the ratio of the two sinusoids'
//! amplitudes, fitted by least squares over whole periods once the start has died out. For a
//! linear(ized) loop that ratio is the transmissibility at that frequency, exactly what the
//! broadband wind's spectral ratio estimates there (with the noise of the other lines and of the
//! Y and Z winds, which this run leaves out). The run starts at the closed-loop trim, at rest under
//! the mean wind, so only the sinusoid's own start transient has to decay.

use model_spec::{find_scene, Scene};
use nalgebra::{DMatrix, DVector, Vector3};
use runtime::linear::linearize::linearize;
use runtime::linear::response::{continuous_loop, sampled_loop, DISPLACEMENTS};
use runtime::linear::sampled::LoopParts;
use runtime::linear::trim::closed_loop_trim;
use runtime::linear::wind_body;
use runtime::sim::{prepare_experiment, simulate, Observer, Sample, SimulationSettings, State};
use runtime::GeneratedModel;

/// The frequencies the run is driven at, Hz, and how long each run lasts, s: well clear of the
/// base's lightly damped sways, long enough for the start transient to decay.
const CASES: [(f64, f64); 2] = [(0.1, 120.0), (0.5, 80.0)];
/// The sinusoid's standard deviation, N (its amplitude is √2 times that).
const STD: f64 = 1000.0;
/// The part of each run the fit uses: its last so many seconds.
const WINDOW: f64 = 40.0;

/// The platform's X position at every output sample.
struct PlatformX {
    platform: usize,
    t: Vec<f64>,
    x: Vec<f64>,
}

impl Observer for PlatformX {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        self.t.push(s.t);
        self.x.push(s.q[7 * self.platform]);
        Ok(())
    }
}

/// The amplitude of the sinusoid at `f` (Hz) in `y(t)`, by least squares on `1, t, cos, sin`.
fn amplitude(t: &[f64], y: &[f64], f: f64) -> f64 {
    let w = std::f64::consts::TAU * f;
    let basis = DMatrix::from_fn(t.len(), 4, |i, j| match j {
        0 => 1.0,
        1 => t[i] - t[0],
        2 => (w * t[i]).cos(),
        _ => (w * t[i]).sin(),
    });
    let fit = basis
        .svd(true, true)
        .solve(&DVector::from_column_slice(y), 1e-12)
        .expect("least squares");
    fit[2].hypot(fit[3])
}

#[test]
fn a_sinusoidal_wind_moves_the_platform_as_the_closed_loop_transmissibility_says() {
    let scene = Scene::load(&find_scene("fast-cabin").expect("shipped")).expect("valid");
    let model = GeneratedModel::find(&scene.name).expect("compiled in");
    let run = scene.run("wind-fast").expect("the run").clone();
    let spec = run.controller.clone().expect("controlled");
    let point = closed_loop_trim(&model, &scene, &run).expect("trim");
    let linear = linearize(&model, &scene, &point, wind_body(&scene, &run)).expect("linear");
    let parts = LoopParts::new(&linear, &scene).expect("loop");
    let platform_x = DISPLACEMENTS
        .iter()
        .position(|d| *d == "platform.X")
        .expect("platform.X");
    let platform = scene.hexapod.as_ref().expect("hexapod").platform;
    for (f, t_end) in CASES {
        let sampled = sampled_loop(&linear, &parts, &spec, &[f]).expect("sampled");
        let continuous = continuous_loop(&linear, &parts, &spec, &[f]).expect("continuous");
        let predicted = sampled.magnitude[0][(platform_x, 0)];

        let mut sine = run.clone();
        sine.t_end = t_end;
        let wind = sine.wind.as_mut().expect("wind");
        wind.std = Vector3::new(STD, 0.0, 0.0);
        wind.frequencies = 1;
        wind.frequency_range = [f, f * (1.0 + 1e-12)];
        let mut experiment = prepare_experiment(&model, &scene, &sine).expect("prepared");
        let start = State {
            t: 0.0,
            q: point.q.clone(),
            qd: vec![0.0; point.q.len()],
        };
        let settings = SimulationSettings {
            t_end,
            output_interval: spec.period,
            ..SimulationSettings::default()
        };
        let mut record = PlatformX {
            platform,
            t: Vec::new(),
            x: Vec::new(),
        };
        simulate(
            &model,
            &scene,
            &mut experiment.inputs,
            &start,
            &settings,
            &mut record,
        )
        .expect("the run completes");
        // whole periods at the end of the run
        let periods = (WINDOW * f).floor() / f;
        let from = record.t.partition_point(|&t| t < t_end - periods - 1e-9);
        let (t, x) = (&record.t[from..], &record.x[from..]);
        let wind = experiment.inputs.wind().expect("wind");
        let force: Vec<f64> = t.iter().map(|&t| wind.force(t)[0]).collect();
        let measured = amplitude(t, x, f) / amplitude(t, &force, f);
        eprintln!(
            "{f} Hz: platform X / wind X {measured:.4e} m/N from the run, {predicted:.4e} sampled \
             loop, {:.4e} continuous limit",
            continuous.magnitude[0][(platform_x, 0)]
        );
        assert!(
            (measured / predicted - 1.0).abs() < 0.1,
            "{f} Hz: run {measured:e}, transmissibility {predicted:e}"
        );
    }
}
