//! Issue "Fit for real designs": end stops, validity as outputs, the run's records of
//! residual motion, and a force port that must be given its force.
//!
//! The end stops are checked against the exact solution of a linear contact and
//! against energy conservation; the records against the events the simulation
//! reports; the force port through the C API.

mod common;

use common::{ERROR, Instance, OK, vr};
use qzs_isolator::model::dynamics::{Event, mechanical_energy};
use qzs_isolator::model::{FrictionModel, Mode, Parameters, SpringModel};
use qzs_isolator::simulation::{Simulation, resting_position};

/// A half-sine shock of the base into the body: `a_base = -peak sin(pi t / duration)`
/// (the base pushed up, SPEC's + down), held on a 0.1 ms grid (a staircase, as a
/// simple master gives it), from rest in equilibrium; the simulation at `t_end`.
fn half_sine_shock(p: Parameters, peak: f64, duration: f64, t_end: f64) -> Simulation {
    let p = Parameters {
        v_start: 0.0,
        start_in_equilibrium: true,
        ..p
    };
    let mut sim = Simulation::new(p, 0.0, 1e-10).unwrap();
    let h = 1e-4;
    let steps = (t_end / h).round() as usize;
    for i in 0..steps {
        let t = i as f64 * h;
        let a = if t < duration {
            -peak * (std::f64::consts::PI * t / duration).sin()
        } else {
            0.0
        };
        sim.set_base_acceleration(a).unwrap();
        sim.advance_to((i + 1) as f64 * h, |_| {}).unwrap();
    }
    sim
}

#[test]
fn a_100_g_pulse_bottoms_out_on_the_end_stop_and_says_so() {
    // A +100 g / 50 ms pulse: without stops the body travels metres (the
    // issue saw x_max = 16.84 m) and the margin says by how much the stroke was
    // passed; with them it stops at the compression stop, the contact is counted and
    // the stop's force is in F_base.
    let g = Parameters::default().g;
    let free = half_sine_shock(Parameters::default(), 100.0 * g, 0.05, 0.3);
    let o = free.outputs();
    assert!(o.x_max > 5.0, "x_max {}", o.x_max);
    assert_eq!(o.stop_contacts, 0);
    // stroke_margin = x_stroke_max - x_max (the rebound side has room).
    assert!((o.stroke_margin - (0.8 - o.x_max)).abs() < 1e-12);

    let p = Parameters {
        end_stops: true,
        ..Parameters::default()
    };
    let stopped = half_sine_shock(p, 100.0 * g, 0.05, 0.3);
    let o = stopped.outputs();
    assert!(o.stop_contacts >= 1, "{o:?}");
    let penetration = o.x_max - p.x_stroke_max;
    // Bottoming out: past the limit, but by centimetres, not metres (a 1e7 N/m stop
    // takes the body's ~10 kJ relative kinetic energy in about 5 cm).
    assert!(penetration > 0.0 && penetration < 0.2, "x_max {}", o.x_max);
    assert!((o.stroke_margin + penetration).abs() < 1e-12);
    // At the deepest point v = 0 and the stop pushes with k_stop * penetration, which
    // the base feels on top of the spring (~3.2 kN) and friction (<= b0/2); on the
    // way in the stop's damper adds c_stop v (at most ~20 % more here).
    let contact_force = p.k_stop * penetration;
    assert!(contact_force > 1e5);
    assert!(
        o.f_base_max >= contact_force && o.f_base_max <= 1.5 * contact_force,
        "F_base_max {} vs the contact force {contact_force}",
        o.f_base_max
    );
}

