//! Tests of the loop: energy and constraints over long runs, events against chained runs, state
//! events at their exact times, failures that keep finite output.

mod loop_tests {
    use super::super::*;
    use crate::constraints::ConstraintHandling;
    use crate::integrate::{Method, StepSettings};
    use crate::test_scenes::{body, pendulum, scene};
    use crate::ReferenceModel;
    use model_spec::BodyRef;
    use model_spec::Spring;
    use nalgebra::Vector3;
    use nalgebra::Vector4;

    /// `method` at rtol = atol = 1e-10 with partitioning, to `t_end`.
    fn tight(method: Method, t_end: f64) -> SimulationSettings {
        SimulationSettings {
            method,
            step: StepSettings {
                rtol: 1e-10,
                atol: 1e-10,
                ..StepSettings::default()
            },
            handling: ConstraintHandling::Partitioning,
            t_end,
            ..SimulationSettings::default()
        }
    }

    /// Keeps the last output sample's state.
    struct LastSample(f64, Vec<f64>, Vec<f64>);

    impl Observer for LastSample {
        fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
            *self = LastSample(s.t, s.q.to_vec(), s.qd.to_vec());
            Ok(())
        }
    }

    /// A projected run's sample at a step end is the step's projected state, not the end of
    /// the interpolant (which the projection moved away from).
    #[test]
    fn a_sample_at_a_step_end_is_the_projected_step_end() {
        let (model, q0, qd0) = pendulum(0.8, 1.5);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Rk4] {
            let mut settings = tight(method, 1.0);
            settings.handling = ConstraintHandling::Projection;
            settings.step.rtol = 1e-5;
            settings.step.atol = 1e-5;
            settings.step.fixed_step = (method == Method::Rk4).then_some(0.01);
            let mut last = LastSample(0.0, vec![], vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut ConstantInputs::new(vec![]),
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &settings,
                &mut last,
            )
            .expect("runs");
            assert_eq!(last.0, 1.0, "{}", method.name());
            assert_eq!(last.1, out.state.q, "{}", method.name());
            assert_eq!(last.2, out.state.qd, "{}", method.name());
        }
    }

    #[test]
    fn conservative_pendulum_keeps_its_energy_with_the_adaptive_methods() {
        let (model, q0, qd0) = pendulum(0.8, 1.5);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &tight(method, 20.0),
                &mut NoOutput,
            )
            .expect("runs");
            let d = &out.diagnostics;
            let e = d.energy.expect("a conservative scene");
            eprintln!(
                "{}: energy drift {:.2e} J (relative {:.2e}), |Φ| {:.1e}, |Φq q̇| {:.1e}, {} steps, {} f",
                method.name(),
                e.max_drift,
                e.relative_drift,
                d.max_constraint_residual,
                d.max_velocity_residual,
                d.integrator.accepted,
                d.integrator.rhs_evaluations
            );
            assert!(d.conservative);
            assert!(e.relative_drift < 1e-7, "{}: drift {e:?}", method.name());
            assert!(d.max_constraint_residual <= 1e-10);
            assert!(d.max_velocity_residual <= 1e-10);
        }
    }

    #[test]
    fn partitioning_repartitions_a_wide_swing_and_agrees_with_projection() {
        // tilted by 1.3 rad and spinning: the pendulum sweeps through poses where the first choice
        // of dependent coordinates becomes ill-conditioned
        let (model, q0, qd0) = pendulum(1.3, 4.0);
        let scene = model.scene().clone();
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let mut finals = Vec::new();
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let mut settings = tight(Method::Dopri5, 10.0);
            settings.handling = handling;
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            eprintln!(
                "{}: {} repartitions, |Φ| {:.1e}",
                handling.name(),
                out.diagnostics.repartitions,
                out.diagnostics.max_constraint_residual
            );
            if handling == ConstraintHandling::Partitioning {
                assert!(out.diagnostics.repartitions > 0);
            }
            assert!(out.diagnostics.max_constraint_residual <= 1e-10);
            finals.push(out.state.q);
        }
        let diff = finals[0]
            .iter()
            .zip(&finals[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("partitioning vs projection after 10 s: {diff:.1e}");
        assert!(diff < 1e-6, "{diff}");
    }

    #[test]
    fn radau5_steps_over_a_stiff_damper_that_slows_the_explicit_methods() {
        // the pendulum with a stiff, heavily damped spring from its bob to the ground: a fast mode
        // of about −c/m = −3000 1/s that an explicit method must resolve for stability
        let (model, q0, qd0) = pendulum(0.4, 0.0);
        let mut scene = model.scene().clone();
        let bob = Vector3::new(q0[0], q0[1], q0[2]);
        scene.springs.push(Spring {
            name: "stiff".to_string(),
            body_i: BodyRef::Ground,
            point_i: bob + Vector3::new(0.0, 1.0, 0.0),
            body_j: BodyRef::Body(0),
            point_j: Vector3::zeros(),
            stiffness: 1e5,
            damping: 1e4,
            rest_length: 1.0,
            tension_only: false,
        });
        let model = ReferenceModel::new(&scene);
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let mut steps = Vec::new();
        for method in [Method::Dopri5, Method::Radau5] {
            let mut settings = tight(method, 2.0);
            settings.step.rtol = 1e-6;
            settings.step.atol = 1e-6;
            let mut inputs = ConstantInputs::new(vec![]);
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let st = out.diagnostics.integrator;
            eprintln!(
                "{}: {} steps, {} rejected, {} f, {} Newton, {} Jacobians",
                method.name(),
                st.accepted,
                st.rejected,
                st.rhs_evaluations,
                st.newton_iterations,
                st.jacobian_evaluations
            );
            steps.push(st.accepted);
        }
        assert!(
            steps[1] * 10 < steps[0],
            "radau5 {} vs dopri5 {} steps",
            steps[1],
            steps[0]
        );
    }

    /// Constant (zero) inputs with a velocity kick at given times.
    struct Kicks {
        times: Vec<f64>,
        applied: usize,
        kick: f64,
    }

    impl Inputs for Kicks {
        fn actuator_forces(
            &mut self,
            _t: f64,
            _q: &[f64],
            _qd: &[f64],
            _u: &mut [f64],
        ) -> Result<(), InputError> {
            Ok(())
        }
    }

    impl Events for Kicks {
        fn next_time_event(&self, t: f64) -> Option<f64> {
            self.times[self.applied..]
                .iter()
                .copied()
                .find(|&te| te >= t)
        }
        fn apply_time_event(
            &mut self,
            _t: f64,
            _q: &mut [f64],
            qd: &mut [f64],
        ) -> Result<(), InputError> {
            qd[1] += self.kick;
            self.applied += 1;
            Ok(())
        }
    }

    #[test]
    fn events_at_the_start_and_at_one_second_equal_chained_runs() {
        let (model, q0, qd0) = pendulum(0.5, 1.0);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Rk4] {
            let mut settings = tight(method, 2.0);
            settings.step.fixed_step = (method == Method::Rk4).then_some(1e-3);
            // kicks at the start and at 1 s
            let mut with_event = Kicks {
                times: vec![0.0, 1.0],
                applied: 0,
                kick: 0.4,
            };
            let one = simulate(
                &model,
                &scene,
                &mut with_event,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            assert_eq!(one.diagnostics.time_events, 2);
            let mut qd_kicked = qd0.clone();
            qd_kicked[1] += 0.4;
            let mut none = Kicks {
                times: vec![],
                applied: 0,
                kick: 0.0,
            };
            settings.t_end = 1.0;
            let first = simulate(
                &model,
                &scene,
                &mut none,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd_kicked,
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let (q1, mut qd1) = (first.state.q.clone(), first.state.qd.clone());
            with_event
                .apply_time_event(1.0, &mut q1.clone(), &mut qd1)
                .unwrap();
            settings.t_end = 2.0;
            let second = simulate(
                &model,
                &scene,
                &mut none,
                &State {
                    t: 1.0,
                    q: q1.clone(),
                    qd: qd1.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let diff = one
                .state
                .q
                .iter()
                .chain(&one.state.qd)
                .zip(second.state.q.iter().chain(&second.state.qd))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{}: event run vs chained runs differ by {diff:.1e}",
                method.name()
            );
            // DOPRI5's restart at the event keeps its step size where the chained run's start
            // chooses one: their steps differ after 1 s, so they agree to the tolerance only
            let bound = if method == Method::Dopri5 {
                1e-10
            } else {
                1e-12
            };
            assert!(diff <= bound, "{}: {diff}", method.name());
        }
    }

    /// A 2 kg point-like body hanging on a tension-only spring (k = 800 N/m, l0 = 1 m) from the
    /// origin, at equilibrium and thrown upwards at `v0`.
    fn thrown_on_a_cable(v0: f64) -> (ReferenceModel, Vec<f64>, Vec<f64>, [f64; 2]) {
        let (m, k, l0, g) = (2.0, 800.0, 1.0, 9.81);
        let z_eq = -l0 - m * g / k;
        let mut bob = body(
            "bob",
            m,
            Vector3::new(0.0, 0.0, z_eq),
            Vector4::new(1.0, 0.0, 0.0, 0.0),
        );
        bob.inertia = nalgebra::Matrix3::identity() * 0.01;
        let mut sc = scene(vec![bob], vec![]);
        sc.springs.push(Spring {
            name: "cable".to_string(),
            body_i: BodyRef::Ground,
            point_i: Vector3::zeros(),
            body_j: BodyRef::Body(0),
            point_j: Vector3::zeros(),
            stiffness: k,
            damping: 0.0,
            rest_length: l0,
            tension_only: true,
        });
        let q0 = vec![0.0, 0.0, z_eq, 1.0, 0.0, 0.0, 0.0];
        let mut qd0 = vec![0.0; 7];
        qd0[2] = v0;
        // taut: z − z_eq = (v0/ω) sin ωt reaches m g / k (l = l0); then a free flight back to l = l0
        let omega = (k / m).sqrt();
        let slack = (m * g / k * omega / v0).asin() / omega;
        let v_slack = v0 * (omega * slack).cos();
        let taut = slack + 2.0 * v_slack / g;
        (ReferenceModel::new(&sc), q0, qd0, [slack, taut])
    }

    #[test]
    fn a_thrown_mass_goes_slack_and_taut_at_the_exact_times() {
        let (model, q0, qd0, exact) = thrown_on_a_cable(1.5);
        let scene = model.scene().clone();
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut inputs = ConstantInputs::new(vec![]);
            let mut settings = tight(method, exact[1] + 0.1);
            settings.step.rtol = 1e-11;
            settings.step.atol = 1e-11;
            let out = simulate(
                &model,
                &scene,
                &mut inputs,
                &State {
                    t: 0.0,
                    q: q0.clone(),
                    qd: qd0.clone(),
                },
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let events = &out.diagnostics.state_events;
            eprintln!("{}: events {events:?}, exact {exact:?}", method.name());
            assert_eq!(events.len(), 2, "{}: {events:?}", method.name());
            assert!(!events[0].rising && events[1].rising);
            for (e, t) in events.iter().zip(exact) {
                assert!((e.t - t).abs() <= 1e-8, "{}: {} vs {t}", method.name(), e.t);
            }
            // an undamped cable is conservative (its potential is C¹ at the slack point)
            let drift = out.diagnostics.energy.expect("conservative").relative_drift;
            assert!(drift < 1e-7, "{}: energy drift {drift}", method.name());
        }
    }

    #[test]
    fn a_root_in_the_first_step_of_a_fixed_step_run_is_located() {
        // RK4 at h = 0.05 s: the slack point (0.0167 s) lies inside the very first step
        let (model, q0, qd0, exact) = thrown_on_a_cable(1.5);
        let scene = model.scene().clone();
        let mut settings = tight(Method::Rk4, 0.1);
        settings.step.fixed_step = Some(0.05);
        let mut inputs = ConstantInputs::new(vec![]);
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        let out = simulate(
            &model,
            &scene,
            &mut inputs,
            &start,
            &settings,
            &mut NoOutput,
        )
        .expect("runs");
        let events = &out.diagnostics.state_events;
        eprintln!("rk4 h = 0.05: {events:?}, exact {}", exact[0]);
        assert_eq!(events.len(), 1);
        // no error control: the root is as good as the cubic interpolant of the straddling step
        assert!((events[0].t - exact[0]).abs() < 1e-3, "{events:?}");
    }

    #[test]
    fn an_absurd_step_stops_with_an_error_and_finite_output() {
        let (model, q0, qd0) = pendulum(0.5, 1.0);
        let scene = model.scene().clone();
        // RK4 at h ω ≈ 3.5 (beyond its stability limit 2.8), no constraint handling: grows until the
        // model's system matrix breaks down or the numbers overflow
        let mut settings = SimulationSettings {
            method: Method::Rk4,
            handling: ConstraintHandling::None,
            t_end: 1000.0,
            ..SimulationSettings::default()
        };
        settings.step.fixed_step = Some(0.8);
        settings.step.max_step = 10.0;
        let mut inputs = ConstantInputs::new(vec![]);
        let mut samples = Recorder::default();
        let failure = simulate(
            &model,
            &scene,
            &mut inputs,
            &State {
                t: 0.0,
                q: q0.clone(),
                qd: qd0.clone(),
            },
            &settings,
            &mut samples,
        )
        .expect_err("diverges");
        eprintln!("{failure}");
        let SimulationError::Step { t, .. } = failure.error else {
            panic!("a step error: {failure}")
        };
        assert!(t > 0.0 && t < 1000.0 && t >= failure.last_good.state.t);
        assert!(failure.last_good.state.q.iter().all(|v| v.is_finite()));
        assert!(
            !samples.rows.is_empty(),
            "the samples before the failure are kept"
        );
        for row in &samples.rows {
            for v in row {
                assert!(v.is_finite(), "{row:?}");
            }
        }
    }

    #[test]
    fn projected_samples_are_left_alone_within_the_sample_tolerance() {
        // a sample every 2 ms, so that most of them fall inside a step, off its projected ends
        let (model, q0, qd0) = pendulum(0.8, 1.5);
        let scene = model.scene().clone();
        let settings = SimulationSettings {
            handling: ConstraintHandling::Projection,
            t_end: 5.0,
            output_interval: 0.002,
            ..SimulationSettings::default()
        };
        let mut samples = Recorder::default();
        let start = State {
            t: 0.0,
            q: q0,
            qd: qd0,
        };
        simulate(
            &model,
            &scene,
            &mut ConstantInputs::new(vec![]),
            &start,
            &settings,
            &mut samples,
        )
        .expect("runs");
        let residual = |row: &Vec<f64>| row[row.len() - 2];
        let largest = samples.rows.iter().map(residual).fold(0.0, f64::max);
        let off = samples
            .rows
            .iter()
            .filter(|row| residual(row) > 1e-12)
            .count();
        eprintln!(
            "{} samples, {off} left off the manifold, largest |Φ| {largest:.1e}",
            samples.rows.len()
        );
        assert!(
            largest <= SAMPLE_TOLERANCE * settings.step.atol,
            "{largest:e}"
        );
        assert!(
            off > samples.rows.len() / 4,
            "{off} samples left off the manifold"
        );
    }

    #[test]
    fn a_run_stops_cleanly_where_the_redundancy_found_at_the_start_changes() {
        // A ball joint at the origin and a rod of length 1 from the ground's (0, 0, 2) to the
        // body's (0, 0, 1): at the initial pose the rod lies along the lever arm, so its row
        // depends on the ball's and the normalization's and is left out; but it is not implied:
        // turning the body stretches the rod at second order. Spun about x, the run stops where
        // the rod's row is violated beyond REDUNDANT_ROWS_HOLD, naming it and its joint.
        let text = "name = \"ball-rod\"\ngravity = [0, 0, 0]\n\n\
            [[bodies]]\nname = \"b\"\nmass = 1.0\ninertia = [1, 1, 1]\nposition = [0, 0, 0]\n\n\
            [[joints]]\nname = \"ball\"\ntype = \"spherical\"\nbody_i = \"ground\"\nbody_j = \"b\"\n\
            point_i = [0, 0, 0]\npoint_j = [0, 0, 0]\n\n\
            [[joints]]\nname = \"rod\"\ntype = \"distance\"\nbody_i = \"ground\"\nbody_j = \"b\"\n\
            point_i = [0, 0, 2]\npoint_j = [0, 0, 1]\n";
        let scene = model_spec::Scene::from_toml_str(text, std::path::Path::new("ball-rod.toml"))
            .expect("valid scene");
        assert_eq!(scene.redundant_row_names(), ["rod.dist"]);
        let model = ReferenceModel::new(&scene);
        // ω = (1, 0, 0) rad/s at the identity: ṗ = ½ Eᵀ ω = (0, ½, 0, 0)
        let mut qd = vec![0.0; 7];
        qd[4] = 0.5;
        let start = State {
            t: 0.0,
            q: scene.initial_coordinates(),
            qd,
        };
        for handling in [
            ConstraintHandling::Projection,
            ConstraintHandling::Partitioning,
        ] {
            let settings = SimulationSettings {
                handling,
                ..tight(Method::Dopri5, 1.0)
            };
            let mut inputs = ConstantInputs::new(vec![]);
            let failure = simulate(
                &model,
                &scene,
                &mut inputs,
                &start,
                &settings,
                &mut NoOutput,
            )
            .expect_err("the rod stretches");
            eprintln!("{}: {failure}", handling.name());
            let SimulationError::RedundancyChanged {
                t,
                rows,
                joints,
                residual,
            } = &failure.error
            else {
                panic!("{}: {failure}", handling.name());
            };
            assert_eq!(rows, &["rod.dist"]);
            assert_eq!(joints, &["rod"]);
            // |Φ_rod| = 4 (1 − cos θ) ≈ 2 θ²: past 1e-6 at θ ≈ 7e-4 rad, within a step or two
            assert!(
                *residual > REDUNDANT_ROWS_HOLD && *residual < 1e-2,
                "{residual}"
            );
            assert!(*t > 0.0 && *t < 0.1, "{t}");
            assert!(failure.last_good.state.t < *t);
            let message = failure.to_string();
            assert!(message.contains("rod.dist") && message.contains("joints involved: rod"));
        }
    }

    /// Every number of every sample, one row per sample: t, q, q̇, u, residual, energy.
    #[derive(Default)]
    struct Recorder {
        rows: Vec<Vec<f64>>,
    }

    impl Observer for Recorder {
        fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
            let mut row = vec![s.t];
            row.extend(s.q.iter().chain(s.qd).chain(s.u));
            row.extend([s.constraint_residual, s.energy]);
            self.rows.push(row);
            Ok(())
        }
    }
}

mod fast_cabin_tests {
    use super::super::*;
    use crate::constraints::ConstraintHandling;
    use crate::integrate::{Method, StepSettings};
    use crate::state::body_parameters;
    use crate::Model;
    use crate::ReferenceModel;
    use model_spec::Scene;
    use nalgebra::Vector3;

    fn shipped(name: &str) -> Scene {
        let path = model_spec::find_scene(name).expect("shipped scene");
        Scene::load(&path).expect("valid scene")
    }

    /// The `held` run with a kick: the base moves at 0.2 m/s along x and turns at 0.02 rad/s about
    /// y (projected onto the constraints by [`simulate`]).
    fn kicked_held<M: Model + ?Sized>(model: &M, scene: &Scene) -> PreparedRun {
        let held = scene
            .settings
            .runs
            .iter()
            .find(|r| r.name == "held")
            .expect("a held run");
        let mut prepared = prepare_run(model, scene, held).expect("statics");
        let base = scene.body_index("base").expect("a base");
        let e = model_spec::kinematics::e_matrix(&body_parameters(&prepared.start.q, base));
        prepared.start.qd[7 * base] = 0.2;
        let pd = 0.5 * e.transpose() * Vector3::new(0.0, 0.02, 0.0);
        prepared.start.qd[7 * base + 3..7 * base + 7].copy_from_slice(pd.as_slice());
        prepared
    }

    /// Runs the kicked `held` fast-cabin to `t_end` with Adams (the paper's method) and `handling`.
    fn kicked_run<M: Model + ?Sized>(
        model: &M,
        scene: &Scene,
        handling: ConstraintHandling,
        t_end: f64,
    ) -> Diagnostics {
        let mut prepared = kicked_held(model, scene);
        let settings = SimulationSettings {
            method: Method::Adams,
            step: StepSettings {
                rtol: 1e-8,
                atol: 1e-10,
                ..StepSettings::default()
            },
            handling,
            t_end,
            ..SimulationSettings::default()
        };
        let out = simulate(
            model,
            scene,
            &mut prepared.inputs,
            &prepared.start,
            &settings,
            &mut NoOutput,
        )
        .expect("runs");
        let d = out.diagnostics;
        eprintln!(
            "{} to {t_end} s: {} steps, {} f, |Φ| {:.1e}, |Φq q̇| {:.1e}, |pᵀp − 1| {:.1e}, wall {:.2} s",
            handling.name(),
            d.integrator.accepted,
            d.integrator.rhs_evaluations,
            d.max_constraint_residual,
            d.max_velocity_residual,
            d.max_norm_error,
            d.wall_time_s,
        );
        d
    }

    /// Partitioning and projection hold ‖Φ‖ ≤ 1e-10 and |pᵀp − 1| ≤ 1e-12 over `t_end`; without
    /// handling the drift exceeds 1e-9 by `t_end` and grows (from `t_end / 4`).
    fn constraints_hold_and_drift_without_handling<M: Model + ?Sized>(
        model: &M,
        scene: &Scene,
        t_end: f64,
    ) {
        for handling in [
            ConstraintHandling::Partitioning,
            ConstraintHandling::Projection,
        ] {
            let d = kicked_run(model, scene, handling, t_end);
            assert!(
                d.max_constraint_residual <= 1e-10,
                "{}: {d:?}",
                handling.name()
            );
            assert!(
                d.max_velocity_residual <= 1e-10,
                "{}: {d:?}",
                handling.name()
            );
            assert!(d.max_norm_error <= 1e-12, "{}: {d:?}", handling.name());
        }
        let drift = |t: f64| {
            let d = kicked_run(model, scene, ConstraintHandling::None, t);
            d.max_constraint_residual.max(d.max_norm_error)
        };
        let (early, late) = (drift(0.25 * t_end), drift(t_end));
        assert!(
            late > 1e-9,
            "no handling drifts beyond the handled bounds: {late:e}"
        );
        assert!(
            late > 2.0 * early,
            "and the drift grows: {early:e} → {late:e}"
        );
    }

    #[test]
    fn kicked_fast_cabin_keeps_its_constraints_over_600_s_and_drifts_without_handling() {
        let scene = shipped("fast-cabin");
        let model =
            crate::generated_model::GeneratedModel::find("fast-cabin").expect("compiled in");
        constraints_hold_and_drift_without_handling(&model, &scene, 600.0);
    }

    #[test]
    fn generated_and_reference_models_give_the_same_kicked_run() {
        let scene = shipped("fast-cabin");
        let generated =
            crate::generated_model::GeneratedModel::find("fast-cabin").expect("compiled in");
        let reference = ReferenceModel::new(&scene);
        let finals: Vec<Vec<f64>> = [&generated as &dyn Model, &reference]
            .into_iter()
            .map(|model| {
                let mut prepared = kicked_held(model, &scene);
                let settings = SimulationSettings {
                    method: Method::Dopri5,
                    step: StepSettings {
                        rtol: 1e-8,
                        atol: 1e-10,
                        ..StepSettings::default()
                    },
                    handling: ConstraintHandling::Partitioning,
                    t_end: 2.0,
                    ..SimulationSettings::default()
                };
                simulate(
                    model,
                    &scene,
                    &mut prepared.inputs,
                    &prepared.start,
                    &settings,
                    &mut NoOutput,
                )
                .expect("runs")
                .state
                .q
            })
            .collect();
        let diff = finals[0]
            .iter()
            .zip(&finals[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("generated vs reference after 2 s: {diff:.1e} m");
        assert!(diff < 1e-8, "{diff}");
    }

    #[test]
    fn conservative_scene_keeps_its_energy_with_the_adaptive_methods() {
        let scene = shipped("conservative");
        let model =
            crate::generated_model::GeneratedModel::find("conservative").expect("compiled in");
        let kick = &scene.settings.runs[0];
        for method in [Method::Dopri5, Method::Adams, Method::Radau5] {
            let mut prepared = prepare_run(&model, &scene, kick).expect("run");
            let settings = SimulationSettings {
                method,
                step: StepSettings {
                    rtol: 1e-10,
                    atol: 1e-10,
                    ..StepSettings::default()
                },
                handling: ConstraintHandling::Partitioning,
                t_end: 600.0,
                ..SimulationSettings::default()
            };
            let out = simulate(
                &model,
                &scene,
                &mut prepared.inputs,
                &prepared.start,
                &settings,
                &mut NoOutput,
            )
            .expect("runs");
            let d = &out.diagnostics;
            let e = d.energy.expect("conservative");
            eprintln!(
                "{}: {} steps, {} f, energy drift {:.2e} J ({:.2e} of the kinetic energy), |Φ| {:.1e}, wall {:.2} s",
                method.name(),
                d.integrator.accepted,
                d.integrator.rhs_evaluations,
                e.max_drift,
                e.relative_drift,
                d.max_constraint_residual,
                d.wall_time_s
            );
            assert!(d.conservative);
            // over 600 s: the kick's kinetic energy (about 40 J) is tiny beside the stretched cables'
            // potential (about 6e6 J), whose round-off and tolerance-level errors dominate the drift
            // (measured 5.5e-6 Adams, 6.1e-6 DOPRI5, 2.2e-5 Radau5 of the kinetic energy, i.e.
            // below 2e-10 of the total)
            assert!(e.relative_drift < 5e-5, "{}: {e:?}", method.name());
            assert!(
                e.max_drift < 1e-9 * e.initial.abs(),
                "{}: {e:?}",
                method.name()
            );
        }
    }
}
