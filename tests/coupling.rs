//! Force coupling (SPEC 2.3): a base mass the FMU carries, driven by `F_ext`.
//!
//! The simulation writes the two-mass system as one relative equation with the
//! reduced mass and a frame moving with the centre of mass (`model::coupling`). The
//! reference here, `independent::TwoMassModel`, integrates the two Newton laws as
//! SPEC 2.3 states them, in absolute coordinates, with its own RK4 and bisected
//! events: agreement checks the reformulation, not just the integrator.

mod independent;

use independent::{TwoMass, TwoMassModel};
use qzs_isolator::model::{FrictionModel, Mode, Parameters};
use qzs_isolator::simulation::{Input, ModelExchange, Simulation};

/// Base mass of the demonstration (a seat's cab floor), kg.
const M_BASE: f64 = 50.0;

fn force_coupled(p: Parameters) -> Parameters {
    Parameters {
        m_base: M_BASE,
        ..p
    }
}

/// The mounts' force that carries the weight of body and base at rest, N (+ down).
fn weight_carried(p: &Parameters) -> f64 {
    -(p.m + p.m_base) * p.g
}

#[test]
fn a_stuck_body_and_its_base_move_as_one() {
    // Friction far above any load: the body never slides. Starting in equilibrium
    // with the weight carried, a constant extra force of 500 N accelerates body and
    // base together: a = 500 / (m + m_base), x_base = a t^2 / 2 (exact: the frame is
    // integrated analytically), and the isolator passes F_base = m (g - a).
    let p = force_coupled(Parameters {
        friction_model: FrictionModel::Constant,
        b0: 1e5,
        v_start: 0.0,
        start_in_equilibrium: true,
        ..Parameters::default()
    });
    let carried = weight_carried(&p);
    let mut sim = Simulation::with_inputs(p, 0.0, 1e-8, 0.0, carried).unwrap();
    let x0 = sim.state()[0];
    assert_eq!(sim.mode(), Mode::Stuck);
    // R(x0) = m g: the body rests on the isolator as on a fixed base.
    let o = sim.outputs();
    assert!((o.f_spring - p.m * p.g).abs() < 1e-6 * p.m * p.g, "{o:?}");
    assert!(o.a_body.abs() < 1e-12 && o.x_base == 0.0 && o.v_base == 0.0);
    sim.set_input(Input::ExternalForce, carried + 500.0)
        .unwrap();
    sim.advance_to(1.0, |_| {}).unwrap();
    let a = 500.0 / (p.m + p.m_base);
    let o = sim.outputs();
    assert_eq!(sim.state()[0], x0);
    assert_eq!(o.v, 0.0);
    assert!((o.x_base - a / 2.0).abs() < 1e-12, "{o:?}");
    assert!((o.v_base - a).abs() < 1e-12);
    assert!((o.a_body - a).abs() < 1e-12);
    assert!((o.f_base - p.m * (p.g - a)).abs() < 1e-9);
    // The base-acceleration input is ignored in this form.
    assert_eq!(sim.set_input(Input::BaseAcceleration, 40.0).unwrap(), None);
    sim.advance_to(2.0, |_| {}).unwrap();
    assert!((sim.outputs().x_base - 2.0 * a).abs() < 1e-12);
}

/// Samples `(t, x, v, x_base, v_base, E)` of the simulation.
fn sample(sim: &Simulation) -> [f64; 6] {
    let o = sim.outputs();
    [sim.time(), o.x, o.v, o.x_base, o.v_base, o.e_dissipated]
}

fn sample_reference(s: &TwoMass) -> [f64; 6] {
    [s.t, s.x(), s.v(), s.x_b, s.v_b, s.e_dissipated]
}

/// Largest difference of x, v, x_base, v_base (m, m/s) and E (J) over the samples.
fn worst(a: &[[f64; 6]], b: &[[f64; 6]]) -> [f64; 5] {
    let mut w = [0.0f64; 5];
    for (p, q) in a.iter().zip(b) {
        assert_eq!(p[0], q[0], "sample times");
        for i in 0..5 {
            w[i] = w[i].max((p[i + 1] - q[i + 1]).abs());
        }
    }
    w
}

