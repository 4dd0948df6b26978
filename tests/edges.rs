//! The edges where the FMU was once silently wrong while every call returned OK: a
//! running extreme recorded at a point the motion never passed (Model Exchange at an
//! input jump, a co-simulation master's probe of an input), an integrator that froze
//! `x` and then gave NaN far outside the spring's range, and tolerances it cannot
//! honour. Each test failed on the code before the fix (the numbers in the comments are
//! what it gave then). Through the built library's raw C API (tests/common).

mod common;

use common::{DISCARD, ERROR, Instance, OK, WARNING, vr};

/// Every Real output, the extremes included.
const ALL_OUTPUTS: [u32; 18] = [
    vr::X,
    vr::V,
    vr::A_BODY,
    vr::F_SPRING,
    vr::F_FRICTION,
    vr::F_BASE,
    vr::E_DISSIPATED,
    vr::X_MAX,
    vr::X_MIN,
    vr::A_BODY_PEAK,
    vr::A_BODY_MAX,
    vr::A_BODY_MIN,
    vr::F_BASE_MAX,
    vr::F_BASE_MIN,
    vr::X_BASE,
    vr::V_BASE,
    vr::A_BASE,
    vr::F_EXT,
];

/// The running extremes: x_max, x_min, a_body_peak, a_body_max, a_body_min,
/// F_base_max, F_base_min.
const EXTREMES: &[u32] = ALL_OUTPUTS.split_at(7).1.split_at(7).0;

