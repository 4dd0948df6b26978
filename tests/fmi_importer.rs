//! The packaged FMU (`target/fmu/QzsIsolator.fmu`, written by `./build-fmu`) imported
//! and run by a third-party importer: rust-fmi's `fmi` crate 0.8 (FMI 2.0,
//! Co-Simulation). It unzips the archive, parses `modelDescription.xml` with its own
//! strict schema (hard-xml), loads `binaries/linux64/QzsIsolator.so` and drives it.

mod common;

use common::vr;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::{Causality, Initial, ScalarVariableElement, Variability};
use fmi::traits::{FmiImport, FmiStatus};
use qzs_isolator::fmi::model_description::{MODEL_IDENTIFIER, guid};
use qzs_isolator::fmi::variables::{self, BaseType, VARIABLES};
use std::path::{Path, PathBuf};

/// Paper case 2 (the defaults): the lower stop and the first upper stop from an
/// independent solution, scipy's DOP853 at rtol 1e-12 with the stops and kinks as
/// events (qzs/reference.py, `reference_first_oscillation`).
const CASE2_X_MAX: f64 = 0.699_922_097_718;
const CASE2_X_MIN: f64 = -0.110_033_788_731;

/// Where `./build-fmu` writes the FMU.
fn fmu_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fmu/QzsIsolator.fmu")
}

/// The FMU, imported; fails with instructions when it has not been built.
fn import() -> Fmi2Import {
    let path = fmu_path();
    assert!(
        path.is_file(),
        "{} is missing: run ./build-fmu before cargo test (it builds the release \
         library and packages the FMU)",
        path.display()
    );
    fmi::import::from_path(&path)
        .unwrap_or_else(|e| panic!("rust-fmi 0.8 rejects {}: {e} ({e:?})", path.display()))
}

/// A Co-Simulation instance with logging on; its messages are captured by the harness
/// logger (fmi-sys's C logger forwards them to `log`, keyed by instance name).
fn instantiate(import: &Fmi2Import, name: &str) -> InstanceCS {
    common::messages_of(name); // installs the capturing logger on first use
    import
        .instantiate_cs(name, false, true)
        .unwrap_or_else(|e| panic!("instantiate_cs({name}): {e:?}"))
}

fn log_of(name: &str) -> Vec<String> {
    common::messages_of(name)
        .into_iter()
        .map(|l| format!("[{}] {}", l.level, l.message))
        .collect()
}

/// Errors and warnings logged, except the one expected warning of the paper's own
/// rebound: x_2 = -0.11 m lies below x = -x0, where the tanh fit is extrapolated.
fn errors_of(name: &str) -> Vec<String> {
    common::messages_of(name)
        .into_iter()
        .filter(|l| l.level <= log::Level::Warn)
        .filter(|l| !l.message.contains("restoring-force characteristic"))
        .map(|l| l.message)
        .collect()
}

fn reals(fmu: &mut InstanceCS, name: &str, refs: &[u32]) -> Vec<f64> {
    let mut values = vec![f64::NAN; refs.len()];
    fmu.get_real(refs, &mut values)
        .unwrap_or_else(|e| panic!("get_real({refs:?}): {e:?}; log: {:?}", log_of(name)));
    values
}

fn real(fmu: &mut InstanceCS, name: &str, r: u32) -> f64 {
    reals(fmu, name, &[r])[0]
}

/// setup_experiment + enter/exit initialization, the FMI 2.0 sequence.
fn initialize(fmu: &mut InstanceCS, name: &str, tolerance: Option<f64>, start: f64, stop: f64) {
    fmu.setup_experiment(tolerance, start, Some(stop))
        .unwrap_or_else(|e| panic!("setup_experiment: {e:?}; log: {:?}", log_of(name)));
    Common::enter_initialization_mode(fmu)
        .unwrap_or_else(|e| panic!("enter_initialization_mode: {e:?}; log: {:?}", log_of(name)));
    Common::exit_initialization_mode(fmu)
        .unwrap_or_else(|e| panic!("exit_initialization_mode: {e:?}; log: {:?}", log_of(name)));
}

