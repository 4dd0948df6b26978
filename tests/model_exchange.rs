//! Model Exchange through the built library's raw C API: the standard's calling
//! sequence in every reachable ME state, bad input, FMU states, directional
//! derivatives against central differences, and a fixed-step forward-Euler importer
//! that reproduces the co-simulation's lower stop to its own discretization error.

mod common;

use common::{ERROR, Instance, OK, vr};
use fmi_sys::fmi2::*;

/// Value references of the state derivatives.
const DER_X: u32 = 400;
const DER_V: u32 = 401;
const DER_E: u32 = 402;
const DER_X_BASE: u32 = 403;
const DER_V_BASE: u32 = 404;
const NX: usize = 5;
const NZ: usize = qzs_isolator::model::indicators::EVENT_INDICATORS;

/// A Model Exchange instance.
fn model_exchange(name: &str) -> Instance {
    Instance::model_exchange(name, true).expect("fmi2Instantiate(ModelExchange)")
}

// The ME calls, each with valid arguments for this model.
// SAFETY (all): a live instance; the arrays have the lengths passed.
fn enter_event_mode(f: &Instance) -> fmi2Status {
    unsafe { (f.api.enter_event_mode.unwrap())(f.c) }
}
fn new_discrete_states(f: &Instance) -> (fmi2Status, fmi2EventInfo) {
    f.new_discrete_states()
}
fn enter_continuous_time_mode(f: &Instance) -> fmi2Status {
    unsafe { (f.api.enter_continuous_time_mode.unwrap())(f.c) }
}
fn completed_integrator_step(f: &Instance) -> (fmi2Status, bool) {
    let (mut enter, mut terminate) = (9, 9);
    let s =
        unsafe { (f.api.completed_integrator_step.unwrap())(f.c, 1, &mut enter, &mut terminate) };
    (s, enter != 0)
}
fn set_time(f: &Instance, t: f64) -> fmi2Status {
    unsafe { (f.api.set_time.unwrap())(f.c, t) }
}
fn set_states(f: &Instance, x: &[f64]) -> fmi2Status {
    unsafe { (f.api.set_continuous_states.unwrap())(f.c, x.as_ptr(), x.len()) }
}
fn states(f: &Instance) -> (fmi2Status, [f64; NX]) {
    let mut x = [f64::NAN; NX];
    let s = unsafe { (f.api.get_continuous_states.unwrap())(f.c, x.as_mut_ptr(), NX) };
    (s, x)
}
fn derivatives(f: &Instance) -> (fmi2Status, [f64; NX]) {
    let mut dx = [f64::NAN; NX];
    let s = unsafe { (f.api.get_derivatives.unwrap())(f.c, dx.as_mut_ptr(), NX) };
    (s, dx)
}
fn indicators(f: &Instance) -> (fmi2Status, [f64; NZ]) {
    let mut z = [f64::NAN; NZ];
    let s = unsafe { (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), NZ) };
    (s, z)
}
fn nominals(f: &Instance) -> (fmi2Status, [f64; NX]) {
    let mut n = [f64::NAN; NX];
    let s = unsafe { (f.api.get_nominals_of_continuous_states.unwrap())(f.c, n.as_mut_ptr(), NX) };
    (s, n)
}
fn directional(f: &Instance, unknowns: &[u32], known: u32) -> (fmi2Status, Vec<f64>) {
    let mut out = vec![f64::NAN; unknowns.len()];
    let seed = 1.0;
    let s = unsafe {
        (f.api.get_directional_derivative.unwrap())(
            f.c,
            unknowns.as_ptr(),
            unknowns.len(),
            &known,
            1,
            &seed,
            out.as_mut_ptr(),
        )
    };
    (s, out)
}

/// Instantiated → initialization (with `setup`) → event mode → continuous time.
fn into_continuous_time(f: &Instance, setup: impl FnOnce(&Instance)) {
    assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    setup(f);
    assert_eq!(f.exit_init(), OK);
    let (s, info) = new_discrete_states(f);
    assert_eq!(s, OK, "{:?}", f.messages());
    assert_eq!(info.newDiscreteStatesNeeded, 0);
    assert_eq!(enter_continuous_time_mode(f), OK);
}

// ---------------------------------------------------------------------------------
// Calling sequence
// ---------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy)]
enum MeState {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
}