fn reals(f: &Instance, vrs: &[u32]) -> Vec<f64> {
    let (s, v) = f.get_reals(vrs);
    assert_eq!(s, OK, "{:?}", f.messages());
    v
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// A body held by constant friction at the neutral position (`v_start = 0`,
/// `friction_model = 1`): it sticks until the base's acceleration exceeds
/// `b0 / (2 m) = 11.78 m/s2` either way.
fn stuck_body(f: &Instance) {
    assert_eq!(f.set_integer(vr::FRICTION_MODEL, 1), OK);
    assert_eq!(f.set_real(vr::V_START, 0.0), OK);
}

// ---------------------------------------------------------------------------------
// A probe of an input leaves no trace (Co-Simulation)
// ---------------------------------------------------------------------------------

/// A master that iterates on the interface (an algebraic loop, FMI 3.0 Event Mode)
/// sets an input, reads the outputs that depend on it directly, and sets it back. At
/// t = 0.05 s, `a_base = 60` would break the stuck body away; set back to 0 before
/// the next step, it never acts. Before the fix the probe stayed in the extremes:
/// a_body_max 11.857 and F_base_min -290.9 N instead of 0 and m g = 1402.8 N.
#[test]
fn a_probed_input_set_back_leaves_no_trace_bit_for_bit() {
    for (name, setup) in [
        ("edge_probe_stuck", stuck_body as fn(&Instance)),
        ("edge_probe_impact", |_: &Instance| {}),
    ] {
        let run = |probe: bool| {
            let f = Instance::new(&format!("{name}_{probe}"));
            setup(&f);
            f.initialize();
            let mut samples = Vec::new();
            for i in 0..200 {
                if probe && i == 50 {
                    assert_eq!(f.set_real(vr::A_BASE, 60.0), OK);
                    // The probe shows the point the new input makes: the body breaks
                    // away (sliding up, a_body = a_base + x'' with friction b0/2).
                    let shown = reals(&f, &[vr::A_BODY, vr::A_BODY_MAX]);
                    assert!(shown[0].is_finite() && shown[1] >= shown[0], "{shown:?}");
                    assert_eq!(f.set_real(vr::A_BASE, 0.0), OK);
                }
                assert_eq!(f.do_step(f64::from(i) * 1e-3, 1e-3), OK);
                samples.push(reals(&f, &ALL_OUTPUTS));
            }
            samples
        };
        let (plain, probed) = (run(false), run(true));
        for (i, (a, b)) in plain.iter().zip(&probed).enumerate() {
            assert_eq!(bits(a), bits(b), "{name}: step {i}: {a:?} vs {b:?}");
        }
    }
    // The stuck body's extremes: it never moved.
    let f = Instance::new("edge_probe_values");
    stuck_body(&f);
    f.initialize();
    assert_eq!(f.run(0.0, 1e-3, 50).0, OK);
    assert_eq!(f.set_real(vr::A_BASE, 60.0), OK);
    assert_eq!(f.set_real(vr::A_BASE, 0.0), OK);
    assert_eq!(f.run(0.05, 1e-3, 50).0, OK);
    let e = reals(&f, &[vr::A_BODY_MAX, vr::A_BODY_MIN, vr::F_BASE_MIN]);
    let m_g = 142.85 * 9.82;
    assert_eq!(e[..2], [0.0, 0.0], "{e:?}");
    assert!(
        (e[2] - m_g).abs() < 1e-9 * m_g,
        "F_base_min {} vs m g {m_g}",
        e[2]
    );
}

/// An input that is set and kept acts from the time it was set: the stuck body
/// breaks away at t = 0.05 s under a_base = 60 (above the 11.78 m/s2 threshold), the
/// outputs read right after the set show it, and the step that follows starts from
/// that point, so the extremes then hold it.
#[test]
fn an_input_that_is_kept_acts_from_when_it_was_set() {
    let f = Instance::new("edge_kept_input");
    stuck_body(&f);
    f.initialize();
    assert_eq!(f.run(0.0, 1e-3, 50).0, OK);
    assert_eq!(f.set_real(vr::A_BASE, 60.0), OK);
    let shown = reals(&f, &[vr::A_BODY, vr::F_BASE]);
    let (s, stuck) = f.get_boolean(vr::STUCK);
    assert_eq!(
        (s, stuck),
        (OK, false),
        "the new input breaks the body away"
    );
    assert_eq!(f.do_step(0.05, 1e-3), OK);
    // The right limit at 0.05 s is on the trajectory now: the extremes hold it.
    let e = reals(&f, &[vr::A_BODY_MAX, vr::F_BASE_MIN]);
    assert!(e[0] >= shown[0] && e[1] <= shown[1], "{e:?} vs {shown:?}");
    // Sliding up under a_base = 60: a_body = g - (R - f)/m with R(0) ~ m g and
    // f = b0/2, i.e. about b0/(2 m) = 11.78 m/s2, whatever the base does.
    assert!(
        (shown[0] - 0.5 * 3366.69 / 142.85).abs() < 0.5,
        "a_body {}",
        shown[0]
    );
}

// ---------------------------------------------------------------------------------
// Model Exchange's extremes at an input jump equal Co-Simulation's
// ---------------------------------------------------------------------------------

/// A Model Exchange importer as FMI 2.0 prescribes it (section 3.2.4), with forward
/// Euler steps of `h` and an input jump at `t_jump`: after each accepted step
/// fmi2CompletedIntegratorStep, then at a state event (an indicator changed sign)
/// or at the jump fmi2EnterEventMode, the new input (at the jump),
/// fmi2NewDiscreteStates until converged, fmi2EnterContinuousTimeMode. Returns the
/// extremes at `t_end`.
fn model_exchange_run(
    name: &str,
    setup: impl Fn(&Instance),
    input: u32,
    (before, after): (f64, f64),
    t_jump: f64,
    t_end: f64,
    h: f64,
) -> Vec<f64> {
    let f = Instance::model_exchange(name, false).expect("fmi2Instantiate(ModelExchange)");
    setup(&f);
    assert_eq!(f.set_real(input, before), OK);
    assert_eq!(f.setup(None, 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.exit_init(), OK);
    let event_update = |f: &Instance| loop {
        let (s, info) = f.new_discrete_states();
        assert_eq!(s, OK, "{:?}", f.messages());
        if info.newDiscreteStatesNeeded == 0 {
            break;
        }
    };
    event_update(&f);
    // SAFETY (each call below): a live ME instance, arrays of the model's sizes.
    let api = f.api;
    assert_eq!(
        unsafe { (api.enter_continuous_time_mode.unwrap())(f.c) },
        OK
    );
    let mut x = [0.0; 5];
    let mut dx = [0.0; 5];
    let mut t = 0.0;
    let mut jumped = false;
    let mut z = [0.0; qzs_isolator::model::indicators::EVENT_INDICATORS];
    assert_eq!(
        unsafe { (api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), z.len()) },
        OK
    );
    let mut z_before = z;
    while t < t_end - 0.5 * h {
        let step = if !jumped && t + h > t_jump {
            t_jump - t
        } else {
            h
        };
        assert_eq!(
            unsafe { (api.get_continuous_states.unwrap())(f.c, x.as_mut_ptr(), 5) },
            OK
        );
        assert_eq!(
            unsafe { (api.get_derivatives.unwrap())(f.c, dx.as_mut_ptr(), 5) },
            OK
        );
        for (xi, di) in x.iter_mut().zip(dx) {
            *xi += step * di;
        }
        t = if step == h { t + h } else { t_jump };
        assert_eq!(unsafe { (api.set_time.unwrap())(f.c, t) }, OK);
        assert_eq!(
            unsafe { (api.set_continuous_states.unwrap())(f.c, x.as_ptr(), 5) },
            OK
        );
        let (mut enter, mut terminate) = (0, 0);
        assert_eq!(
            unsafe { (api.completed_integrator_step.unwrap())(f.c, 1, &mut enter, &mut terminate) },
            OK
        );
        assert_eq!(
            unsafe { (api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), z.len()) },
            OK
        );
        let state_event = z
            .iter()
            .zip(&z_before)
            .any(|(a, b)| (*a > 0.0) != (*b > 0.0));
        let time_event = !jumped && t == t_jump;
        if state_event || time_event {
            assert_eq!(unsafe { (api.enter_event_mode.unwrap())(f.c) }, OK);
            if time_event {
                jumped = true;
                assert_eq!(f.set_real(input, after), OK);
            }
            event_update(&f);
            assert_eq!(
                unsafe { (api.enter_continuous_time_mode.unwrap())(f.c) },
                OK
            );
            assert_eq!(
                unsafe { (api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), z.len()) },
                OK
            );
        }
        z_before = z;
    }
    reals(&f, EXTREMES)
}