#[test]
fn an_impact_onto_a_free_base_obeys_both_newton_laws() {
    // The paper's 2000 J impact with the base a 50 kg mass whose mounts carry the
    // weight (held force): the base recoils and the stops, kinks and stick-slip of the
    // relative motion follow the reduced mass. Reference: RK4 at 2e-5 s on the two
    // Newton laws, ~1e-10 relative; the simulation at tolerance 1e-10. Measured: x and
    // x_base to 1.8e-11 m, v and v_base to 7e-10 m/s, E to 4e-8 J.
    let p = force_coupled(Parameters::default());
    let carried = weight_carried(&p);
    let mut sim = Simulation::with_inputs(p, 0.0, 1e-10, 0.0, carried).unwrap();
    let model = TwoMassModel::new(p);
    let mut reference = model.start();
    let (mut ours, mut theirs) = (vec![sample(&sim)], vec![sample_reference(&reference)]);
    let mut stops = 0;
    for i in 1..=200 {
        let t = f64::from(i) / 100.0;
        sim.advance_to(t, |e| {
            stops += usize::from(e.event == qzs_isolator::model::Event::Stop)
        })
        .unwrap();
        reference = model.advance(reference, carried, t, 2e-5).0;
        ours.push(sample(&sim));
        theirs.push(sample_reference(&reference));
    }
    let w = worst(&ours, &theirs);
    println!("impact onto a free base: worst |dx|, |dv|, |dx_b|, |dv_b|, |dE| = {w:?}");
    assert!(stops >= 2, "{stops} stops");
    // The base moved: the recoil of a 50 kg base under a 2000 J impact is not small.
    let x_base_range = ours.iter().map(|s| s[3].abs()).fold(0.0, f64::max);
    assert!(x_base_range > 0.05, "x_base reached only {x_base_range} m");
    assert!(w[0] < 1e-9 && w[2] < 1e-9, "{w:?}");
    assert!(w[1] < 1e-8 && w[3] < 1e-8, "{w:?}");
    assert!(w[4] < 1e-6, "{w:?}");
}

/// The demonstration's coupling: a ground moving with a velocity half-sine of 1 m/s
/// over 100 ms, a mount of k = 2e6 N/m and c = 8000 N.s/m to the base (damping ratio
/// 0.4 on 50 kg), preloaded with the weight of body and base.
fn mount_force(p: &Parameters, t: f64, x_base: f64, v_base: f64) -> f64 {
    let (k, c, amplitude, duration) = (2e6, 8000.0, 1.0, 0.1);
    let omega = std::f64::consts::PI / duration;
    let (x_g, v_g) = if t < duration {
        (
            amplitude / omega * (1.0 - (omega * t).cos()),
            amplitude * (omega * t).sin(),
        )
    } else {
        (2.0 * amplitude / omega, 0.0)
    };
    // The ground moves up (a crash pulse from below: - down).
    let (x_g, v_g) = (-x_g, -v_g);
    weight_carried(p) - k * (x_base - x_g) - c * (v_base - v_g)
}

#[test]
fn an_explicit_master_with_a_stiff_mount_is_stable_and_exact_for_the_held_force() {
    // The explicit 1 ms master of the demonstration: F_ext from x_base and v_base at
    // each communication point, held over the step. Without direct feedthrough the
    // loop is stable for this mass ratio (m / m_base = 2.9, the ratio that made the
    // acceleration coupling blow up). The same master driving the two-mass reference
    // gives the exact solution of the same held-force coupling; the simulation at
    // tolerance 1e-10 agrees to 2.4e-13 m in x and 8.6e-14 m in x_base (measured), so
    // the FMU adds nothing to the coupling's own error.
    let p = force_coupled(Parameters {
        v_start: 0.0,
        start_in_equilibrium: true,
        ..Parameters::default()
    });
    let carried = weight_carried(&p);
    let mut sim = Simulation::with_inputs(p, 0.0, 1e-10, 0.0, carried).unwrap();
    let model = TwoMassModel::new(p);
    let mut reference = model.start();
    // The reference starts where the simulation found the equilibrium.
    reference.y = sim.state()[0];
    let (mut ours, mut theirs) = (vec![sample(&sim)], vec![sample_reference(&reference)]);
    let mut slid = false;
    for i in 0..400 {
        let t = f64::from(i) * 1e-3;
        let o = sim.outputs();
        sim.set_input(Input::ExternalForce, mount_force(&p, t, o.x_base, o.v_base))
            .unwrap();
        let f_ref = mount_force(&p, t, reference.x_b, reference.v_b);
        let t_next = f64::from(i + 1) * 1e-3;
        sim.advance_to(t_next, |_| {}).unwrap();
        reference = model.advance(reference, f_ref, t_next, 2e-5).0;
        slid |= sim.mode() != Mode::Stuck;
        ours.push(sample(&sim));
        theirs.push(sample_reference(&reference));
    }
    let w = worst(&ours, &theirs);
    println!("held-force coupling, 1 ms: worst |dx|, |dv|, |dx_b|, |dv_b|, |dE| = {w:?}");
    assert!(slid, "the pulse must break the body away");
    // Stable: the base ends near the ground's final position, at rest.
    let last = ours.last().unwrap();
    assert!(
        (last[3] + 2.0 * 0.1 / std::f64::consts::PI).abs() < 0.01,
        "{last:?}"
    );
    assert!(w[0] < 1e-10 && w[2] < 1e-10, "{w:?}");
}