const ME_STATES: [MeState; 6] = [
    MeState::Instantiated,
    MeState::InitializationMode,
    MeState::EventMode,
    MeState::ContinuousTimeMode,
    MeState::Terminated,
    MeState::Error,
];

impl MeState {
    fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "instantiated",
            Self::InitializationMode => "initializationMode",
            Self::EventMode => "eventMode",
            Self::ContinuousTimeMode => "continuousTimeMode",
            Self::Terminated => "terminated",
            Self::Error => "error",
        }
    }

    fn enter(self, name: &str) -> Instance {
        let f = model_exchange(name);
        match self {
            Self::Instantiated => {}
            Self::InitializationMode => {
                assert_eq!(f.enter_init(), OK);
            }
            Self::EventMode => {
                assert_eq!(f.enter_init(), OK);
                assert_eq!(f.exit_init(), OK);
            }
            Self::ContinuousTimeMode => into_continuous_time(&f, |_| {}),
            Self::Terminated => {
                into_continuous_time(&f, |_| {});
                assert_eq!(f.terminate(), OK);
            }
            Self::Error => {
                into_continuous_time(&f, |_| {});
                // NaN states are refused with fmi2Error: the instance is in `error`.
                assert_eq!(set_states(&f, &[f64::NAN, 0.0, 0.0]), ERROR);
            }
        }
        f
    }
}

type Call = fn(&Instance) -> fmi2Status;

/// The standard's ME table (FMI 2.0.1-2.0.4, section 3.2.3, a call allowed where any
/// edition allows it) for the functions this test
/// calls, over `ME_STATES`. Co-Simulation's functions (fmi2DoStep and the like) are
/// not in it: on an ME instance they must fail, by the table or with a message.
fn me_table() -> Vec<(&'static str, Call, [u8; 6])> {
    vec![
        (
            "fmi2SetupExperiment",
            |f| f.setup(Some(1e-8), 0.0, None),
            [1, 0, 0, 0, 0, 0],
        ),
        (
            "fmi2EnterInitializationMode",
            |f| f.enter_init(),
            [1, 0, 0, 0, 0, 0],
        ),
        (
            "fmi2ExitInitializationMode",
            |f| f.exit_init(),
            [0, 1, 0, 0, 0, 0],
        ),
        ("fmi2Terminate", |f| f.terminate(), [0, 0, 1, 1, 0, 0]),
        ("fmi2Reset", |f| f.reset(), [1, 1, 1, 1, 1, 1]),
        (
            "fmi2GetReal",
            |f| f.get_reals(&[vr::X]).0,
            [0, 1, 1, 1, 1, 1],
        ),
        (
            "fmi2SetReal",
            |f| f.set_real(vr::A_BASE, 0.5),
            [1, 1, 1, 1, 0, 0],
        ),
        (
            "fmi2SetInteger",
            // No variables: the table alone decides (the Integers are all fixed
            // parameters, refused after initialization with their own message).
            |f| unsafe { (f.api.set_integer.unwrap())(f.c, std::ptr::null(), 0, std::ptr::null()) },
            [1, 1, 1, 0, 0, 0],
        ),
        (
            "fmi2GetFMUstate",
            |f| {
                let (s, mut state) = f.get_state();
                if !state.0.is_null() {
                    assert_eq!(f.free_state(&mut state), OK);
                }
                s
            },
            [1, 1, 1, 1, 1, 1],
        ),
        ("fmi2EnterEventMode", enter_event_mode, [0, 0, 1, 1, 0, 0]),
        (
            "fmi2NewDiscreteStates",
            |f| new_discrete_states(f).0,
            [0, 0, 1, 0, 0, 0],
        ),
        (
            "fmi2EnterContinuousTimeMode",
            enter_continuous_time_mode,
            [0, 0, 1, 0, 0, 0],
        ),
        (
            "fmi2CompletedIntegratorStep",
            |f| completed_integrator_step(f).0,
            [0, 0, 0, 1, 0, 0],
        ),
        ("fmi2SetTime", |f| set_time(f, 0.0), [0, 0, 1, 1, 0, 0]),
        (
            "fmi2SetContinuousStates",
            |f| set_states(f, &[0.0, 5.0, 0.0, 0.0, 0.0]),
            [0, 0, 0, 1, 0, 0],
        ),
        (
            "fmi2GetEventIndicators",
            |f| indicators(f).0,
            [0, 1, 1, 1, 1, 1],
        ),
        (
            "fmi2GetContinuousStates",
            |f| states(f).0,
            [0, 1, 1, 1, 1, 1],
        ),
        // "x" in the Initialization Mode column in every edition 2.0.1-2.0.4.
        (
            "fmi2GetDerivatives",
            |f| derivatives(f).0,
            [0, 1, 1, 1, 1, 1],
        ),
        // Initialization Mode: "x" from FMI 2.0.3 on (empty in 2.0.1 and 2.0.2).
        (
            "fmi2GetNominalsOfContinuousStates",
            |f| nominals(f).0,
            [1, 1, 1, 1, 1, 1],
        ),
        (
            "fmi2GetDirectionalDerivative",
            |f| directional(f, &[DER_V], vr::X).0,
            [0, 1, 1, 1, 1, 1],
        ),
    ]
}