/// The same in Co-Simulation, with 1 ms communication steps.
fn co_simulation_run(
    name: &str,
    setup: impl Fn(&Instance),
    input: u32,
    (before, after): (f64, f64),
    t_jump: f64,
    t_end: f64,
) -> Vec<f64> {
    let f = Instance::quiet(name);
    setup(&f);
    assert_eq!(f.set_real(input, before), OK);
    f.initialize();
    let n_jump = (t_jump / 1e-3).round() as usize;
    assert_eq!(f.run(0.0, 1e-3, n_jump).0, OK);
    assert_eq!(f.set_real(input, after), OK);
    let n_end = (t_end / 1e-3).round() as usize;
    assert_eq!(f.run(t_jump, 1e-3, n_end - n_jump).0, OK);
    reals(&f, EXTREMES)
}

/// A case of an input jump: name, parameter setup, the input and its values
/// before and after.
type JumpCase = (&'static str, fn(&Instance), u32, (f64, f64));

/// The reported case: the stuck body, `a_base` 0 -> 15 m/s2 at t = 0.1 s, to 0.105 s.
/// CS: a_body_max 11.863 and F_base_min -291.8 N, between the jump's right limit
/// and 0.105 s (the body breaks away and slides up). Before the fix ME gave 15.000
/// and -740.0 N: the stuck mode with the new input, m (g - 15), a point the motion
/// never passes. The body moves only after the jump, so up to it Euler is exact.
#[test]
fn model_exchange_extremes_at_an_input_jump_are_co_simulations() {
    let cases: [JumpCase; 4] = [
        ("stuck_a_base_up", stuck_body, vr::A_BASE, (0.0, 15.0)),
        ("stuck_a_base_down", stuck_body, vr::A_BASE, (0.0, -15.0)),
        // Force coupling: a 50 kg base on its support (F_ext = weight of both, + up
        // is -), then a push down that breaks the body away.
        (
            "stuck_f_ext",
            |f| {
                stuck_body(f);
                assert_eq!(f.set_real(vr::M_BASE, 50.0), OK);
            },
            vr::F_EXT,
            (-(142.85 + 50.0) * 9.82, 3000.0),
        ),
        // A sliding body whose input jumps: both limits are on the trajectory.
        ("impact_a_base", |_| {}, vr::A_BASE, (0.0, 15.0)),
    ];
    for (name, setup, input, values) in cases {
        let me = model_exchange_run(
            &format!("edge_me_{name}"),
            setup,
            input,
            values,
            0.1,
            0.105,
            1e-6,
        );
        let cs = co_simulation_run(&format!("edge_cs_{name}"), setup, input, values, 0.1, 0.105);
        for (i, (a, b)) in me.iter().zip(&cs).enumerate() {
            // Euler's O(h) error where the body slides (after the jump, and in the
            // impact case before it too): measured 1.3e-6 m/s2 on a_body_max, which
            // the stuck cases take at 0.105 s, and 8e-9 m on x_min. The defect was
            // 3.1 m/s2 and 448 N.
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{name}: extreme #{i}: ME {a} vs CS {b} (ME {me:?}, CS {cs:?})"
            );
        }
        if name == "stuck_a_base_up" {
            // The published (issue) numbers of the CS run.
            assert!((cs[3] - 11.863).abs() < 1e-3, "a_body_max {}", cs[3]);
            assert!((cs[6] + 291.8).abs() < 0.1, "F_base_min {}", cs[6]);
        }
    }
}