/// `n` communication steps of `h` from `t0`, each on a fresh grid point `t0 + i*h`.
/// Returns the extremes of `x` seen at the communication points.
fn run(fmu: &mut InstanceCS, name: &str, t0: f64, h: f64, n: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let t = t0 + i as f64 * h;
        fmu.do_step(t, h, true)
            .unwrap_or_else(|e| panic!("do_step({t}, {h}): {e:?}; log: {:?}", log_of(name)));
        let x = real(fmu, name, vr::X);
        lo = lo.min(x);
        hi = hi.max(x);
    }
    (lo, hi)
}

#[test]
fn importer_parses_the_model_description_and_sees_every_variable() {
    let import = import();
    let md = import.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, MODEL_IDENTIFIER);
    assert_eq!(md.guid, guid());

    // The archive holds what SPEC section 2 lists, and its XML is the committed one.
    let dir = import.archive_path();
    for entry in [
        "modelDescription.xml",
        "binaries/linux64/QzsIsolator.so",
        "documentation/index.html",
    ] {
        assert!(dir.join(entry).is_file(), "{entry} missing from the FMU");
    }
    let packaged = std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap();
    let committed =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("modelDescription.xml"))
            .unwrap();
    assert!(
        packaged == committed,
        "the FMU's modelDescription.xml is not the committed one: the FMU is stale, run ./build-fmu"
    );

    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert_eq!(cs.model_identifier, MODEL_IDENTIFIER);
    assert_eq!(cs.can_handle_variable_communication_step_size, Some(true));
    assert_eq!(cs.can_get_and_set_fmu_state, Some(true));
    assert_eq!(cs.can_serialize_fmu_state, Some(true));
    assert_eq!(cs.can_not_use_memory_management_functions, Some(true));
    assert_eq!(cs.needs_execution_tool, Some(false));
    assert_eq!(cs.can_be_instantiated_only_once_per_process, Some(false));
    let me = md.model_exchange.as_ref().expect("ModelExchange");
    assert_eq!(me.model_identifier, MODEL_IDENTIFIER);

    let de = md.default_experiment.as_ref().expect("DefaultExperiment");
    assert_eq!(de.start_time, Some(0.0));
    assert_eq!(de.stop_time, Some(2.0));
    assert_eq!(de.step_size, Some(0.001));
    assert_eq!(de.tolerance, Some(1e-8));

    // Variables: names, value references, causality, variability, initial, type, start.
    let vars: Vec<_> = md.get_model_variables().collect();
    assert_eq!(vars.len(), VARIABLES.len());
    for (sv, t) in vars.iter().zip(&VARIABLES) {
        let n = t.name;
        assert_eq!(sv.name, n);
        assert_eq!(sv.value_reference, t.value_reference, "{n}");
        assert_eq!(sv.description.as_deref(), Some(t.description), "{n}");
        assert_eq!(sv.causality.to_string(), t.causality.as_str(), "{n}");
        let (variability, initial) = match (&sv.causality, t.base_type) {
            (Causality::Parameter, _) => (Variability::Fixed, Some(Initial::Exact)),
            (Causality::Input, _) => (Variability::Continuous, None),
            (Causality::Output, BaseType::Boolean | BaseType::Integer) => {
                (Variability::Discrete, Some(Initial::Calculated))
            }
            (Causality::Output | Causality::Local, _) => {
                (Variability::Continuous, Some(Initial::Calculated))
            }
            (c, _) => panic!("{n}: unexpected causality {c}"),
        };
        assert_eq!(sv.variability, Some(variability), "{n}");
        assert_eq!(sv.initial, initial, "{n}");
        let start = variables::start_value(t.var);
        match (&sv.elem, t.base_type) {
            (ScalarVariableElement::Real(r), BaseType::Real) => {
                let expected = start.map(|s| s.parse::<f64>().unwrap());
                assert_eq!(r.start.map(f64::to_bits), expected.map(f64::to_bits), "{n}");
                // The state derivatives name their state by its 1-based index.
                let state = variables::STATES
                    .iter()
                    .find(|&&(_, der)| der == t.var)
                    .map(|&(state, _)| VARIABLES.iter().position(|v| v.var == state).unwrap() + 1);
                assert_eq!(r.derivative.map(|d| d as usize), state, "{n}");
            }
            (ScalarVariableElement::Boolean(b), BaseType::Boolean) => {
                // start_in_equilibrium starts false; the output `stuck` has no start.
                let expected = start.map(|s| s == "true");
                assert_eq!(b.start, expected, "{n}");
            }
            (ScalarVariableElement::Integer(i), BaseType::Integer) => {
                // The model choices start at their defaults; `sliding` has no start.
                let expected = start.map(|s| s.parse::<i32>().unwrap());
                assert_eq!(i.start, expected, "{n}");
            }
            (e, b) => panic!("{n}: importer sees {e:?}, table says {b:?}"),
        }
        assert_eq!(
            md.model_variable_by_name(n).map(|v| v.value_reference).ok(),
            Some(t.value_reference)
        );
    }

    // Units (the importer does not keep a Real's unit attribute, only the definitions).
    let units: Vec<&str> = md
        .unit_definitions
        .as_ref()
        .expect("UnitDefinitions")
        .units
        .iter()
        .map(|u| u.name.as_str())
        .collect();
    for u in [
        "kg", "m", "m/s", "m/s2", "N", "N/m", "N.s/m", "J", "1/m", "rad",
    ] {
        assert!(units.contains(&u), "unit {u} not among {units:?}");
    }
    let rad = md
        .unit_definitions
        .as_ref()
        .unwrap()
        .units
        .iter()
        .find(|u| u.name == "rad")
        .unwrap();
    assert_eq!(rad.display_unit.len(), 1);
    assert_eq!(rad.display_unit[0].name, "deg");

    // The model choices are Integers (importers such as libcosim ignore
    // Enumerations): no type definitions are needed.
    assert!(
        md.type_definitions
            .as_ref()
            .is_none_or(|t| t.types.is_empty())
    );
    let categories = md.log_categories.as_ref().expect("LogCategories");
    assert!(categories.categories.iter().any(|c| c.name == "logEvents"));

    // ModelStructure: every output, in Outputs and InitialUnknowns.
    let outputs: Vec<u32> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == variables::Causality::Output)
        .map(|(i, _)| i as u32 + 1)
        .collect();
    let ms = &md.model_structure;
    let indices = |l: &[fmi::fmi2::schema::Fmi2VariableDependency]| -> Vec<u32> {
        l.iter().map(|u| u.index).collect()
    };
    let derivatives: Vec<u32> = VARIABLES
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == variables::Causality::Local)
        .map(|(i, _)| i as u32 + 1)
        .collect();
    assert_eq!(
        derivatives.len(),
        5,
        "der(x), der(v), der(E_dissipated), der(x_base), der(v_base)"
    );
    assert_eq!(indices(&ms.outputs.unknowns), outputs);
    assert_eq!(indices(&ms.derivatives.unknowns), derivatives);
    let initial: Vec<u32> = outputs.iter().chain(&derivatives).copied().collect();
    assert_eq!(indices(&ms.initial_unknowns.unknowns), initial);
    let input = |name: &str| VARIABLES.iter().position(|v| v.name == name).unwrap() as u32 + 1;
    let inputs = [input("a_base"), input("F_ext")];
    let states: Vec<u32> = variables::STATES
        .iter()
        .map(|&(state, _)| VARIABLES.iter().position(|v| v.var == state).unwrap() as u32 + 1)
        .collect();
    // The knowns after initialization: the inputs and the continuous states.
    for u in &ms.outputs.unknowns {
        assert!(
            u.dependencies
                .iter()
                .all(|d| inputs.contains(d) || states.contains(d)),
            "{u:?}"
        );
    }
}