#[test]
fn model_exchange_derivatives_are_both_newton_laws() {
    // der(v_base) = a_b = g + (F_ext + F_base) / m_base while sliding, and body and
    // base share g + F_ext / (m + m_base) while stuck; der(x_base) = v_base.
    let p = force_coupled(Parameters::default());
    let f_ext = -1500.0;
    let mut me = ModelExchange::new(p, 0.0, 0.0, f_ext).unwrap();
    me.set_state([0.3, 2.0, 0.0, 0.01, -0.5]).unwrap();
    let d = me.derivatives();
    let o = me.outputs();
    let a_b = p.g + (f_ext + o.f_base) / p.m_base;
    assert!((d[4] - a_b).abs() < 1e-9 * a_b.abs().max(1.0), "{d:?}");
    assert_eq!(d[3], -0.5);
    // The body: m (a_b + x'') = m g - F_base.
    assert!((p.m * (d[4] + d[1]) - (p.m * p.g - o.f_base)).abs() < 1e-6);
    assert!((o.a_body - (d[4] + d[1])).abs() < 1e-9);

    let held = Parameters {
        friction_model: FrictionModel::Constant,
        b0: 1e5,
        v_start: 0.0,
        ..p
    };
    let me = ModelExchange::new(held, 0.0, 0.0, f_ext).unwrap();
    assert_eq!(me.mode(), Mode::Stuck);
    let d = me.derivatives();
    let a = p.g + f_ext / (p.m + p.m_base);
    assert_eq!(d[1], 0.0);
    assert!((d[4] - a).abs() < 1e-12, "{d:?}");
}

#[test]
fn the_prescribed_base_is_the_integral_of_a_base() {
    // m_base = 0: x_base and v_base integrate the input exactly, and F_ext is ignored.
    let p = Parameters::default();
    let mut sim = Simulation::new(p, 0.0, 1e-8).unwrap();
    sim.set_input(Input::BaseAcceleration, 2.0).unwrap();
    assert_eq!(sim.set_input(Input::ExternalForce, 1e6).unwrap(), None);
    sim.advance_to(0.5, |_| {}).unwrap();
    sim.set_input(Input::BaseAcceleration, -1.0).unwrap();
    sim.advance_to(1.5, |_| {}).unwrap();
    let o = sim.outputs();
    // v = 2*0.5 - 1*1 = 0; x = 2*0.25/2 + 1*1 - 1/2 = 0.75.
    assert!(o.v_base.abs() < 1e-14, "{o:?}");
    assert!((o.x_base - 0.75).abs() < 1e-14, "{o:?}");
}

// ---------------------------------------------------------------------------------
// Through the C API
// ---------------------------------------------------------------------------------

mod common;

use common::{ERROR, Instance, OK, vr};

/// fmi2SetRealInputDerivatives on the instance.
fn set_input_derivatives(
    f: &Instance,
    vrs: &[u32],
    orders: &[i32],
    values: &[f64],
) -> fmi_sys::fmi2::fmi2Status {
    // SAFETY: a live instance; the three arrays have the length passed.
    unsafe {
        (f.api.set_real_input_derivatives.unwrap())(
            f.c,
            vrs.as_ptr(),
            vrs.len(),
            orders.as_ptr(),
            values.as_ptr(),
        )
    }
}