// ---------------------------------------------------------------------------------
// Far outside the spring's range: right, or a Discard with the last good state
// ---------------------------------------------------------------------------------

/// The engineer's case: `x_start = -2`, `v_start = -5`, `a_base = 1000` with a
/// relative dip of 2e-16 every 7th step (an input change each time), 0.1 ms steps,
/// tanh spring. There the fit is saturated, `R = -(h + a)` to 1e-9 relative, so the
/// body accelerates uniformly at `g - a_base + (h + a)/m`: x(t) is a parabola, which
/// the integrator's error estimate sees as exact (0), and before the fix the steps
/// grew to 1e15 s: x froze for 622 of 1000 OK steps while v moved, and from
/// `x_start = -3.5` x became NaN after 840 OK steps. Now every step moves x, on the
/// parabola to 1e-6 m.
#[test]
fn a_uniformly_accelerated_body_far_outside_the_range_moves_on_its_parabola() {
    let (h, a, m, g) = (53500.0, 50302.12, 142.85, 9.82);
    let accel = g - 1000.0 + (h + a) / m;
    for x_start in [-2.0, -3.5] {
        let f = Instance::quiet(&format!("edge_parabola_{x_start}"));
        assert_eq!(
            f.set_reals(&[vr::X_START, vr::V_START], &[x_start, -5.0]),
            OK
        );
        assert_eq!(f.set_real(vr::A_BASE, 1000.0), OK);
        f.initialize();
        let mut x_before = x_start;
        for i in 1..=1000 {
            let a_base = if i % 7 == 0 {
                1000.0 * (1.0 - 2e-16)
            } else {
                1000.0
            };
            assert_eq!(f.set_real(vr::A_BASE, a_base), OK);
            assert_eq!(
                f.do_step(f64::from(i - 1) * 1e-4, 1e-4),
                OK,
                "{:?}",
                f.messages()
            );
            let t = f64::from(i) * 1e-4;
            let x = f.real(vr::X);
            let exact = x_start - 5.0 * t + 0.5 * accel * t * t;
            assert!(
                x < x_before,
                "x_start {x_start}, step {i}: x {x} did not move"
            );
            // 1e-6 m: the saturated fit's own variation (1e-9 of h + a over 0.1 s)
            // and the integrator's tolerance; measured 1e-10.
            assert!((x - exact).abs() < 1e-6, "step {i}: x {x} vs {exact}");
            x_before = x;
        }
    }
}