#[test]
fn default_experiment_through_the_importer_reproduces_the_paper() {
    let import = import();
    let de = import
        .model_description()
        .default_experiment
        .clone()
        .expect("DefaultExperiment");
    let (start, stop) = (de.start_time(), de.stop_time());
    let h = de.step_size().expect("stepSize");
    let steps = ((stop - start) / h).round() as usize;
    assert_eq!(steps, 2000);

    let name = "importer_default_experiment";
    let mut fmu = instantiate(&import, name);
    assert_eq!(Common::get_version(&fmu), "2.0");
    assert_eq!(fmu.get_types_platform(), "default");
    fmu.set_debug_logging(
        true,
        &["logStatusWarning", "logStatusError", "logStatusFatal"],
    )
    .unwrap_or_else(|e| panic!("set_debug_logging: {e:?}; log: {:?}", log_of(name)));
    initialize(&mut fmu, name, Some(de.tolerance()), start, stop);
    let x0 = real(&mut fmu, name, vr::X);
    let v0 = real(&mut fmu, name, vr::V);
    assert_eq!(x0, 0.0);
    assert!((v0 - 5.291634914655725).abs() < 1e-15);

    let (seen_min, seen_max) = run(&mut fmu, name, start, h, steps);
    let got = reals(
        &mut fmu,
        name,
        &[vr::X_MAX, vr::X_MIN, vr::E_DISSIPATED, vr::A_BODY_PEAK],
    );
    let (x_max, x_min, e_dissipated, a_peak) = (got[0], got[1], got[2], got[3]);

    // SPEC section 4, case 2: the paper's values, read off plots, to about 2 %.
    assert!(
        (x_max - 0.70).abs() <= 0.02 * 0.70,
        "x_max {x_max} vs the paper's 0.70"
    );
    assert!(
        (x_min + 0.11).abs() <= 0.02 * 0.11,
        "x_min {x_min} vs the paper's -0.11"
    );
    // The model's own values: the independent scipy solution of the same equations at
    // rtol 1e-12 (qzs/reference.py) gives x_max = 0.6999220977 m and
    // x_min = -0.1100337887 m; the FMU at its default tolerance 1e-8 agrees to 3.6e-10
    // and 4.1e-10 m. Bound 2e-9 m: 5x that, the FMU's self-convergence level.
    assert!((x_max - CASE2_X_MAX).abs() < 2e-9, "x_max {x_max}");
    assert!((x_min - CASE2_X_MIN).abs() < 2e-9, "x_min {x_min}");
    // The extremes are located between communication points, so they bound the samples,
    // and a 1 ms grid lands close to them (v = 0 there).
    assert!(
        seen_max <= x_max && x_max - seen_max < 1e-4,
        "{seen_max} / {x_max}"
    );
    assert!(
        seen_min >= x_min && seen_min - x_min < 1e-4,
        "{seen_min} / {x_min}"
    );
    // Most of the 2000 J impact is dissipated (paper: 88 % in the first oscillation).
    assert!(
        e_dissipated > 0.8 * 2000.0 && e_dissipated < 2000.0 + 142.85 * 9.82 * x_max,
        "E_dissipated {e_dissipated}"
    );
    assert!(a_peak.is_finite() && a_peak > 0.0);

    let mut stuck = [0];
    fmu.get_boolean(&[vr::STUCK], &mut stuck).unwrap();
    assert!(stuck[0] == 0 || stuck[0] == 1);
    let t_end = fmu.last_successful_time().expect("last_successful_time");
    assert!((t_end - stop).abs() < 1e-12, "last successful time {t_end}");
    Common::terminate(&mut fmu).expect("terminate");
    assert!(errors_of(name).is_empty(), "{:?}", log_of(name));
}