/// fmi2GetRealOutputDerivatives on the instance.
fn output_derivatives(
    f: &Instance,
    vrs: &[u32],
    orders: &[i32],
) -> (fmi_sys::fmi2::fmi2Status, Vec<f64>) {
    let mut out = vec![f64::NAN; vrs.len()];
    // SAFETY: as above.
    let s = unsafe {
        (f.api.get_real_output_derivatives.unwrap())(
            f.c,
            vrs.as_ptr(),
            vrs.len(),
            orders.as_ptr(),
            out.as_mut_ptr(),
        )
    };
    (s, out)
}

#[test]
fn the_fmu_takes_the_base_mass_the_force_and_input_derivatives() {
    let f = Instance::new("coupling_c_api");
    f.set_real(vr::M_BASE, M_BASE);
    // The weight carried by the mounts: the 2000 J impact, the base recoiling. With a
    // base mass F_ext is set before initialization ends (it would be refused).
    let carried = -(142.85 + M_BASE) * 9.82;
    assert_eq!(f.set_real(vr::F_EXT, carried), OK);
    f.initialize();
    let (_, n) = f.run(0.0, 1e-3, 100);
    assert_eq!(n, 100);
    let (x_base, v_base) = (f.real(vr::X_BASE), f.real(vr::V_BASE));
    assert!(x_base > 0.01 && v_base > 0.0, "{x_base} {v_base}");
    // x_base and v_base have no direct feedthrough from F_ext.
    assert_eq!(f.set_real(vr::F_EXT, carried + 1e4), OK);
    assert_eq!((f.real(vr::X_BASE), f.real(vr::V_BASE)), (x_base, v_base));
    // Output derivatives: d/dt x_base = v_base, d/dt x = v.
    let (s, d) = output_derivatives(&f, &[vr::X_BASE, vr::X], &[1, 1]);
    assert_eq!(s, OK);
    assert_eq!(d[0], v_base);
    assert_eq!(d[1], f.real(vr::V));
}

#[test]
fn bad_input_derivatives_and_output_derivative_orders_are_refused() {
    for (vrs, orders, values, words) in [
        (vec![vr::X], vec![1], vec![1.0], "is not an input"),
        (vec![vr::F_EXT], vec![3], vec![1.0], "order 3"),
        (vec![vr::A_BASE], vec![0], vec![1.0], "order 0"),
        (vec![vr::A_BASE], vec![1], vec![f64::NAN], "must be finite"),
        (vec![9999], vec![1], vec![1.0], "unknown value reference"),
    ] {
        let f = Instance::new("coupling_bad_derivatives");
        f.initialize();
        assert_eq!(f.do_step(0.0, 0.1), OK);
        let before = f.outputs();
        let mark = f.mark();
        assert_eq!(set_input_derivatives(&f, &vrs, &orders, &values), ERROR);
        assert!(
            f.logged_since(mark, &[words]),
            "{:?}",
            f.messages_since(mark)
        );
        assert_eq!(f.outputs(), before);
    }
    let f = Instance::new("coupling_bad_output_orders");
    f.initialize();
    for (vrs, orders, words) in [
        (vec![vr::X], vec![2], "maxOutputDerivativeOrder is 1"),
        (vec![vr::M], vec![1], "is not an output"),
        (vec![vr::STUCK], vec![1], "not of type Real"),
    ] {
        let mark = f.mark();
        assert_eq!(output_derivatives(&f, &vrs, &orders).0, ERROR);
        assert!(
            f.logged_since(mark, &[words]),
            "{:?}",
            f.messages_since(mark)
        );
        f.reset();
        f.initialize();
    }
}

#[test]
fn input_derivatives_set_before_the_start_apply_from_the_start() {
    // a_base = 0 + 50 t over the first step: v_base(0.1) = 50 * 0.01 / 2 exactly.
    let f = Instance::new("coupling_derivatives_at_start");
    assert_eq!(f.setup(Some(1e-10), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(set_input_derivatives(&f, &[vr::A_BASE], &[1], &[50.0]), OK);
    assert_eq!(f.exit_init(), OK);
    assert_eq!(f.do_step(0.0, 0.1), OK);
    assert!((f.real(vr::V_BASE) - 0.25).abs() < 1e-14);
    assert!((f.real(vr::A_BASE) - 5.0).abs() < 1e-14);
    // After the step the input is held at the value it reached.
    assert_eq!(f.do_step(0.1, 0.1), OK);
    assert!((f.real(vr::V_BASE) - 0.75).abs() < 1e-13);
}
