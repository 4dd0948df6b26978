//! The packaged FMI 3.0 FMU (`target/fmu/fmi3/QzsIsolator.fmu`, written by
//! `./build-fmu`) imported and run by a third-party importer: rust-fmi's `fmi` crate
//! 0.8 (FMI 3.0, Co-Simulation and Model Exchange). It parses `modelDescription.xml`
//! with its own strict schema (unknown attributes and elements are errors), loads
//! `binaries/x86_64-linux/QzsIsolator.so` and drives it. For Co-Simulation it passes
//! a NULL `instanceEnvironment` and no `intermediateUpdate` callback.

use fmi::EventFlags;
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::instance::{InstanceCS, InstanceME};
use fmi::fmi3::{CoSimulation, Common, Fmi3Model, ModelExchange};
use fmi::traits::FmiImport;
use qzs_isolator::fmi::fmi3::model_description::instantiation_token;
use qzs_isolator::fmi::fmi3::{Extra, TIME_VALUE_REFERENCE};
use qzs_isolator::fmi::variables::{STATES, VARIABLES, Var};
use qzs_isolator::model::indicators::EVENT_INDICATORS;
use std::path::{Path, PathBuf};

/// Paper case 2 (the defaults): the lower stop and the first upper stop from an
/// independent solution, scipy's DOP853 at rtol 1e-12 with the stops and kinks as
/// events (qzs/reference.py; the same numbers as tests/fmi_importer.rs).
const CASE2_X_MAX: f64 = 0.699_922_097_718;
const CASE2_X_MIN: f64 = -0.110_033_788_731;
/// The required bound for x_max and x_min against the reference.
const CASE2_TOLERANCE: f64 = 2e-5;

fn fmu_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fmu/fmi3/QzsIsolator.fmu")
}

fn import() -> Fmi3Import {
    let path = fmu_path();
    assert!(
        path.is_file(),
        "{} is missing: run ./build-fmu before cargo test",
        path.display()
    );
    fmi::import::from_path(&path)
        .unwrap_or_else(|e| panic!("rust-fmi 0.8 rejects {}: {e} ({e:?})", path.display()))
}

use qzs_isolator::fmi::variables::value_reference_of as vr;

fn float64<I: Common>(fmu: &mut I, refs: &[u32]) -> Vec<f64> {
    let mut values = vec![f64::NAN; refs.len()];
    fmu.get_float64(refs, &mut values)
        .unwrap_or_else(|e| panic!("get_float64({refs:?}): {e:?}"));
    values
}

#[test]
fn importer_parses_the_fmi3_description_with_the_fmi2_names_and_value_references() {
    let import = import();
    let md = import.model_description();
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(md.instantiation_token, instantiation_token());
    assert!(md.model_exchange.is_some() && md.co_simulation.is_some());
    let vars: Vec<(String, u32)> = md
        .model_variables
        .iter_abstract()
        .map(|v| (v.name().to_owned(), v.value_reference()))
        .collect();
    // Every FMI 2.0 variable with its name and value reference, plus time and the
    // event indicators, and nothing else.
    for v in &VARIABLES {
        assert!(
            vars.contains(&(v.name.to_owned(), v.value_reference)),
            "{} ({}) missing",
            v.name,
            v.value_reference
        );
    }
    for extra in Extra::all() {
        assert!(vars.contains(&(extra.name(), extra.value_reference())));
    }
    assert_eq!(vars.len(), VARIABLES.len() + 1 + EVENT_INDICATORS);
    let dir = import.archive_path();
    for entry in [
        "binaries/x86_64-linux/QzsIsolator.so",
        "binaries/x86_64-windows/QzsIsolator.dll",
    ] {
        assert!(dir.join(entry).is_file(), "{entry} missing from the FMU");
    }
}

/// Co-Simulation, 2000 steps of 1 ms; with early return allowed the master starts
/// the next step where the last one returned. Returns (x_max, x_min, early returns,
/// steps that asked for event handling).
fn co_simulation(event_mode: bool, early_return: bool) -> (f64, f64, usize, usize) {
    let import = import();
    let mut fmu: InstanceCS = import
        .instantiate_cs("cs", false, true, event_mode, early_return, &[])
        .unwrap_or_else(|e| panic!("instantiate_cs: {e:?}"));
    Common::enter_initialization_mode(&mut fmu, Some(1e-8), 0.0, Some(2.0))
        .expect("enter_initialization_mode");
    Common::exit_initialization_mode(&mut fmu).expect("exit_initialization_mode");
    let mut flags = EventFlags::default();
    if event_mode {
        Common::update_discrete_states(&mut fmu, &mut flags).expect("update");
        fmu.enter_step_mode().expect("enter_step_mode");
    }
    let (mut early_returns, mut events) = (0, 0);
    let mut t = 0.0;
    let mut i = 0u32;
    while i < 2000 {
        let next = f64::from(i + 1) * 1e-3;
        let (mut handle, mut terminate, mut early, mut reached) = (false, false, false, 0.0);
        fmu.do_step(
            t,
            next - t,
            true,
            &mut handle,
            &mut terminate,
            &mut early,
            &mut reached,
        )
        .unwrap_or_else(|e| panic!("do_step({t}): {e:?}"));
        assert!(!terminate);
        assert!(early_return || !early, "early return only when allowed");
        assert!(
            event_mode || !handle,
            "eventHandlingNeeded only in event mode"
        );
        if early {
            early_returns += 1;
            assert!(t < reached && reached < next, "{t} < {reached} < {next}");
            t = reached;
        } else {
            assert_eq!(reached, next);
            t = next;
            i += 1;
        }
        if handle {
            events += 1;
            Common::enter_event_mode(&mut fmu).expect("enter_event_mode");
            Common::update_discrete_states(&mut fmu, &mut flags).expect("update");
            assert!(!flags.discrete_states_need_update);
            fmu.enter_step_mode().expect("enter_step_mode");
        }
    }
    let time = float64(&mut fmu, &[TIME_VALUE_REFERENCE])[0];
    assert_eq!(time, t);
    let x = float64(&mut fmu, &[vr(Var::XMax), vr(Var::XMin)]);
    Common::terminate(&mut fmu).expect("terminate");
    (x[0], x[1], early_returns, events)
}