#[test]
fn fmu_state_serialized_through_the_importer_restarts_bit_for_bit() {
    let import = import();
    let name = "importer_fmu_state";
    let mut fmu = instantiate(&import, name);
    initialize(&mut fmu, name, Some(1e-8), 0.0, 2.0);
    let h = 1e-3;
    run(&mut fmu, name, 0.0, h, 1000);
    let saved = fmu.get_fmu_state().expect("get_fmu_state");
    let bytes = fmu
        .serialize_fmu_state(&saved)
        .expect("serialize_fmu_state");
    assert!(!bytes.is_empty());
    let outputs = [
        vr::X,
        vr::V,
        vr::X_MAX,
        vr::X_MIN,
        vr::E_DISSIPATED,
        vr::F_BASE,
    ];

    let t1 = 1000.0 * h;
    run(&mut fmu, name, t1, h, 1000);
    let first = reals(&mut fmu, name, &outputs);

    // From the serialized bytes ...
    let restored = fmu
        .deserialize_fmu_state(&bytes)
        .expect("deserialize_fmu_state");
    fmu.set_fmu_state(&restored).ok().expect("set_fmu_state");
    run(&mut fmu, name, t1, h, 1000);
    let again = reals(&mut fmu, name, &outputs);
    assert_eq!(
        first.map_bits(),
        again.map_bits(),
        "restart from serialized state"
    );

    // ... and from the state copy itself, with one big communication step: the results
    // do not depend on the communication grid beyond the tolerance.
    fmu.set_fmu_state(&saved).ok().expect("set_fmu_state");
    fmu.do_step(t1, 1.0, true).expect("do_step");
    let coarse = reals(&mut fmu, name, &outputs);
    for (i, (a, b)) in first.iter().zip(&coarse).enumerate() {
        assert!(
            (a - b).abs() <= 1e-6 * (1.0 + a.abs()),
            "output {}: {a} (1 ms steps) vs {b} (one 1 s step)",
            outputs[i]
        );
    }
    Common::terminate(&mut fmu).expect("terminate");
    assert!(errors_of(name).is_empty(), "{:?}", log_of(name));
}

