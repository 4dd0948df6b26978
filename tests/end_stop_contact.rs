//! The end stops' contact: it pushes and never pulls, it lets go of the body where
//! its law reaches zero (an event, in Co-Simulation and Model Exchange alike), the
//! energy it stores and dissipates is accounted for, and a linear stop's contact
//! follows its exact solution.

use qzs_isolator::model::dynamics::{Event, mechanical_energy};
use qzs_isolator::model::indicators::EVENT_INDICATORS;
use qzs_isolator::model::{FrictionModel, Parameters, SpringModel, StopLaw};
use qzs_isolator::simulation::{ModelExchange, Outputs, Simulation};

/// The default isolator and impact with end stops and a compression limit at 0.6 m:
/// the 2000 J impact reaches the stop at about 2.2 m/s.
fn bottoming_out(stop_law: StopLaw) -> Parameters {
    Parameters {
        end_stops: true,
        x_stroke_max: 0.6,
        stop_law,
        ..Parameters::default()
    }
}

/// The stop's force on the body at an output point, N, + up: what `F_base` carries
/// besides the spring, friction and the damper `c_v`.
fn stop_force(p: &Parameters, o: &Outputs) -> f64 {
    o.f_base - o.f_spring - o.f_friction - p.c_v * o.v
}

/// The events of a co-simulation run to `t_end` at tolerance 1e-10, with the outputs
/// every 0.1 ms.
fn co_simulation(p: Parameters, t_end: f64) -> (Simulation, Vec<(f64, Event, f64)>, Vec<Outputs>) {
    let mut sim = Simulation::new(p, 0.0, 1e-10).unwrap();
    let mut events = Vec::new();
    let mut outputs = vec![sim.outputs()];
    let n = (t_end / 1e-4).round() as usize;
    for i in 1..=n {
        sim.advance_to(i as f64 * 1e-4, |e| {
            events.push((e.time, e.event, e.state[1]))
        })
        .unwrap();
        outputs.push(sim.outputs());
    }
    (sim, events, outputs)
}

#[test]
fn the_stop_never_pulls_and_lets_go_before_the_limit() {
    // Kelvin-Voigt (defaults k_stop 1e7, c_stop 2e4) at the limit 0.6 m. Before the
    // contact law was kept from pulling, the stop was in tension for the last 2.1 ms
    // of the contact (0.15133-0.16348 s), down to -17,987 N, and that tension made
    // the records: a_body_max = 125.3 m/s2 (12.8 g) and F_base_min = -16,501 N.
    let p = bottoming_out(StopLaw::KelvinVoigt);
    let (sim, events, outputs) = co_simulation(p, 0.3);
    for o in &outputs {
        // The stop's force is 0 or a push: the only negative values allowed are the
        // rounding of F_base - F_spring - F_friction (~1e-11 of the 1e5 N scale).
        assert!(stop_force(&p, o) >= -1e-6, "{o:?}");
    }
    let entry = events
        .iter()
        .find(|e| e.1 == Event::CompressionLimit && e.2 > 0.0)
        .expect("an entry into the compression stop");
    let separation = events
        .iter()
        .find(|e| e.1 == Event::CompressionSeparation)
        .expect("the stop lets go");
    let exit = events
        .iter()
        .find(|e| e.1 == Event::CompressionLimit && e.2 < 0.0)
        .expect("back past the limit");
    // Entry, then the stop lets go (v < 0: leaving), then the body is back at the
    // limit, free.
    assert!(
        entry.0 < separation.0 && separation.0 < exit.0,
        "{events:?}"
    );
    assert!(separation.2 < 0.0);
    eprintln!("Kelvin-Voigt: entry {entry:?}, separation {separation:?}, limit {exit:?}");
    let o = sim.outputs();
    eprintln!(
        "Kelvin-Voigt: a_body_max {} a_body_min {} F_base_min {} F_base_max {} x_max {}",
        o.a_body_max, o.a_body_min, o.f_base_min, o.f_base_max, o.x_max
    );
    // Without the tension F_base = R + F_friction + F_stop >= R - b0/2 >= -1.7 kN
    // (R > 0 above the rebound's valid range): the record of -16,501 N is gone. The
    // largest downward acceleration is then the free body's, g - (R - b0/2) / m,
    // which stays below 2 g here (R >= 0 where the body slides up).
    assert!(
        o.f_base_min > -0.5 * p.b0 - 1.0,
        "F_base_min {}",
        o.f_base_min
    );
    assert!(o.a_body_max < 2.0 * p.g, "a_body_max {}", o.a_body_max);
    // The entry's force step c_stop v_in is in the upward record: a_body jumps to at
    // most g - (R + F_friction + c_stop v_in) / m there, about -300 m/s2.
    let v_in = entry.2;
    assert!((2.1..2.3).contains(&v_in), "v_in {v_in}");
    assert!(
        o.a_body_min < p.g - p.c_stop * v_in / p.m,
        "a_body_min {}",
        o.a_body_min
    );
}

