//! The run's records (`t_last_stick`, `residual_amplitude`, `in_valid_range`,
//! `t_left_valid_range`) whatever path switched the friction mode: an input set at a
//! communication point, an early return at an event, the start; and the valid range's
//! upper end without end stops, with one warning for each excursion outside it.

mod common;

use common::{Instance, OK, WARNING, vr};
use qzs_isolator::model::dynamics::Event;
use qzs_isolator::model::{FrictionModel, Mode, Parameters, restoring_force};
use qzs_isolator::simulation::{DEFAULT_TOLERANCE, Simulation};

/// Constant friction with the tanh fit unshifted (`x0 = 0`), the body at rest at
/// `x = 0.3 m`: with the base at rest the spring's excess over the weight breaks it
/// away upward; a base acceleration `a_base = (m g - R(x)) / m` leaves no force to
/// hold, so the body sticks.
fn held_at_rest() -> (Parameters, f64) {
    let p = Parameters {
        friction_model: FrictionModel::Constant,
        b0: 2805.57,
        x0: 0.0,
        x_start: 0.3,
        v_start: 0.0,
        ..Parameters::default()
    };
    let a_hold = (p.m * p.g - restoring_force(&p, p.x_start)) / p.m;
    (p, a_hold)
}

/// A co-simulation instance of [`held_at_rest`]'s parameters, in initialization mode.
fn held_instance(name: &str) -> (Instance, f64) {
    let (p, a_hold) = held_at_rest();
    let f = Instance::new(name);
    assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.set_integer(vr::FRICTION_MODEL, 1), OK);
    for (r, value) in [
        (vr::B0, p.b0),
        (vr::X0, p.x0),
        (vr::X_START, p.x_start),
        (vr::V_START, p.v_start),
    ] {
        assert_eq!(f.set_real(r, value), OK);
    }
    (f, a_hold)
}

#[test]
fn an_input_that_sticks_the_body_at_a_communication_point_records_the_stick() {
    // Set in initialization mode: the run starts stuck, at t = 0.
    let (f, a_hold) = held_instance("records_stick_init");
    assert_eq!(f.set_real(vr::A_BASE, a_hold), OK);
    assert_eq!(f.exit_init(), OK);
    assert_eq!(f.do_step(0.0, 0.1), OK);
    assert_eq!(f.get_boolean(vr::STUCK), (OK, true));
    assert_eq!(f.real(vr::T_LAST_STICK), 0.0);
    // Set at t = 0 after initialization (the body was about to slide up): it sticks
    // there, at t = 0, and the record says so.
    let (f, a_hold) = held_instance("records_stick_after_init");
    assert_eq!(f.exit_init(), OK);
    assert_eq!(f.get_boolean(vr::STUCK), (OK, false));
    assert_eq!(f.set_real(vr::A_BASE, a_hold), OK);
    assert_eq!(f.do_step(0.0, 0.1), OK);
    assert_eq!(f.get_boolean(vr::STUCK), (OK, true));
    assert_eq!(f.real(vr::T_LAST_STICK), 0.0, "{:?}", f.messages());
}

#[test]
fn an_input_that_holds_the_body_at_an_early_return_records_the_stick() {
    // The path of FMI 3.0's early return: the simulation returns at the lower stop
    // (v = 0, turning back), the master sets a_base so that nothing pushes the body,
    // and the body sticks there, at the stop's time.
    let p = Parameters::default();
    let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    let mut stop = None;
    while stop.is_none() {
        let mut last = None;
        assert!(
            sim.advance_to_first_event(2.0, |e| last = Some(*e))
                .unwrap()
        );
        stop = last.filter(|e| e.event == Event::Stop);
    }
    let stop = stop.unwrap();
    assert_eq!(stop.mode_after, Mode::SlidingUp, "the body turns back");
    // Nothing to hold: the spring carries m (g - a_base) exactly.
    let a_hold = (p.m * p.g - restoring_force(&p, sim.state()[0])) / p.m;
    sim.set_base_acceleration(a_hold).unwrap();
    sim.advance_to(stop.time + 0.1, |_| {}).unwrap();
    let o = sim.outputs();
    assert!(o.stuck);
    assert_eq!(o.t_last_stick, stop.time);
}