#[test]
fn co_simulation_reproduces_case_2_alike_with_and_without_event_mode_and_early_return() {
    let plain = co_simulation(false, false);
    assert!((plain.0 - CASE2_X_MAX).abs() < CASE2_TOLERANCE, "{plain:?}");
    assert!((plain.1 - CASE2_X_MIN).abs() < CASE2_TOLERANCE, "{plain:?}");
    assert_eq!((plain.2, plain.3), (0, 0));
    // Event mode and early return change where the master sees the events, not the
    // trajectory: the extremes are the same bits.
    let events = co_simulation(true, false);
    let early = co_simulation(true, true);
    for run in [events, early] {
        assert_eq!((run.0, run.1), (plain.0, plain.1), "{run:?} vs {plain:?}");
    }
    // Case 2 has several friction events in 2 s (the kinks at x_star and 0 on the
    // way down and back, the stops). The FMU handles each inside the step, so none
    // needs the importer's event mode (FMI 3.0.2 section 4.2.1, eventHandlingNeeded);
    // with early return the step still returns at each.
    assert_eq!((events.3, early.3), (0, 0), "{events:?} {early:?}");
    assert!(early.2 >= 4, "{early:?}");
}

/// Model Exchange with a forward-Euler master (h = 1e-5 s, no root location: the
/// event is handled at the end of the step that crosses it), as fmi-sim does.
#[test]
fn model_exchange_with_forward_euler_converges_to_the_co_simulation_x_max() {
    let import = import();
    let mut fmu: InstanceME = import
        .instantiate_me("me", false, true)
        .unwrap_or_else(|e| panic!("instantiate_me: {e:?}"));
    assert_eq!(fmu.get_number_of_continuous_states().unwrap(), STATES.len());
    assert_eq!(
        fmu.get_number_of_event_indicators().unwrap(),
        EVENT_INDICATORS
    );
    Common::enter_initialization_mode(&mut fmu, None, 0.0, Some(0.5))
        .expect("enter_initialization_mode");
    Common::exit_initialization_mode(&mut fmu).expect("exit_initialization_mode");
    let mut flags = EventFlags::default();
    Common::update_discrete_states(&mut fmu, &mut flags).expect("update");
    ModelExchange::enter_continuous_time_mode(&mut fmu).expect("ctm");
    let n = STATES.len();
    let (mut x, mut dx) = (vec![0.0; n], vec![0.0; n]);
    let (mut z, mut z_before) = (vec![0.0; EVENT_INDICATORS], vec![0.0; EVENT_INDICATORS]);
    fmu.get_event_indicators(&mut z_before).expect("indicators");
    let h = 1e-5;
    let mut events = 0;
    for i in 0..50_000 {
        fmu.get_continuous_states(&mut x).expect("states");
        fmu.get_continuous_state_derivatives(&mut dx)
            .expect("derivatives");
        for (xi, di) in x.iter_mut().zip(&dx) {
            *xi += h * di;
        }
        ModelExchange::set_time(&mut fmu, f64::from(i + 1) * h).expect("set_time");
        fmu.set_continuous_states(&x).expect("set states");
        let (mut enter, mut terminate) = (false, false);
        ModelExchange::completed_integrator_step(&mut fmu, true, &mut enter, &mut terminate)
            .expect("completed_integrator_step");
        assert!(!terminate);
        fmu.get_event_indicators(&mut z).expect("indicators");
        let crossed = z
            .iter()
            .zip(&z_before)
            .any(|(a, b)| (a > &0.0) != (b > &0.0));
        if enter || crossed {
            events += 1;
            Common::enter_event_mode(&mut fmu).expect("enter_event_mode");
            Common::update_discrete_states(&mut fmu, &mut flags).expect("update");
            ModelExchange::enter_continuous_time_mode(&mut fmu).expect("ctm");
            fmu.get_event_indicators(&mut z).expect("indicators");
        }
        std::mem::swap(&mut z, &mut z_before);
    }
    let x_max = float64(&mut fmu, &[vr(Var::XMax)])[0];
    // Forward Euler is first order: docs/validation.md has 5.0e-5 m at h = 1e-5 s with
    // fmi-sim; 1e-4 m holds it with a margin and still tells a wrong event apart
    // (a stop handled at the wrong place moves x_max by centimetres).
    assert!((x_max - CASE2_X_MAX).abs() < 1e-4, "x_max = {x_max}");
    assert!(events >= 2, "the kink at x_star and the stop: {events}");
    Common::terminate(&mut fmu).expect("terminate");
}