#[test]
fn a_linear_contact_lasts_as_long_as_its_exact_solution_says() {
    // Linear spring, no friction, elastic stop: inside the contact
    // m x'' = m g - c_lin (x + x0) - k_stop (x - L), a harmonic motion about
    // x_e = (m g - c_lin x0 + k_stop L) / (c_lin + k_stop) with w^2 = (c_lin +
    // k_stop) / m. Entering at L with speed v_in, it is x - x_e = A sin(w tau + phi)
    // with tan(phi) = (L - x_e) w / v_in, and it leaves at L after (pi - 2 phi) / w.
    let p = Parameters {
        spring_model: SpringModel::Linear,
        friction_model: FrictionModel::None,
        end_stops: true,
        x_stroke_max: 0.3,
        k_stop: 2e5,
        c_stop: 0.0,
        ..Parameters::default()
    };
    let mut sim = Simulation::new(p, 0.0, 1e-12).unwrap();
    let (mut crossings, mut entries) = (Vec::new(), 0);
    sim.advance_to(0.5, |e| {
        if e.event == Event::CompressionLimit {
            crossings.push((e.time, e.state));
        }
        // Into either stop: down into the compression one, up into the rebound one.
        match e.event {
            Event::CompressionLimit if e.state[1] > 0.0 => entries += 1,
            Event::ReboundLimit if e.state[1] < 0.0 => entries += 1,
            _ => {}
        }
    })
    .unwrap();
    assert!(crossings.len() >= 2, "{crossings:?}");
    let ((t_in, y_in), (t_out, y_out)) = (crossings[0], crossings[1]);
    let l = p.x_stroke_max;
    let w = ((p.c_lin + p.k_stop) / p.m).sqrt();
    let x_e = (p.m * p.g - p.c_lin * p.x0 + p.k_stop * l) / (p.c_lin + p.k_stop);
    let phi = ((l - x_e) * w).atan2(y_in[1]);
    let duration = (std::f64::consts::PI - 2.0 * phi) / w;
    // Tolerance 1e-12 over ~0.05 s of contact: the events agree to ~1e-10 s.
    assert!(
        ((t_out - t_in) - duration).abs() < 1e-9,
        "contact {} s, exact {duration} s",
        t_out - t_in
    );
    // Elastic: it leaves as fast as it came.
    assert!((y_out[1] + y_in[1]).abs() < 1e-8 * y_in[1].abs());
    // Without friction it swings on to the rebound stop and back: each entry into a
    // stop is a contact (3 in 0.5 s).
    assert!(entries >= 3);
    assert_eq!(sim.outputs().stop_contacts, entries);
}

#[test]
fn elastic_stops_conserve_energy_and_damped_ones_dissipate_it() {
    // No friction, no damper, elastic stops at both ends: kinetic + spring + stop +
    // gravity energy stays what it was (to the tolerance), through contacts at both
    // stops. With c_stop the stops' dampers account for every joule lost.
    for c_stop in [0.0, 2e4] {
        let p = Parameters {
            friction_model: FrictionModel::None,
            end_stops: true,
            x_stroke_max: 0.5,
            x_stroke_min: -0.06,
            c_stop,
            ..Parameters::default()
        };
        let mut sim = Simulation::new(p, 0.0, 1e-12).unwrap();
        let e0 = mechanical_energy(&p, 0.0, p.v_start);
        for k in 1..=20 {
            sim.advance_to(0.05 * f64::from(k), |_| {}).unwrap();
            let o = sim.outputs();
            let e = mechanical_energy(&p, o.x, o.v) + o.e_dissipated;
            // 1e-12 tolerance over ~20 contacts: 1e-8 of the 2 kJ.
            assert!((e - e0).abs() < 1e-8 * e0, "c_stop {c_stop}: {e} vs {e0}");
        }
        let o = sim.outputs();
        assert!(o.stop_contacts >= 2, "c_stop {c_stop}: {o:?}");
        assert_eq!(o.e_dissipated > 1.0, c_stop > 0.0, "{o:?}");
    }
}