#[test]
fn residual_amplitude_is_zero_for_a_body_that_ends_stuck() {
    // Constant friction at the paper's b0: the body comes to rest held by friction
    // after its swings; at rest it has no residual oscillation.
    let p = Parameters {
        friction_model: FrictionModel::Constant,
        ..Parameters::default()
    };
    let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    let mut stops = Vec::new();
    sim.advance_to(2.0, |e| {
        if e.event == Event::Stop {
            stops.push(e.state[0]);
        }
    })
    .unwrap();
    let o = sim.outputs();
    assert!(o.stuck, "the body ends stuck");
    assert!(stops.len() >= 2, "{stops:?}");
    assert_eq!(o.residual_amplitude, 0.0);
    // The old code gave half the distance between the two stops here, 0.28 m.
    assert!(0.5 * (stops[1] - stops[0]).abs() > 0.05);
}

/// An impact of `v_start = 10 m/s` without end stops: the body compresses the isolator
/// far past its 0.8 m stroke.
fn overtravel() -> Parameters {
    Parameters {
        v_start: 10.0,
        ..Parameters::default()
    }
}

#[test]
fn passing_a_stroke_limit_without_end_stops_leaves_the_valid_range() {
    let p = overtravel();
    let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    sim.advance_to(2.0, |_| {}).unwrap();
    let o = sim.outputs();
    // The numbers for this run: x_max 2.178 m, 2.7 times the stroke.
    assert!(o.x_max > 2.0, "{}", o.x_max);
    assert!(!o.in_valid_range);
    // Located where x passes x_stroke_max (to the root finder's 1e-15 s and the
    // dense output's accuracy at tolerance 1e-8: 1e-9 m is ample).
    let t = o.t_left_valid_range;
    assert!(t > 0.0, "{t}");
    let mut at = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    at.advance_to(t, |_| {}).unwrap();
    assert!(
        (at.state()[0] - p.x_stroke_max).abs() < 1e-9,
        "{}",
        at.state()[0]
    );
    // With end stops, the stops hold the body within the stroke: still valid there.
    let q = Parameters {
        end_stops: true,
        ..p
    };
    let mut stopped = Simulation::new(q, 0.0, DEFAULT_TOLERANCE).unwrap();
    stopped.advance_to(t + 1e-3, |_| {}).unwrap();
    assert!(stopped.outputs().in_valid_range);
}

#[test]
fn each_excursion_outside_the_valid_range_is_warned_about_once() {
    // The paper's impact with a 0.5 m stroke and no end stops: x passes the
    // compression limit on the way down (to 0.6999 m), and on the rebound the fit's
    // lower end, x = -x0 = -0.045 m (to -0.11 m).
    let p = Parameters {
        x_stroke_max: 0.5,
        ..Parameters::default()
    };
    let f = Instance::new("records_excursions");
    assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.set_real(vr::X_STROKE_MAX, p.x_stroke_max), OK);
    assert_eq!(f.exit_init(), OK);
    // The excursions, counted from x at every 0.1 ms (the range: the fit's lower
    // end -x0 and the stroke limits, as the SPEC's variable table says).
    let (lo, hi) = (-p.x0, p.x_stroke_max);
    let (mut t, h) = (0.0, 1e-4);
    let (mut outside, mut excursions) = (false, 0);
    while t < 2.0 - 1e-12 {
        let s = f.do_step(t, h);
        assert!(s == OK || s == WARNING, "{s}");
        t += h;
        let x = f.real(vr::X);
        let now_outside = !(lo..=hi).contains(&x);
        excursions += usize::from(now_outside && !outside);
        outside = now_outside;
    }
    let warnings: Vec<String> = f
        .messages()
        .into_iter()
        .filter(|m| m.contains("left the range where the restoring-force characteristic"))
        .collect();
    assert!(excursions >= 2, "{excursions}: one below, one above");
    assert_eq!(warnings.len(), excursions, "{warnings:#?}");
    // The first names the compression limit, the time it was passed and x.
    let t_left = f.real(vr::T_LEFT_VALID_RANGE);
    assert!(
        warnings[0].contains("x_stroke_max") && warnings[0].contains("x = "),
        "{}",
        warnings[0]
    );
    assert!(
        warnings[0].contains(&format!("at t = {t_left}")),
        "{} vs {t_left}",
        warnings[0]
    );
}