/// A solution that leaves the finite numbers inside a step gives fmi2Discard with a
/// message, and the state stays the last good one (finite, readable): the base's
/// acceleration of 1e300 m/s2 drives x past f64::MAX within 1e3 s.
#[test]
fn a_solution_that_leaves_the_finite_range_is_discarded_with_the_last_good_state() {
    for spring_model in [1, 3] {
        let f = Instance::quiet(&format!("edge_overflow_{spring_model}"));
        assert_eq!(f.set_integer(vr::SPRING_MODEL, spring_model), OK);
        assert_eq!(f.set_real(vr::A_BASE, 1e300), OK);
        f.initialize();
        let mark = f.mark();
        let status = f.do_step(0.0, 1e3);
        assert_eq!(status, DISCARD, "{:?}", f.messages_since(mark));
        assert!(
            f.logged_since(mark, &["fmi2DoStep", "the step ended early at t ="]),
            "{:?}",
            f.messages_since(mark)
        );
        let x = f.real(vr::X);
        assert!(x.is_finite(), "x {x}");
        // The master learns how far it got.
        let (s, reached) = f.last_successful_time();
        assert_eq!(s, OK);
        assert!((0.0..1e3).contains(&reached), "{reached}");
    }
}

// ---------------------------------------------------------------------------------
// Tolerances the integrator cannot honour
// ---------------------------------------------------------------------------------

/// Above 1e-3 the results lose their accuracy (tol 0.5 gave x_max 0.9665 m, +38 %,
/// before the fix); the FMU runs at 1e-3 and says so with fmi2Warning. Below 1e-14
/// double precision cannot meet the tolerance: refused with a message about the
/// tolerance (1e-20 used up the step budget: "the input is too extreme").
#[test]
fn loose_tolerances_are_clamped_with_a_warning_and_impossible_ones_refused() {
    let x_max_at = |name: &str, tol: f64, expected| {
        let f = Instance::new(name);
        let mark = f.mark();
        assert_eq!(
            f.setup(Some(tol), 0.0, Some(2.0)),
            expected,
            "{:?}",
            f.messages()
        );
        if expected == WARNING {
            assert!(
                f.logged_since(
                    mark,
                    &["fmi2SetupExperiment", &format!("tolerance = {tol}"), "1e-3"]
                ),
                "{:?}",
                f.messages_since(mark)
            );
        }
        assert_eq!(f.enter_init(), OK);
        assert_eq!(f.exit_init(), OK);
        assert_eq!(f.run(0.0, 1e-3, 2000).0, OK);
        f.real(vr::X_MAX)
    };
    let at_limit = x_max_at("edge_tol_limit", 1e-3, OK);
    for tol in [0.5, 1e-2, 0.999, 5.0] {
        let x_max = x_max_at(&format!("edge_tol_{tol}"), tol, WARNING);
        assert_eq!(
            x_max.to_bits(),
            at_limit.to_bits(),
            "tol {tol}: runs at 1e-3"
        );
    }
    // The paper's x_max 0.6999221 m (tolerance 1e-12); at 1e-3, 3e-6 m off (measured).
    assert!((at_limit - 0.699_922_1).abs() < 1e-4, "x_max {at_limit}");
    for tol in [1e-20, 1e-15, 0.0, -1e-8, f64::NAN, f64::INFINITY] {
        let f = Instance::new(&format!("edge_tol_refused_{tol}"));
        f.expect(ERROR, &["fmi2SetupExperiment", "tolerance", "1e-14"], |f| {
            f.setup(Some(tol), 0.0, None)
        });
    }
    // The smallest tolerance taken runs the paper's case.
    let f = Instance::new("edge_tol_min");
    assert_eq!(f.setup(Some(1e-14), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.exit_init(), OK);
    assert_eq!(f.run(0.0, 1e-2, 200).0, OK);
}
