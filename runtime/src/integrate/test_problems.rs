//! Reference problems with known solutions, shared by the integrator tests.

use super::{Integrator, Method, OdeSystem, StepError, StepSettings};

/// A smooth nonlinear, non-autonomous system with a closed-form solution:
/// `y0' = y1, y1' = −y0` (cos t, −sin t), `y2' = y2 cos t` (exp(sin t)), `y3' = −y3²` (1/(1+t)).
pub struct Smooth;

impl Smooth {
    pub fn exact(t: f64) -> [f64; 4] {
        [t.cos(), -t.sin(), t.sin().exp(), 1.0 / (1.0 + t)]
    }
}

impl OdeSystem for Smooth {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
        dy[0] = y[1];
        dy[1] = -y[0];
        dy[2] = y[2] * t.cos();
        dy[3] = -y[3] * y[3];
        Ok(())
    }
}

/// Prothero–Robinson: `y' = λ (y − sin t) + cos t`, solution `sin t`, stiff for large `−λ`.
pub struct ProtheroRobinson {
    pub lambda: f64,
}

impl OdeSystem for ProtheroRobinson {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
        dy[0] = self.lambda * (y[0] - t.sin()) + t.cos();
        Ok(())
    }
}

/// Van der Pol's oscillator in Hairer's scaling, `y0' = y1`, `y1' = ((1 − y0²) y1 − y0)/ε`.
pub struct VanDerPol {
    pub epsilon: f64,
}

impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
        dy[0] = y[1];
        dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.epsilon;
        Ok(())
    }
}