#[test]
fn every_model_exchange_function_follows_the_standards_calling_sequence_table() {
    let mut wrong = Vec::new();
    for (column, state) in ME_STATES.into_iter().enumerate() {
        for (function, call, allowed) in me_table() {
            let name = format!("me_table_{}_{function}", state.name());
            let f = state.enter(&name);
            let mark = f.mark();
            let status = call(&f);
            let log = f.messages_since(mark);
            let illegal = format!("{function}: illegal call in state {}", state.name());
            if allowed[column] == 1 {
                if status != OK {
                    wrong.push(format!("{name}: allowed but {status}: {log:?}"));
                }
            } else if status != ERROR || !log.iter().any(|m| m == &illegal) {
                wrong.push(format!("{name}: not allowed, got {status} and {log:?}"));
            }
        }
        // Co-Simulation's stepping is no call of a Model Exchange instance.
        let f = state.enter(&format!("me_table_{}_doStep", state.name()));
        assert_eq!(
            f.do_step(0.0, 1e-3),
            ERROR,
            "fmi2DoStep in {}",
            state.name()
        );
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn model_exchange_functions_are_refused_on_a_co_simulation_instance() {
    let f = Instance::new("me_on_cs");
    assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    // initializationMode: allowed by the table, refused for the interface.
    f.expect(
        ERROR,
        &["fmi2GetEventIndicators", "instantiated for Co-Simulation"],
        |f| indicators(f).0,
    );
    let f = Instance::new("me_on_cs_2");
    f.initialize();
    f.expect(
        ERROR,
        &["fmi2EnterEventMode: this instance was instantiated for Co-Simulation; the function belongs to Model Exchange"],
        enter_event_mode,
    );
}

/// The Co-Simulation functions on a Model Exchange instance
/// are refused with a message naming the interface, in initialization mode, event
/// mode and continuous-time mode (on the main branch fmi2GetRealOutputDerivatives,
/// fmi2SetRealInputDerivatives and fmi2GetRealStatus answered fmi2OK, and the first
/// left a Co-Simulation run inside the instance that its FMU states then refused).
#[test]
fn co_simulation_functions_are_refused_on_a_model_exchange_instance() {
    type Call = fn(&Instance) -> fmi2Status;
    // SAFETY (each call): a live instance, valid arguments.
    let calls: [(&str, Call); 9] = [
        ("fmi2GetRealOutputDerivatives", |f| unsafe {
            let (r, o, mut v) = (vr::X, 1, 0.0);
            (f.api.get_real_output_derivatives.unwrap())(f.c, &r, 1, &o, &mut v)
        }),
        ("fmi2SetRealInputDerivatives", |f| unsafe {
            let (r, o, v) = (vr::A_BASE, 1, 1.0);
            (f.api.set_real_input_derivatives.unwrap())(f.c, &r, 1, &o, &v)
        }),
        ("fmi2GetRealStatus", |f| f.last_successful_time().0),
        ("fmi2GetStatus", |f| {
            f.status(fmi2StatusKind_fmi2DoStepStatus).0
        }),
        ("fmi2GetIntegerStatus", |f| unsafe {
            let mut v = 0;
            (f.api.get_integer_status.unwrap())(f.c, fmi2StatusKind_fmi2DoStepStatus, &mut v)
        }),
        ("fmi2GetBooleanStatus", |f| {
            f.boolean_status(fmi2StatusKind_fmi2Terminated).0
        }),
        ("fmi2GetStringStatus", |f| unsafe {
            let mut v = std::ptr::null();
            (f.api.get_string_status.unwrap())(f.c, fmi2StatusKind_fmi2PendingStatus, &mut v)
        }),
        ("fmi2DoStep", |f| f.do_step(0.0, 1e-3)),
        ("fmi2CancelStep", Instance::cancel_step),
    ];
    type Enter = fn(&Instance);
    let states: [(&str, Enter); 3] = [
        ("eventMode", Instance::initialize),
        ("continuousTimeMode", |f| {
            f.initialize();
            assert_eq!(new_discrete_states(f).0, OK);
            assert_eq!(enter_continuous_time_mode(f), OK);
        }),
        ("initializationMode", |f| {
            assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
            assert_eq!(f.enter_init(), OK);
        }),
    ];
    for (function, call) in calls {
        for (state, enter) in states {
            let f = model_exchange(&format!("cs_on_me_{function}_{state}"));
            enter(&f);
            let message = format!(
                "{function}: this instance was instantiated for Model Exchange; the function \
                 belongs to Co-Simulation"
            );
            f.expect(ERROR, &[&message], call);
        }
    }
    // The instance refused fmi2GetRealOutputDerivatives and holds no Co-Simulation
    // run: its FMU state serializes and reads back, and it goes on after a reset.
    let f = model_exchange("cs_on_me_state");
    f.initialize();
    assert_eq!(calls[0].1(&f), ERROR);
    let (s, mut state) = f.get_state();
    assert_eq!(s, OK);
    let (s, bytes) = f.serialize(&state);
    assert_eq!(s, OK);
    let (s, mut copy) = f.deserialize(&bytes);
    assert_eq!(s, OK, "{:?}", f.messages());
    assert_eq!(f.free_state(&mut copy), OK);
    assert_eq!(f.free_state(&mut state), OK);
    assert_eq!(f.reset(), OK);
    f.initialize();
    assert_eq!(enter_event_mode(&f), OK);
}

// ---------------------------------------------------------------------------------
// Bad input, states, derivatives
// ---------------------------------------------------------------------------------

#[test]
fn bad_arguments_are_refused_and_the_state_is_kept() {
    let f = model_exchange("me_bad");
    into_continuous_time(&f, |_| {});
    let (_, before) = states(&f);
    // Wrong length: the model has 3 states and 5 indicators.
    f.expect(
        ERROR,
        &["fmi2SetContinuousStates: nx = 2, but this model has 5"],
        |f| set_states(f, &[0.1, 0.2]),
    );
    let f = model_exchange("me_bad_2");
    into_continuous_time(&f, |_| {});
    f.expect(ERROR, &["fmi2GetEventIndicators: ni = 4"], |f| {
        let mut z = [0.0; 4];
        unsafe { (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), 4) }
    });
    let f = model_exchange("me_bad_3");
    into_continuous_time(&f, |_| {});
    f.expect(
        ERROR,
        &[
            "fmi2SetContinuousStates",
            "must be finite",
            "the state is kept",
        ],
        |f| set_states(f, &[0.1, f64::INFINITY, 0.0, 0.0, 0.0]),
    );
    assert_eq!(
        states(&f).1,
        before,
        "the refused state did not replace the old one"
    );
    let f = model_exchange("me_bad_4");
    into_continuous_time(&f, |_| {});
    f.expect(ERROR, &["fmi2SetTime", "must be finite"], |f| {
        set_time(f, f64::NAN)
    });
    let f = model_exchange("me_bad_5");
    into_continuous_time(&f, |_| {});
    f.expect(ERROR, &["eventInfo is NULL"], |f| {
        assert_eq!(enter_event_mode(f), OK);
        unsafe { (f.api.new_discrete_states.unwrap())(f.c, std::ptr::null_mut()) }
    });
    let f = model_exchange("me_bad_6");
    into_continuous_time(&f, |_| {});
    f.expect(
        ERROR,
        &["der(v) is calculated by the model and cannot be set"],
        |f| f.set_real(DER_V, 1.0),
    );
}

#[test]
fn derivatives_are_the_equation_of_motion_and_zero_while_stuck() {
    let f = model_exchange("me_derivatives");
    into_continuous_time(&f, |_| {});
    let (s, x) = states(&f);
    assert_eq!(s, OK);
    assert_eq!(x, [0.0, 5.291634914655725, 0.0, 0.0, 0.0]);
    let (_, dx) = derivatives(&f);
    assert_eq!(dx[0], x[1], "der(x) = v");
    // At x = 0 the variable friction is zero: m x'' = m g - R(0).
    let p = qzs_isolator::model::Parameters::default();
    let expected = (p.m * p.g - qzs_isolator::model::restoring_force(&p, 0.0)) / p.m;
    assert!(
        (dx[1] - expected).abs() <= 1e-12 * p.g,
        "{dx:?} vs {expected}"
    );
    assert_eq!(
        f.get_reals(&[DER_X, DER_V, DER_E, DER_X_BASE, DER_V_BASE])
            .1,
        dx.to_vec()
    );
    let (_, z) = indicators(&f);
    assert!(z.iter().all(|&z| z > 0.0), "{z:?}");
    // Stuck: constant friction at rest.
    let f = model_exchange("me_stuck");
    into_continuous_time(&f, |f| {
        assert_eq!(f.set_integer(vr::FRICTION_MODEL, 1), OK);
        assert_eq!(f.set_real(vr::V_START, 0.0), OK);
    });
    assert_eq!(derivatives(&f).1, [0.0; NX]);
    let stuck = unsafe {
        let mut b = 0;
        (f.api.get_boolean.unwrap())(f.c, &vr::STUCK, 1, &mut b);
        b
    };
    assert_eq!(stuck, 1);
    assert_eq!(nominals(&f).1, [0.1, 1.0, 1000.0, 0.1, 1.0]);
}

#[test]
fn fmu_states_round_trip_in_model_exchange_and_are_refused_across_interfaces() {
    let f = model_exchange("me_state");
    into_continuous_time(&f, |_| {});
    assert_eq!(set_states(&f, &[0.3, 2.0, 100.0, 0.02, -0.4]), OK);
    let (s, mut saved) = f.get_state();
    assert_eq!(s, OK);
    let (_, bytes) = f.serialize(&saved);
    assert_eq!(set_states(&f, &[0.5, -1.0, 200.0, 0.0, 0.0]), OK);
    assert_eq!(f.set_state(&saved), OK);
    assert_eq!(states(&f).1, [0.3, 2.0, 100.0, 0.02, -0.4]);
    let (s, mut restored) = f.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(set_states(&f, &[0.5, -1.0, 200.0, 0.0, 0.0]), OK);
    assert_eq!(f.set_state(&restored), OK);
    assert_eq!(states(&f).1, [0.3, 2.0, 100.0, 0.02, -0.4]);
    // A Co-Simulation instance refuses the Model Exchange state.
    let cs = Instance::new("me_state_cs");
    cs.initialize();
    let (s, mut foreign) = cs.deserialize(&bytes);
    assert_eq!(s, OK);
    cs.expect(
        ERROR,
        &["fmi2SetFMUstate", "a Model Exchange instance"],
        |c| c.set_state(&foreign),
    );
    for (owner, state) in [(&f, &mut saved), (&f, &mut restored)] {
        assert_eq!(owner.free_state(state), OK);
    }
    assert_eq!(f.free_state(&mut foreign), OK);
}

#[test]
fn directional_derivatives_match_central_differences_of_the_derivatives() {
    // Sliding on the ramp (x = 0.2 m, v = 3 m/s), on a prescribed base and on a 50 kg
    // base mass. Unknowns: the five state derivatives, a_body, F_base; knowns: the
    // states and the input the coupling form reads. Central differences with step
    // 1e-6 of fmi2GetDerivatives / fmi2GetReal: error O(h^2), bound 1e-6 relative
    // (plus 1e-7 absolute for the zeros).
    for (m_base, input) in [(0.0, vr::A_BASE), (50.0, vr::F_EXT)] {
        let f = model_exchange("me_jacobian");
        into_continuous_time(&f, |f| {
            assert_eq!(f.set_real(vr::M_BASE, m_base), OK);
            // A base mass needs F_ext before initialization ends.
            assert_eq!(f.set_real(vr::F_EXT, -1800.0), OK);
        });
        let y0 = [0.2, 3.0, 10.0, 0.01, -0.5];
        let u0 = if m_base > 0.0 { -1800.0 } else { 0.0 };
        assert_eq!(set_states(&f, &y0), OK);
        assert_eq!(f.set_real(input, u0), OK);
        let unknowns = [
            DER_X,
            DER_V,
            DER_E,
            DER_X_BASE,
            DER_V_BASE,
            vr::A_BODY,
            vr::F_BASE,
        ];
        let knowns = [
            vr::X,
            vr::V,
            vr::E_DISSIPATED,
            vr::X_BASE,
            vr::V_BASE,
            input,
        ];
        for (column, &known) in knowns.iter().enumerate() {
            let (s, analytic) = directional(&f, &unknowns, known);
            assert_eq!(s, OK, "{:?}", f.messages());
            let h = if known == vr::F_EXT { 1e-2 } else { 1e-6 };
            let at = |delta: f64| {
                if column < NX {
                    let mut y = y0;
                    y[column] += delta;
                    assert_eq!(set_states(&f, &y), OK);
                } else {
                    assert_eq!(f.set_real(input, u0 + delta), OK);
                }
                let values = f.get_reals(&unknowns).1;
                assert_eq!(set_states(&f, &y0), OK);
                assert_eq!(f.set_real(input, u0), OK);
                values
            };
            let (ahead, behind) = (at(h), at(-h));
            for i in 0..unknowns.len() {
                let numeric = (ahead[i] - behind[i]) / (2.0 * h);
                assert!(
                    (analytic[i] - numeric).abs() <= 1e-6 * analytic[i].abs() + 1e-7,
                    "m_base {m_base}: d{}/d{known}: {} vs {numeric}",
                    unknowns[i],
                    analytic[i]
                );
            }
        }
        if m_base == 0.0 {
            // der(v) = x'' has d/da_base = -1 while sliding; a_body does not depend on it,
            // and the base's acceleration is a_base itself.
            let (_, d) = directional(&f, &[DER_V, vr::A_BODY, DER_V_BASE], vr::A_BASE);
            assert_eq!(d, vec![-1.0, 0.0, 1.0]);
        }
    }
}

// ---------------------------------------------------------------------------------
// A fixed-step importer
// ---------------------------------------------------------------------------------

/// Forward Euler through the C API with the event handling of a simple importer:
/// the event is seen at the end of the step that crosses it (no root location).
fn euler_x_max(h: f64, t_end: f64) -> (f64, usize) {
    let f = model_exchange("me_euler");
    into_continuous_time(&f, |_| {});
    let mut z = indicators(&f).1;
    let mut t = 0.0;
    let mut events = 0;
    while t < t_end {
        let (_, x) = states(&f);
        let (_, dx) = derivatives(&f);
        t += h;
        assert_eq!(set_time(&f, t), OK);
        let y: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + h * d).collect();
        assert_eq!(set_states(&f, &y), OK);
        let (s, enter) = completed_integrator_step(&f);
        assert_eq!((s, enter), (OK, false));
        let z_new = indicators(&f).1;
        if z.iter().zip(&z_new).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            assert_eq!(enter_event_mode(&f), OK);
            let (s, info) = new_discrete_states(&f);
            assert_eq!(s, OK);
            assert_eq!(info.newDiscreteStatesNeeded, 0);
            assert_eq!(enter_continuous_time_mode(&f), OK);
            events += 1;
        }
        z = indicators(&f).1;
    }
    (f.real(vr::X_MAX), events)
}

#[test]
fn a_fixed_step_euler_importer_reproduces_the_lower_stop() {
    // Co-Simulation and the scipy reference: x_max = 0.6999220977 m. Forward Euler's
    // error is first order: measured 5.0e-5 m at h = 1e-5 s and 2.5e-5 at 5e-6 s.
    const X_MAX: f64 = 0.699_922_097_7;
    let (coarse, events) = euler_x_max(1e-5, 0.4);
    let (fine, _) = euler_x_max(5e-6, 0.4);
    let (e1, e2) = ((coarse - X_MAX).abs(), (fine - X_MAX).abs());
    println!("Euler x_max error: {e1:.2e} m at 1e-5 s, {e2:.2e} m at 5e-6 s; {events} events");
    assert!(e1 < 2e-4, "x_max {coarse}");
    assert!(e1 / e2 > 1.6 && e1 / e2 < 2.5, "first order: {e1} vs {e2}");
    assert!(events >= 2, "the kink at x_star and the stop");
}