#[test]
fn hunt_crossley_pushes_from_zero_and_never_pulls() {
    // The same impact into a Hunt-Crossley stop (n = 1.5, k_stop 1e7 N/m^1.5, c_stop
    // 2e4 N.s/m^2.5): the force starts from 0 at the entry and goes back to 0 at the
    // exit (it would let go only below delta' = -k/c = -500 m/s), so a_body has no
    // step at the entry and nothing pulls.
    let p = bottoming_out(StopLaw::HuntCrossley);
    let (sim, events, outputs) = co_simulation(p, 0.3);
    for o in &outputs {
        assert!(stop_force(&p, o) >= -1e-6, "{o:?}");
    }
    assert!(
        !events.iter().any(|e| e.1 == Event::CompressionSeparation),
        "{events:?}"
    );
    let limits: Vec<_> = events
        .iter()
        .filter(|e| e.1 == Event::CompressionLimit)
        .collect();
    eprintln!("Hunt-Crossley: limit crossings {limits:?}");
    let o = sim.outputs();
    eprintln!(
        "Hunt-Crossley: a_body_max {} a_body_min {} F_base_min {} F_base_max {} x_max {}",
        o.a_body_max, o.a_body_min, o.f_base_min, o.f_base_max, o.x_max
    );
    assert!(limits.len() >= 2 && limits[0].2 > 0.0 && limits[1].2 < 0.0);
    assert!(
        o.f_base_min > -0.5 * p.b0 - 1.0,
        "F_base_min {}",
        o.f_base_min
    );
    assert!(o.a_body_max < 2.0 * p.g, "a_body_max {}", o.a_body_max);
    // Continuous at the entry: at the first output point after it the stop's force
    // is far below the Kelvin-Voigt step c_stop v_in (44 kN).
    let first_inside = outputs
        .iter()
        .find(|o| o.x > p.x_stroke_max)
        .expect("inside the stop");
    assert!(stop_force(&p, first_inside) < 0.1 * p.c_stop * limits[0].2);
}

/// Energy at `o`: mechanical (kinetic, spring, stop, gravity; the base at rest) plus
/// dissipated, J.
fn energy(p: &Parameters, o: &Outputs) -> f64 {
    mechanical_energy(p, o.x, o.v) + o.e_dissipated
}

#[test]
fn the_energy_balance_closes_for_both_laws() {
    // The base at rest: mechanical energy + E_dissipated stays the initial energy,
    // through the contact, the separation and the free flight past the limit. Both
    // laws, with the default friction, and once without it.
    for law in [StopLaw::KelvinVoigt, StopLaw::HuntCrossley] {
        for friction_model in [FrictionModel::Variable, FrictionModel::None] {
            let p = Parameters {
                friction_model,
                ..bottoming_out(law)
            };
            let (sim, _, outputs) = co_simulation(p, 0.3);
            let e0 = energy(&p, &outputs[0]);
            for o in &outputs {
                // Tolerance 1e-10 over ~100 steps: 1e-8 of the 2 kJ (measured ~1e-10).
                assert!(
                    (energy(&p, o) - e0).abs() < 1e-8 * e0,
                    "{law:?} {friction_model:?}: {} vs {e0} at x = {}",
                    energy(&p, o),
                    o.x
                );
            }
            let o = sim.outputs();
            assert!(o.stop_contacts >= 1 && o.e_dissipated > 1.0, "{o:?}");
        }
    }
}