#[test]
fn parameters_set_through_the_importer_give_the_constant_friction_case() {
    // SPEC section 4, case 1: friction_model = 1, x0 = 0, b0 = 2805.57: x_max = 0.703 m.
    let import = import();
    let name = "importer_case1";
    let mut fmu = instantiate(&import, name);
    fmu.set_integer(&[vr::FRICTION_MODEL], &[1])
        .expect("set friction_model");
    fmu.set_real(&[vr::X0, vr::B0], &[0.0, 2805.57])
        .expect("set x0, b0");
    initialize(&mut fmu, name, Some(1e-8), 0.0, 2.0);
    // (Values can be read once initialization has begun, FMI 2.0 section 4.2.4.)
    let mut model = [0];
    fmu.get_integer(&[vr::FRICTION_MODEL], &mut model)
        .expect("get friction_model");
    assert_eq!(model, [1]);
    run(&mut fmu, name, 0.0, 1e-3, 2000);
    let x_max = real(&mut fmu, name, vr::X_MAX);
    assert!(
        (x_max - 0.703).abs() <= 0.02 * 0.703,
        "x_max {x_max} vs the paper's 0.703"
    );
    // The hysteresis balance of eq. 8: (x_max - x_min)*b0 ~= 2000 J.
    let x_min = real(&mut fmu, name, vr::X_MIN);
    let balance = (x_max - x_min) * 2805.57;
    assert!(
        (balance - 2000.0).abs() <= 0.02 * 2000.0,
        "(x_max - x_min)*b0 = {balance} J"
    );

    // Reset brings back the defaults (variable friction): the paper's case 2 again.
    Common::reset(&mut fmu).expect("reset");
    initialize(&mut fmu, name, Some(1e-8), 0.0, 2.0);
    run(&mut fmu, name, 0.0, 1e-3, 2000);
    let x_max = real(&mut fmu, name, vr::X_MAX);
    assert!(
        (x_max - CASE2_X_MAX).abs() < 2e-9,
        "after reset: x_max {x_max}"
    );

    // An out-of-range model choice is refused with an error, not taken.
    Common::reset(&mut fmu).expect("reset");
    assert!(fmu.set_integer(&[vr::FRICTION_MODEL], &[7]).is_err());
    assert!(!errors_of(name).is_empty(), "the refusal is logged");
}

trait MapBits {
    fn map_bits(&self) -> Vec<u64>;
}

impl MapBits for Vec<f64> {
    fn map_bits(&self) -> Vec<u64> {
        self.iter().map(|v| v.to_bits()).collect()
    }
}