/// Integrates `sys` from 0 to `t_end` and returns the max-norm error against `exact` at `t_end`.
pub fn final_error(
    integrator: &mut dyn Integrator,
    sys: &mut dyn OdeSystem,
    y0: &[f64],
    t_end: f64,
    exact: &[f64],
) -> f64 {
    integrator.start(sys, 0.0, y0).expect("start");
    while integrator.t() < t_end {
        integrator.step(sys, t_end).expect("step");
    }
    assert_eq!(integrator.t(), t_end, "the last step lands on the stop");
    integrator
        .y()
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Least-squares slope of log(error) against log(h): the measured convergence order.
pub fn measured_order(make: &dyn Fn(StepSettings) -> Box<dyn Integrator>, steps: &[f64]) -> f64 {
    let t_end = 10.0;
    let points: Vec<(f64, f64)> = steps
        .iter()
        .map(|&h| {
            let settings = StepSettings {
                fixed_step: Some(h),
                rtol: 1e-13,
                atol: 1e-13,
                max_step: f64::INFINITY,
                ..StepSettings::default()
            };
            let mut integ = make(settings);
            let err = final_error(
                integ.as_mut(),
                &mut Smooth,
                &Smooth::exact(0.0),
                t_end,
                &Smooth::exact(t_end),
            );
            eprintln!("  h = {h}: error {err:.3e}");
            (h.ln(), err.ln())
        })
        .collect();
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::super::Adams;
    use super::*;

    const STEPS: [f64; 4] = [0.1, 0.05, 0.025, 0.0125];

    fn assert_order(name: &str, measured: f64, theory: f64) {
        assert!(
            (measured - theory).abs() <= 0.3,
            "{name}: measured order {measured:.2}, theory {theory}"
        );
    }

    #[test]
    fn rk4_dopri5_radau5_have_their_orders() {
        for (method, theory) in [
            (Method::Rk4, 4.0),
            (Method::Dopri5, 5.0),
            (Method::Radau5, 5.0),
        ] {
            let p = measured_order(&|s| method.build(4, s), &STEPS);
            eprintln!("{}: measured order {p:.3}", method.name());
            assert_order(method.name(), p, theory);
        }
    }

    #[test]
    fn fixed_order_adams_has_order_k_plus_one() {
        for k in 1..=5 {
            let p = measured_order(&|s| Box::new(Adams::with_orders(4, s, k, k)), &STEPS);
            eprintln!("adams k = {k}: measured order {p:.3}");
            assert_order("adams", p, k as f64 + 1.0);
        }
    }

    #[test]
    fn adaptive_methods_meet_their_tolerance_and_dense_output_too() {
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut last = f64::INFINITY;
            for tol in [1e-5, 1e-8, 1e-11] {
                let settings = StepSettings {
                    rtol: tol,
                    atol: tol,
                    max_step: 1.0,
                    ..StepSettings::default()
                };
                let mut integ = method.build(4, settings);
                let t_end = 10.0;
                let mut sys = Smooth;
                integ.start(&mut sys, 0.0, &Smooth::exact(0.0)).unwrap();
                let mut dense_err: f64 = 0.0;
                let mut out = [0.0; 4];
                while integ.t() < t_end {
                    integ.step(&mut sys, t_end).unwrap();
                    let tm = 0.5 * (integ.t_previous() + integ.t());
                    integ.interpolate(tm, &mut out);
                    for (a, b) in out.iter().zip(Smooth::exact(tm)) {
                        dense_err = dense_err.max((a - b).abs());
                    }
                }
                let err = integ
                    .y()
                    .iter()
                    .zip(Smooth::exact(t_end))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let st = integ.stats();
                eprintln!(
                    "{} tol {tol:e}: error {err:.2e}, dense {dense_err:.2e}, {} steps, {} rejected, {} f",
                    method.name(),
                    st.accepted,
                    st.rejected,
                    st.rhs_evaluations
                );
                // global error within a modest multiple of the local tolerance (10 s of integration)
                assert!(
                    err < 300.0 * tol,
                    "{}: error {err} at tol {tol}",
                    method.name()
                );
                assert!(
                    dense_err < 300.0 * tol,
                    "{}: dense error {dense_err}",
                    method.name()
                );
                assert!(err < last, "error decreases with the tolerance");
                last = err;
            }
        }
    }

    #[test]
    fn adams_raises_its_order_at_tight_tolerance() {
        let settings = StepSettings {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 1.0,
            ..StepSettings::default()
        };
        let mut integ = Adams::new(4, settings);
        let mut sys = Smooth;
        integ.start(&mut sys, 0.0, &Smooth::exact(0.0)).unwrap();
        let mut highest = 0;
        while integ.t() < 10.0 {
            integ.step(&mut sys, 10.0).unwrap();
            highest = highest.max(integ.order());
        }
        assert!(highest >= 7, "highest order used {highest}");
    }

    #[test]
    fn radau5_takes_large_steps_on_a_stiff_problem() {
        let settings = StepSettings {
            rtol: 1e-6,
            atol: 1e-6,
            max_step: 10.0,
            ..StepSettings::default()
        };
        let mut integ = Method::Radau5.build(1, settings);
        let mut sys = ProtheroRobinson { lambda: -1e6 };
        let err = final_error(integ.as_mut(), &mut sys, &[0.0], 10.0, &[10f64.sin()]);
        let st = integ.stats();
        eprintln!("radau5 stiff: error {err:.2e}, {st:?}");
        assert!(err < 1e-5, "error {err}");
        // its step and evaluation counts are pinned in `step_and_evaluation_counts_are_pinned`
    }

    /// Restarting every 0.1 s (as at a controller's events) on the stiff Prothero–Robinson problem:
    /// `restart` keeps Radau IIA's Jacobian, so it evaluates far fewer than `start` does, at the
    /// same accuracy.
    #[test]
    fn radau5_restart_keeps_its_jacobian_across_events() {
        let settings = StepSettings {
            rtol: 1e-6,
            atol: 1e-6,
            ..StepSettings::default()
        };
        let run = |keep: bool| {
            let mut integ = Method::Radau5.build(1, settings);
            let mut sys = ProtheroRobinson { lambda: -1e6 };
            integ.start(&mut sys, 0.0, &[0.0]).expect("start");
            for k in 1..=50 {
                let t_event = 0.1 * k as f64;
                while integ.t() < t_event {
                    integ.step(&mut sys, t_event).expect("step");
                }
                let y = integ.y().to_vec();
                if keep {
                    integ.restart(&mut sys, t_event, &y).expect("restart");
                } else {
                    integ.start(&mut sys, t_event, &y).expect("start");
                }
            }
            (
                (integ.y()[0] - 5f64.sin()).abs(),
                integ.stats().jacobian_evaluations,
            )
        };
        let (kept_error, kept) = run(true);
        let (fresh_error, fresh) = run(false);
        eprintln!(
            "Jacobians: restart {kept}, start {fresh}; errors {kept_error:.1e}, {fresh_error:.1e}"
        );
        assert!(kept_error < 1e-5 && fresh_error < 1e-5);
        assert!(fresh >= 50 && kept < 10, "{kept} vs {fresh}");
    }

    #[test]
    fn radau5_solves_van_der_pol_at_epsilon_1e_6() {
        // Hairer & Wanner's reference solution at t = 2 (their test set, VDPOL, ε = 1e-6)
        let exact = [1.706_167_732_170_483, -0.892_809_701_024_797_5];
        let settings = StepSettings {
            rtol: 1e-8,
            atol: 1e-8,
            max_step: 1.0,
            ..StepSettings::default()
        };
        let mut integ = Method::Radau5.build(2, settings);
        let mut sys = VanDerPol { epsilon: 1e-6 };
        integ.start(&mut sys, 0.0, &[2.0, -0.66]).unwrap();
        while integ.t() < 2.0 {
            integ.step(&mut sys, 2.0).unwrap();
        }
        let st = integ.stats();
        let err0 = (integ.y()[0] - exact[0]).abs();
        let err1 = (integ.y()[1] - exact[1]).abs();
        eprintln!("radau5 VdP: errors {err0:.1e} {err1:.1e}, {st:?}");
        assert!(err0 < 1e-6 && err1 < 1e-5, "{err0} {err1}");
        // its step and evaluation counts are pinned in `step_and_evaluation_counts_are_pinned`
    }

    /// A reference problem of [`PINNED`]: the system, its initial value, end time and largest step.
    fn problem(name: &str) -> (Box<dyn OdeSystem>, Vec<f64>, f64, f64) {
        match name {
            "smooth" => (Box::new(Smooth), Smooth::exact(0.0).to_vec(), 10.0, 1.0),
            "prothero-robinson 1e4" => (
                Box::new(ProtheroRobinson { lambda: -1e4 }),
                vec![0.0],
                1.0,
                10.0,
            ),
            "prothero-robinson 1e6" => (
                Box::new(ProtheroRobinson { lambda: -1e6 }),
                vec![0.0],
                10.0,
                10.0,
            ),
            "van der pol 1e-3" => (
                Box::new(VanDerPol { epsilon: 1e-3 }),
                vec![2.0, -0.66],
                2.0,
                1.0,
            ),
            "van der pol 1e-6" => (
                Box::new(VanDerPol { epsilon: 1e-6 }),
                vec![2.0, -0.66],
                2.0,
                1.0,
            ),
            _ => panic!("no reference problem {name}"),
        }
    }

    /// Per reference problem and method, at a tolerance (rtol = atol; RK4: its fixed step, s), the
    /// counts [accepted steps, rejected steps, evaluations of f, Jacobians, LU factorizations,
    /// Newton iterations] of one integration from 0 to the problem's end. The explicit methods
    /// are left out of the problems they would need millions of steps for (stiffness 1e6).
    #[rustfmt::skip]
    const PINNED: &[(&str, Method, f64, [usize; 6])] = &[
        ("smooth",                 Method::Rk4,     1e-1, [100, 0, 401, 0, 0, 0]),
        ("smooth",                 Method::Dopri5,  1e-5, [26, 0, 158, 0, 0, 0]),
        ("smooth",                 Method::Dopri5,  1e-10, [238, 0, 1430, 0, 0, 0]),
        ("smooth",                 Method::Adams,   1e-5, [65, 4, 152, 0, 0, 0]),
        ("smooth",                 Method::Adams,   1e-10, [208, 3, 437, 0, 0, 0]),
        ("smooth",                 Method::Radau5,  1e-5, [36, 5, 427, 35, 82, 83]),
        ("smooth",                 Method::Radau5,  1e-10, [229, 0, 1773, 42, 214, 458]),
        ("prothero-robinson 1e4",  Method::Rk4,     2e-4, [5000, 0, 20001, 0, 0, 0]),
        ("prothero-robinson 1e4",  Method::Dopri5,  1e-6, [3025, 2, 18164, 0, 0, 0]),
        ("prothero-robinson 1e4",  Method::Adams,   1e-6, [5070, 738, 10906, 0, 0, 0]),
        ("prothero-robinson 1e4",  Method::Radau5,  1e-6, [6, 0, 33, 1, 12, 8]),
        ("prothero-robinson 1e6",  Method::Radau5,  1e-6, [7, 0, 37, 1, 14, 9]),
        ("van der pol 1e-3",       Method::Rk4,     1e-4, [20000, 0, 80001, 0, 0, 0]),
        ("van der pol 1e-3",       Method::Dopri5,  1e-6, [1413, 31, 8666, 0, 0, 0]),
        ("van der pol 1e-3",       Method::Adams,   1e-6, [2210, 299, 4747, 0, 0, 0]),
        ("van der pol 1e-3",       Method::Radau5,  1e-6, [266, 15, 2603, 184, 482, 654]),
        ("van der pol 1e-6",       Method::Radau5,  1e-8, [968, 14, 8754, 432, 1578, 2305]),
    ];

    /// What a change to an integrator costs or saves shows here: every count of [`PINNED`] must
    /// stay exactly as it is. After a deliberate change, paste the table the failure prints.
    #[test]
    fn step_and_evaluation_counts_are_pinned() {
        let mut table = String::new();
        let mut changed = Vec::new();
        for &(name, method, setting, pinned) in PINNED {
            let (mut sys, y0, t_end, max_step) = problem(name);
            let settings = StepSettings {
                rtol: setting,
                atol: setting,
                fixed_step: (method == Method::Rk4).then_some(setting),
                max_step,
                ..StepSettings::default()
            };
            let mut integ = method.build(y0.len(), settings);
            integ.start(sys.as_mut(), 0.0, &y0).expect("start");
            while integ.t() < t_end {
                integ.step(sys.as_mut(), t_end).expect("step");
            }
            let st = integ.stats();
            let counts = [
                st.accepted,
                st.rejected,
                st.rhs_evaluations,
                st.jacobian_evaluations,
                st.factorizations,
                st.newton_iterations,
            ];
            let method_path = format!("Method::{:?},", method);
            table += &format!(
                "        ({:<25} {method_path:<16} {setting:e}, {counts:?}),\n",
                format!("{name:?},")
            );
            if counts != pinned {
                changed.push(format!(
                    "{name} / {}: {pinned:?} → {counts:?}",
                    method.name()
                ));
            }
        }
        assert!(
            changed.is_empty(),
            "counts changed:\n{}\n\nthe whole table now:\n{table}",
            changed.join("\n")
        );
    }

    /// [`Smooth`], remembering the latest time it was evaluated at.
    struct Watched {
        latest: f64,
    }

    impl OdeSystem for Watched {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), StepError> {
            self.latest = self.latest.max(t);
            Smooth.rhs(t, y, dy)
        }
    }

    #[test]
    fn no_method_evaluates_past_its_stop() {
        for method in Method::ALL {
            let settings = StepSettings {
                rtol: 1e-8,
                atol: 1e-10,
                max_step: 10.0,
                ..StepSettings::default()
            };
            let mut integ = method.build(4, settings);
            let mut sys = Watched { latest: 0.0 };
            let stops = [1e-4, 0.3, 0.30001, 2.0];
            integ.start(&mut sys, 0.0, &Smooth::exact(0.0)).unwrap();
            for stop in stops {
                while integ.t() < stop {
                    integ.step(&mut sys, stop).unwrap();
                    assert!(
                        sys.latest <= stop * (1.0 + 1e-15),
                        "{}: {} > {stop}",
                        method.name(),
                        sys.latest
                    );
                }
                assert_eq!(integ.t(), stop);
                let y = integ.y().to_owned();
                integ.start(&mut sys, stop, &y).unwrap();
            }
        }
    }
}