#[test]
fn a_stop_that_let_go_takes_hold_again_where_its_law_pushes() {
    // Start past the limit, leaving faster than the stop springs back (it has let
    // go), while the base is pushed up hard (a_base < 0): the body slows down inside
    // the stop's range, the law pushes again before the limit, and the stop takes
    // hold again, with no force step. Kelvin-Voigt 1 cm in: the stop springs back at
    // k delta / c = 5 m/s, the body leaves at 5.5 m/s; Hunt-Crossley with c = k:
    // 1 m/s, the body leaves at 1.5 m/s. The energy balance closes throughout
    // (with the base accelerating the balance is that of the base's frame: the work
    // of the inertial force m (-a_base) over x is in the potential).
    let cases = [
        (StopLaw::KelvinVoigt, 2e4, -5.5, -5000.0),
        (StopLaw::HuntCrossley, 1e7, -1.5, -200.0),
    ];
    for (stop_law, c_stop, v_start, a_base) in cases {
        let p = Parameters {
            end_stops: true,
            x_stroke_max: 0.6,
            x_start: 0.61,
            v_start,
            stop_law,
            c_stop,
            friction_model: FrictionModel::None,
            ..Parameters::default()
        };
        let mut sim = Simulation::with_base_acceleration(p, 0.0, 1e-10, a_base).unwrap();
        let mut events = Vec::new();
        let frame_energy = |o: &Outputs| energy(&p, o) + p.m * a_base * o.x;
        let e0 = frame_energy(&sim.outputs());
        for i in 1..=500 {
            sim.advance_to(f64::from(i) * 1e-5, |e| events.push((e.time, e.event)))
                .unwrap();
            let o = sim.outputs();
            assert!(stop_force(&p, &o) >= -1e-6, "{stop_law:?}: {o:?}");
            // 1e-8 of the energy scale (kinetic energy ~2 kJ at 5.5 m/s).
            assert!(
                (frame_energy(&o) - e0).abs() < 1e-8 * e0.abs().max(1e3),
                "{stop_law:?}: {} vs {e0}",
                frame_energy(&o)
            );
        }
        assert_eq!(
            events.first().map(|e| e.1),
            Some(Event::CompressionSeparation),
            "{stop_law:?}: {events:?}"
        );
        assert!(events.len() < 10, "{stop_law:?}: {events:?}");
    }
}

#[test]
fn a_linear_stop_lets_go_when_its_exact_solution_says() {
    // Linear spring, no friction, x0 chosen so that the spring carries the weight at
    // the limit L: inside the stop m d'' + c d' + (k + c_lin) d = 0 for d = x - L,
    // d(0) = 0, d'(0) = v0 (the body starts on the limit moving into the stop). With
    // w0^2 = (k + c_lin) / m, zeta = c / (2 m w0), wd = w0 sqrt(1 - zeta^2):
    //   d(t)  = v0 / wd e^(-zeta w0 t) sin(wd t)
    //   d'(t) = v0 e^(-zeta w0 t) (cos(wd t) - zeta w0 / wd sin(wd t)).
    // The stop lets go where its law k d + c d' is zero (not where d is), at
    //   tan(wd t) = c wd / (c zeta w0 - k),  wd t in (pi/2, pi).
    // Then the body flies free, m d'' + c_lin d = 0, back to the limit at
    //   d(t_s) cos(w1 s) + d'(t_s) / w1 sin(w1 s) = 0,  w1 = sqrt(c_lin / m).
    let l = 0.3;
    let base = Parameters::default();
    let p = Parameters {
        spring_model: SpringModel::Linear,
        friction_model: FrictionModel::None,
        end_stops: true,
        x_stroke_max: l,
        x0: base.m * base.g / base.c_lin - l,
        x_start: l,
        v_start: 2.0,
        ..base
    };
    let (k, c, m, v0) = (p.k_stop, p.c_stop, p.m, p.v_start);
    let w0 = ((k + p.c_lin) / m).sqrt();
    let zeta = c / (2.0 * m * w0);
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let t_sep = (std::f64::consts::PI - (c * wd / (k - c * zeta * w0)).atan()) / wd;
    let decay = (-zeta * w0 * t_sep).exp();
    let d_sep = v0 / wd * decay * (wd * t_sep).sin();
    let v_sep = v0 * decay * ((wd * t_sep).cos() - zeta * w0 / wd * (wd * t_sep).sin());
    // The law is zero there (a check of the closed form itself).
    assert!((k * d_sep + c * v_sep).abs() < 1e-9 * k * d_sep);
    let w1 = (p.c_lin / m).sqrt();
    // d_sep cos + v_sep / w1 sin = 0: tan(w1 s) = -d_sep w1 / v_sep (> 0, v_sep < 0).
    let t_back = t_sep + (-d_sep * w1 / v_sep).atan() / w1;
    let v_back = -((v_sep * v_sep + (w1 * d_sep).powi(2)).sqrt());

    let mut sim = Simulation::new(p, 0.0, 1e-12).unwrap();
    let mut events = Vec::new();
    sim.advance_to(0.05, |e| events.push((e.time, e.event, e.state)))
        .unwrap();
    let separation = events
        .iter()
        .find(|e| e.1 == Event::CompressionSeparation)
        .unwrap_or_else(|| panic!("no separation in {events:?}"));
    let back = events
        .iter()
        .find(|e| e.1 == Event::CompressionLimit)
        .unwrap_or_else(|| panic!("not back at the limit in {events:?}"));
    eprintln!("exact t_sep {t_sep} v_sep {v_sep} t_back {t_back}; located {separation:?} {back:?}");
    // Tolerance 1e-12 over a 10 ms contact: the event times to ~1e-11 s, the
    // velocities and penetration to ~1e-10 relative.
    assert!(
        (separation.0 - t_sep).abs() < 1e-9,
        "{} vs {t_sep}",
        separation.0
    );
    assert!(
        (separation.2[1] - v_sep).abs() < 1e-8 * v0,
        "{:?}",
        separation.2
    );
    assert!(
        (separation.2[0] - l - d_sep).abs() < 1e-10,
        "{:?}",
        separation.2
    );
    assert!((back.0 - t_back).abs() < 1e-9, "{} vs {t_back}", back.0);
    assert!((back.2[1] - v_back).abs() < 1e-8 * v0, "{:?}", back.2);
}

