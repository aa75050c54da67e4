//! Frequency response: the transmissibility from the wind force to the base's and the platform's
//! displacement, the amplitude of each displacement (m) per unit amplitude of a sinusoidal force
//! (N) along X, Y or Z on the wind's body, against frequency.
//!
//! - **Open loop** ([`open_loop`]): the plant as it is linearized, with its actuator forces held
//!   at the operating point's: `H(jω) = C (jω − A)⁻¹ E`. For a scene whose legs are locked
//!   (`fast-cabin-locked`, the `wind-locked` baseline) the platform rides with the base.
//! - **Closed loop, continuous-time limit** ([`continuous_loop`]): the PD law with every sample
//!   at once and no lag, i.e. the ideal leg lengths of the base's current pose and their rates:
//!   `u = Kp (L P x − C_l x) + Kv (L P_v x − C_l̇ x)` (the pieces of
//!   [`super::sampled::LoopParts`]; `P_v` picks the base's rates as `P` picks its pose), so
//!   `A_cl = A − B (Kp (C_l − L P) + Kv (C_l̇ − L P_v))` and `H(jω) = C (jω − A_cl)⁻¹ E`.
//! - **Sampled loop at the sampling instants** ([`sampled_loop`]): the period map of
//!   [`super::sampled`] with the forcing as extra states. Per wind axis two states
//!   `c = (cos ωt, sin ωt)` (`ċ = [[0, −ω], [ω, 0]] c`, unchanged by the events) drive the plant
//!   through `E`'s column, so one period maps `[X; c]` by `[[M, N], [0, R(ωT)]]`; the periodic
//!   response at the instants `kT⁻` is `X = Y c` with `Y R = M Y + N` (solved as
//!   `(Rᵀ ⊗ I − I ⊗ M) vec Y = vec N`), and a displacement `C Y c = a cos + b sin` has the
//!   amplitude `|(a, b)|`.

use model_spec::settings::ControllerSpec;
use nalgebra::{Complex, DMatrix};

use super::linearize::LinearModel;
use super::sampled::{active_states, LoopParts};
use super::LinearError;

/// The displacements a transmissibility is of: the base's and the platform's centre of mass.
pub const DISPLACEMENTS: [&str; 6] = [
    "base.X",
    "base.Y",
    "base.Z",
    "platform.X",
    "platform.Y",
    "platform.Z",
];

/// A transmissibility over a list of frequencies.
#[derive(Clone, Debug)]
pub struct Transmissibility {
    /// Hz.
    pub frequencies: Vec<f64>,
    /// Per frequency, `|H|` in m/N: rows [`DISPLACEMENTS`], columns the wind's X, Y, Z.
    pub magnitude: Vec<DMatrix<f64>>,
}

impl Transmissibility {
    /// `|H|` of the displacement `output` (an index into [`DISPLACEMENTS`]) to the wind axis
    /// `axis` (0–2), per frequency.
    pub fn curve(&self, output: usize, axis: usize) -> Vec<f64> {
        self.magnitude.iter().map(|m| m[(output, axis)]).collect()
    }
}

/// `n` frequencies spaced evenly in logarithm from `low` to `high` (Hz).
pub fn log_frequencies(low: f64, high: f64, n: usize) -> Vec<f64> {
    let step = (high / low).ln() / (n.max(2) - 1) as f64;
    (0..n.max(2))
        .map(|k| low * (step * k as f64).exp())
        .collect()
}

/// The rows of [`DISPLACEMENTS`] in `linear`'s outputs.
fn displacement_rows(linear: &LinearModel) -> Result<Vec<usize>, LinearError> {
    DISPLACEMENTS
        .iter()
        .map(|name| {
            linear
                .outputs
                .iter()
                .position(|o| o == name)
                .ok_or_else(|| {
                    LinearError::NotApplicable(format!(
                        "the linear model has no output {name} (a scene without a hexapod)"
                    ))
                })
        })
        .collect()
}

/// `|C (jω − A)⁻¹ E|` at each frequency (Hz).
fn continuous(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    c: &DMatrix<f64>,
    frequencies: &[f64],
) -> Result<Transmissibility, LinearError> {
    let n = a.nrows();
    let complex = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
    let (a, e, c) = (complex(a), complex(e), complex(c));
    let magnitude = frequencies
        .iter()
        .map(|f| {
            let jw = Complex::new(0.0, std::f64::consts::TAU * f);
            let resolvent = DMatrix::from_diagonal_element(n, n, jw) - &a;
            let x = resolvent.lu().solve(&e).ok_or_else(|| {
                LinearError::Singular(format!("jω − A is singular at {f} Hz (an undamped mode)"))
            })?;
            Ok((&c * x).map(|h| h.norm()))
        })
        .collect::<Result<_, LinearError>>()?;
    Ok(Transmissibility {
        frequencies: frequencies.to_vec(),
        magnitude,
    })
}