#[test]
fn the_exit_from_the_valid_range_is_located_on_the_solution() {
    // The paper's own rebound passes x = -x0, where the tanh fit stops being valid:
    // the time it does is located exactly, without restarting the integrator, and
    // x there is -x0. A run that stays inside says so.
    let p = Parameters::default();
    let mut sim = Simulation::new(p, 0.0, 1e-10).unwrap();
    sim.advance_to(2.0, |_| {}).unwrap();
    let o = sim.outputs();
    assert!(!o.in_valid_range && o.x_min < -p.x0);
    let t_left = o.t_left_valid_range;
    assert!(t_left > 0.0 && t_left < 2.0, "{t_left}");
    let mut probe = Simulation::new(p, 0.0, 1e-10).unwrap();
    probe.advance_to(t_left, |_| {}).unwrap();
    // |v| ~ 1 m/s there: 1e-9 m is 1e-9 s of location error.
    assert!(
        (probe.state()[0] + p.x0).abs() < 1e-9,
        "x = {}",
        probe.state()[0]
    );
    assert!(probe.outputs().in_valid_range || probe.state()[0] <= -p.x0);
    // Locating it changes no bit of the trajectory: the same run in one call and in
    // 1 ms steps ends on the same state as far as the dense output goes.
    let mut stepped = Simulation::new(p, 0.0, 1e-10).unwrap();
    for k in 1..=2000 {
        stepped.advance_to(f64::from(k) * 1e-3, |_| {}).unwrap();
    }
    assert_eq!(stepped.outputs().t_left_valid_range, t_left);

    // Released at rest at x = 0 (R(0) is 10.4 N short of m g): it swings about 0.45
    // mm lower, never near -x0.
    let gentle = Parameters { v_start: 0.0, ..p };
    let mut sim = Simulation::new(gentle, 0.0, 1e-10).unwrap();
    sim.advance_to(2.0, |_| {}).unwrap();
    let o = sim.outputs();
    assert!(o.in_valid_range && o.x_min >= -p.x0, "{o:?}");
    assert_eq!(o.t_left_valid_range, -1.0);
}

#[test]
fn the_residual_motion_is_what_the_events_say() {
    // Constant friction stops the body for good: t_last_stick is the stop where it
    // stuck, residual_amplitude 0 (a body held by friction has no residual
    // oscillation), x_offset the distance from where the spring alone carries the
    // weight.
    let p = Parameters {
        friction_model: FrictionModel::Constant,
        ..Parameters::default()
    };
    let mut sim = Simulation::new(p, 0.0, 1e-10).unwrap();
    let mut stops = Vec::new();
    let mut last_stick = -1.0;
    sim.advance_to(3.0, |e| {
        if e.event == Event::Stop {
            stops.push(e.state[0]);
            if e.mode_after == Mode::Stuck {
                last_stick = e.time;
            }
        }
    })
    .unwrap();
    let o = sim.outputs();
    assert!(o.stuck && stops.len() >= 2, "{o:?} {stops:?}");
    assert_eq!(o.t_last_stick, last_stick);
    assert_eq!(o.residual_amplitude, 0.0);
    assert_eq!(o.x_offset, o.x - resting_position(&p));
    // The resting position carries m g on the spring.
    let r = qzs_isolator::model::restoring_force(&p, resting_position(&p));
    assert!((r - p.m * p.g).abs() < 1e-9 * p.m * p.g);
}

#[test]
fn a_base_mass_needs_its_force_before_initialization_ends() {
    // m_base > 0 and F_ext never set: refused, naming F_ext and the force that holds
    // the system at rest.
    let f = Instance::new("force_port_unset");
    assert_eq!(f.set_real(vr::M_BASE, 50.0), OK);
    assert_eq!(f.setup(None, 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    let mark = f.mark();
    assert_eq!(f.exit_init(), ERROR);
    assert!(
        f.logged_since(mark, &["F_ext", "never set", "-1893.787"]),
        "{:?}",
        f.messages_since(mark)
    );
    let holding = -(142.85 + 50.0) * 9.82;

    // Set: with the force that carries both weights, a body started in equilibrium
    // and at rest stays there, and so does the base.
    let f = Instance::new("force_port_set");
    assert_eq!(f.set_real(vr::M_BASE, 50.0), OK);
    assert_eq!(f.set_real(vr::V_START, 0.0), OK);
    assert_eq!(f.set_boolean(vr::START_IN_EQUILIBRIUM, true), OK);
    assert_eq!(f.set_real(vr::F_EXT, holding), OK);
    f.initialize();
    let x0 = f.real(vr::X);
    // R(x) = m g with the paper's fit: x = 0.00045 m (R(0) is 10.4 N short of m g).
    let rest = resting_position(&Parameters::default());
    assert!((rest - 4.502e-4).abs() < 1e-7, "{rest}");
    assert!((x0 - rest).abs() < 1e-12, "x = {x0}");
    let (s, n) = f.run(0.0, 1e-3, 500);
    assert_eq!((s, n), (OK, 500));
    assert!(f.real(vr::X_BASE).abs() < 1e-9 && f.real(vr::A_BODY_PEAK) < 1e-6);
    assert_eq!(f.real(vr::X), x0);

    // Without a base mass nothing is asked for.
    let f = Instance::new("force_port_kinematic");
    f.initialize();
}