/// A Model Exchange importer: classical RK4 with step `h`, an event located by
/// bisection on the indicators to 1e-13 s (the step redone up to the crossing),
/// completed_step after each step, the event update until converged.
fn model_exchange(p: Parameters, t_end: f64, h: f64) -> Outputs {
    let mut me = ModelExchange::new(p, 0.0, 0.0, 0.0).unwrap();
    let update = |me: &mut ModelExchange| {
        for _ in 0..10 {
            let (u, _) = me.new_discrete_states();
            if !(u.stopped || u.mode_changed || u.piece_changed || u.extremum) {
                break;
            }
        }
        me.enter_continuous_time_mode();
    };
    update(&mut me);
    let rk4 = |me: &ModelExchange, y: [f64; 5], dt: f64| {
        let mut trial = *me;
        let mut at = |y: [f64; 5]| {
            trial.set_state(y).unwrap();
            trial.derivatives()
        };
        let add = |y: [f64; 5], d: [f64; 5], s: f64| std::array::from_fn(|i| y[i] + s * d[i]);
        let k1 = at(y);
        let k2 = at(add(y, k1, dt / 2.0));
        let k3 = at(add(y, k2, dt / 2.0));
        let k4 = at(add(y, k3, dt));
        let y: [f64; 5] =
            std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        y
    };
    let crossed = |a: &[f64; EVENT_INDICATORS], b: &[f64; EVENT_INDICATORS]| {
        a.iter().zip(b).any(|(a, b)| (*a > 0.0) != (*b > 0.0))
    };
    let mut t = 0.0;
    while t < t_end {
        // The last step ends at t_end.
        let h = h.min(t_end - t);
        let y0 = me.state();
        let z0 = me.event_indicators();
        let mut trial = me;
        let y1 = rk4(&me, y0, h);
        trial.set_state(y1).unwrap();
        if crossed(&z0, &trial.event_indicators()) {
            let (mut lo, mut hi) = (0.0, h);
            while hi - lo > 1e-13 {
                let mid = 0.5 * (lo + hi);
                trial.set_state(rk4(&me, y0, mid)).unwrap();
                if crossed(&z0, &trial.event_indicators()) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            me.set_state(rk4(&me, y0, hi)).unwrap();
            t += hi;
            me.set_time(t).unwrap();
            me.completed_step();
            update(&mut me);
        } else {
            me.set_state(y1).unwrap();
            t = if h < t_end - t { t + h } else { t_end };
            me.set_time(t).unwrap();
            me.completed_step();
        }
    }
    me.outputs()
}

#[test]
fn model_exchange_records_the_contact_as_co_simulation_does() {
    // The separation is indicator 8: an importer that locates the indicators finds
    // the same contact, so the records agree. RK4 at 2e-5 s (error ~1e-9 of these
    // quantities over the 10 ms contact) against co-simulation at tolerance 1e-10.
    for law in [StopLaw::KelvinVoigt, StopLaw::HuntCrossley] {
        let p = bottoming_out(law);
        let (sim, _, _) = co_simulation(p, 0.25);
        let cs = sim.outputs();
        let me = model_exchange(p, 0.25, 2e-5);
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * a.abs().max(b.abs());
        assert_eq!(cs.stop_contacts, me.stop_contacts);
        for (name, a, b) in [
            ("x_max", cs.x_max, me.x_max),
            ("a_body_max", cs.a_body_max, me.a_body_max),
            ("a_body_min", cs.a_body_min, me.a_body_min),
            ("F_base_max", cs.f_base_max, me.f_base_max),
            ("F_base_min", cs.f_base_min, me.f_base_min),
            ("E_dissipated", cs.e_dissipated, me.e_dissipated),
        ] {
            assert!(close(a, b, 1e-6), "{law:?} {name}: CS {a} vs ME {b}");
        }
    }
}