/// The open loop's transmissibility (module documentation).
pub fn open_loop(
    linear: &LinearModel,
    frequencies: &[f64],
) -> Result<Transmissibility, LinearError> {
    let c = linear.c.select_rows(&displacement_rows(linear)?);
    continuous(&linear.a, &linear.e, &c, frequencies)
}

/// The plant's `E` and the displacements' `C` over the states the loop keeps.
fn kept_plant(linear: &LinearModel) -> Result<(DMatrix<f64>, DMatrix<f64>), LinearError> {
    let kept = active_states(&linear.a);
    let c = linear
        .c
        .select_rows(&displacement_rows(linear)?)
        .select_columns(&kept);
    Ok((linear.e.select_rows(&kept), c))
}

/// The closed loop's transmissibility in the continuous-time limit of the PD law of `spec`
/// (module documentation); `parts` of `linear`.
pub fn continuous_loop(
    linear: &LinearModel,
    parts: &LoopParts,
    spec: &ControllerSpec,
    frequencies: &[f64],
) -> Result<Transmissibility, LinearError> {
    let (e, c) = kept_plant(linear)?;
    let states = parts.a.nrows();
    // the kept coordinates come first, their rates after them in the same order
    let mut rates = DMatrix::zeros(6, states);
    rates
        .columns_mut(states / 2, states / 2)
        .copy_from(&parts.sampled.columns(0, states / 2));
    let feedback = (&parts.lengths - &parts.ideal_legs * &parts.sampled) * spec.kp
        + (&parts.rates - &parts.ideal_legs * rates) * spec.kv;
    let closed = &parts.a - &parts.b * feedback;
    continuous(&closed, &e, &c, frequencies)
}

/// The sampled loop's transmissibility at the sampling instants, for `spec` at its period
/// (module documentation); `parts` of `linear`.
pub fn sampled_loop(
    linear: &LinearModel,
    parts: &LoopParts,
    spec: &ControllerSpec,
    frequencies: &[f64],
) -> Result<Transmissibility, LinearError> {
    let (e, c) = kept_plant(linear)?;
    let pieces = parts.pieces(spec)?;
    let size = pieces.generator.nrows();
    let total = size + 6;
    let (t, lag) = (spec.period, spec.lag);
    let embed = |m: &DMatrix<f64>| {
        let mut out = DMatrix::identity(total, total);
        out.view_mut((0, 0), (size, size)).copy_from(m);
        out
    };
    let (sample, lag_event) = (embed(&pieces.sample), embed(&pieces.lag_event));
    let magnitude = frequencies
        .iter()
        .map(|f| {
            let w = std::f64::consts::TAU * f;
            let mut g = DMatrix::zeros(total, total);
            g.view_mut((0, 0), (size, size))
                .copy_from(&pieces.generator);
            for axis in 0..3 {
                let cos = size + 2 * axis;
                g.view_mut((0, cos), (e.nrows(), 1))
                    .copy_from(&e.column(axis));
                g[(cos, cos + 1)] = -w;
                g[(cos + 1, cos)] = w;
            }
            let period = (&g * (t - lag)).exp() * &lag_event * (&g * lag).exp() * &sample;
            let m = period.view((0, 0), (size, size));
            let rotation = period.view((size, size), (2, 2)).into_owned();
            // (Rᵀ ⊗ I − I ⊗ M) vec Y = vec N, one right-hand side per axis
            let mut system = DMatrix::zeros(2 * size, 2 * size);
            for i in 0..2 {
                for j in 0..2 {
                    let mut block = system.view_mut((i * size, j * size), (size, size));
                    block.fill_diagonal(rotation[(j, i)]);
                    if i == j {
                        block -= &m;
                    }
                }
            }
            let mut rhs = DMatrix::zeros(2 * size, 3);
            for axis in 0..3 {
                for k in 0..2 {
                    rhs.view_mut((k * size, axis), (size, 1))
                        .copy_from(&period.view((0, size + 2 * axis + k), (size, 1)));
                }
            }
            let y = system.lu().solve(&rhs).ok_or_else(|| {
                LinearError::Singular(format!(
                    "the period map has a multiplier on the forcing's at {f} Hz"
                ))
            })?;
            let states = c.ncols();
            let mut out = DMatrix::zeros(c.nrows(), 3);
            for axis in 0..3 {
                let cos = &c * y.view((0, axis), (states, 1));
                let sin = &c * y.view((size, axis), (states, 1));
                for r in 0..c.nrows() {
                    out[(r, axis)] = cos[r].hypot(sin[r]);
                }
            }
            Ok(out)
        })
        .collect::<Result<_, LinearError>>()?;
    Ok(Transmissibility {
        frequencies: frequencies.to_vec(),
        magnitude,
    })
}
