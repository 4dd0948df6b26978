//! Bounded-time fuzzing of the FMI interface through the built library (tests/common):
//!
//! - `random_call_sequences`: random sequences of FMI calls with random arguments:
//!   value references known and unknown, NaN / infinite / huge / tiny values,
//!   random step sizes and communication points, lifecycle calls in random order,
//!   FMU states got, set, freed, serialized and deserialized;
//! - `random_and_mutated_serialized_states`: random bytes, and valid states
//!   mutated (with and without a recomputed checksum, so that the decoder's value
//!   checks are reached), into fmi2DeSerializeFMUstate; whatever is accepted is set
//!   into an instance and stepped.
//!
//! What must hold: no crash, no hang (every call runs under a watchdog), no status
//! other than OK/Warning/Discard/Error (fmi2Fatal would be a caught panic), every
//! status other than OK comes with a message, and no NaN or infinite Real is
//! returned with fmi2OK.
//!
//! `QZS_FUZZ_ITERATIONS` sets the number of call sequences (default 1000; the
//! deserialization test runs ten times as many cases), `QZS_FUZZ_SEED` the seed
//! (default fixed, so CI runs are reproducible), `QZS_FUZZ_TRACE=1` prints every
//! call (to find the one that crashes). Run with `--nocapture` for the tallies.

mod common;

use common::{DISCARD, ERROR, FATAL, FmuState, Instance, OK, WARNING, vr, within};
use fmi_sys::fmi2::*;
use qzs_isolator::fmi::variables;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

/// Bound on the CPU time of one call (see `common::within`): normal calls take
/// microseconds; a step that uses up its whole budget of 100 000 internal steps takes
/// 65 ms in a release build on the stiff spring of `fmi_robustness` and 570 ms on a
/// stiff damper (`c_v` = 1e10, a state's word set so here: every step then locates
/// its extremes, 16 evaluations instead of 12), 4.8 s in a debug build on a loaded
/// machine. Twice that: a hang runs for ever.
const CALL_LIMIT: Duration = Duration::from_secs(10);

/// xorshift64* (Vigna, "An experimental exploration of Marsaglia's xorshift
/// generators, scrambled", 2016): small, fast and good enough to pick test cases.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        // Never zero; splitmix-style scrambling of the seed.
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        Self((z ^ (z >> 31)) | 1)
    }

    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    /// A Real a fuzzer should try: special values, huge and tiny magnitudes,
    /// physically sensible ones, and random bit patterns.
    fn real(&mut self) -> f64 {
        match self.below(10) {
            0 => self.pick(&[
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                0.0,
                -0.0,
                f64::MAX,
                -f64::MAX,
                f64::MIN_POSITIVE,
                5e-324,
                1e300,
                -1e300,
                1e6 * 9.82,
                -1e6 * 9.82,
                std::f64::consts::PI,
            ]),
            1 => f64::from_bits(self.next()),
            2 | 3 => {
                let sign = if self.chance(0.5) { 1.0 } else { -1.0 };
                sign * 10f64.powf(self.unit() * 40.0 - 20.0)
            }
            4..=6 => self.unit() * 20.0 - 10.0,
            _ => self.unit() * 2.0,
        }
    }

    /// A value reference: mostly real ones, sometimes neighbours and strangers.
    fn vr(&mut self) -> u32 {
        match self.below(10) {
            0 => self.pick(&[24, 99, 104, 199, 202, 299, 325, 405, u32::MAX, 1 << 31]),
            1 => self.next() as u32,
            2 | 3 => self.pick(&[
                vr::SPRING_MODEL,
                vr::FRICTION_MODEL,
                vr::A_BASE,
                vr::F_EXT,
                vr::M_BASE,
                vr::STUCK,
            ]),
            4..=6 => self.pick(&vr::REAL_OUTPUTS),
            _ => self.pick(&vr::REAL_PARAMETERS),
        }
    }

    fn vrs(&mut self) -> Vec<u32> {
        let n = self.pick(&[0, 1, 1, 1, 2, 3, 5]);
        (0..n).map(|_| self.vr()).collect()
    }

    fn step_size(&mut self) -> f64 {
        match self.below(10) {
            0 => self.pick(&[0.0, -1e-3, f64::NAN, f64::INFINITY, -0.0, 5e-324, 1e300]),
            1 => 10f64.powf(self.unit() * 4.0 - 2.0), // 0.01 .. 100 s
            _ => 10f64.powf(self.unit() * 4.0 - 6.0), // 1 us .. 10 ms
        }
    }
}

/// Statuses seen and problems found.
#[derive(Default)]
struct Tally {
    calls: u64,
    /// Calls of the other interface's functions, each checked to be refused.
    refused_for_interface: u64,
    statuses: BTreeMap<&'static str, u64>,
    findings: Vec<String>,
    slowest: (Duration, String),
}

fn status_name(s: fmi2Status) -> &'static str {
    match s {
        OK => "OK",
        WARNING => "Warning",
        DISCARD => "Discard",
        ERROR => "Error",
        FATAL => "Fatal",
        _ => "invalid",
    }
}

/// One fuzzed instance and what the fuzzer knows about it.
struct Session<'a> {
    fmu: Instance,
    rng: &'a mut Rng,
    tally: &'a mut Tally,
    label: String,
    trace: bool,
    states: Vec<FmuState>,
    bytes: Vec<Vec<u8>>,
    /// Whether errors and warnings are still logged (the host may switch off the
    /// status categories with fmi2SetDebugLogging).
    errors_logged: bool,
    warnings_logged: bool,
    /// A call returned fmi2Error since the last recovery.
    errored: bool,
    /// The instance is a Model Exchange one.
    model_exchange: bool,
    /// While set, every call is of a function of this other interface: it must be
    /// refused (fmi2Error) with a message naming the interface it belongs to.
    other_interface: Option<&'static str>,
}

impl<'a> Session<'a> {
    /// A session on `fmu` that has made no call yet, with every status category logged.
    fn new(
        fmu: Instance,
        rng: &'a mut Rng,
        tally: &'a mut Tally,
        label: String,
        trace: bool,
    ) -> Self {
        Self {
            fmu,
            rng,
            tally,
            label,
            trace,
            states: Vec::new(),
            bytes: Vec::new(),
            errors_logged: true,
            warnings_logged: true,
            errored: false,
            model_exchange: false,
            other_interface: None,
        }
    }

    /// The same session for a Model Exchange instance.
    fn model_exchange(mut self) -> Self {
        self.model_exchange = true;
        self
    }
}

impl Session<'_> {
    /// Runs one FMI call under the watchdog and checks the rules every call obeys.
    fn call(&mut self, what: &str, f: impl FnOnce(&Instance) -> fmi2Status) -> fmi2Status {
        let what = format!("{}: {what}", self.label);
        if self.trace {
            eprintln!("{what}");
        }
        let mark = self.fmu.mark();
        let start = Instant::now();
        let status = within(CALL_LIMIT, &what, || f(&self.fmu));
        let took = start.elapsed();
        if took > self.tally.slowest.0 {
            self.tally.slowest = (took, what.clone());
        }
        self.tally.calls += 1;
        *self.tally.statuses.entry(status_name(status)).or_default() += 1;
        self.errored |= status == ERROR;
        let silent = self.fmu.messages_since(mark).is_empty();
        let must_log = match status {
            OK => false,
            WARNING | DISCARD => self.warnings_logged,
            _ => self.errors_logged,
        };
        if let Some(owner) = self.other_interface {
            self.tally.refused_for_interface += 1;
            let named = format!("the function belongs to {owner}");
            let said = self.fmu.logged_since(mark, &[&named]);
            if status != ERROR || (self.errors_logged && !said) {
                self.find(format!(
                    "{what}: a function of {owner} answered {} (refusal logged: {said})",
                    status_name(status)
                ));
            }
        }
        if !matches!(status, OK | WARNING | DISCARD | ERROR) {
            self.find(format!("{what}: status {status} ({})", status_name(status)));
        } else if must_log && silent {
            self.find(format!(
                "{what}: status {} without a message",
                status_name(status)
            ));
        }
        status
    }

    /// Runs `calls` as calls of functions of `owner`, an interface this instance is
    /// not, if it is not: each must be refused (see [`Session::call`]).
    fn of_interface(&mut self, owner: &'static str, calls: impl FnOnce(&mut Self)) {
        let model_exchange_function = owner == "Model Exchange";
        if self.model_exchange != model_exchange_function {
            self.other_interface = Some(owner);
        }
        calls(self);
        self.other_interface = None;
    }

    /// Records a problem, and prints it at once (a later hang or crash would hide it).
    fn find(&mut self, finding: String) {
        let log = self.fmu.messages();
        let tail = &log[log.len().saturating_sub(3)..];
        let finding = format!("{finding}; last messages: {tail:?}");
        eprintln!("FINDING: {finding}");
        self.tally.findings.push(finding);
    }

    /// What a host does after fmi2Error, most of the time: restore a saved state, or
    /// reset (and initialize again).
    fn recover(&mut self) {
        self.errored = false;
        if !self.states.is_empty() && self.rng.chance(0.5) {
            let i = self.rng.below(self.states.len());
            let state = FmuState(self.states[i].0);
            self.call(&format!("recover: set_state(#{i})"), |f| {
                f.set_state(&state)
            });
        } else {
            self.call("recover: reset", Instance::reset);
            if self.rng.chance(0.8) {
                self.initialize();
            }
        }
    }

    /// The usual start, with a few random calls in between.
    fn initialize(&mut self) {
        self.call("setup", |f| f.setup(Some(1e-8), 0.0, None));
        for _ in 0..self.rng.below(4) {
            self.random_call();
        }
        self.call("enter_init", Instance::enter_init);
        for _ in 0..self.rng.below(4) {
            self.random_call();
        }
        self.call("exit_init", Instance::exit_init);
    }

    /// A value for variable `r`: a plausible one (near the start value) or anything.
    fn value_for(&mut self, r: u32) -> f64 {
        let start = variables::lookup(r)
            .and_then(|v| variables::start_value(v.var))
            .and_then(|s| s.parse::<f64>().ok());
        match start {
            Some(start) if self.rng.chance(0.5) => {
                if r == vr::A_BASE {
                    self.rng.unit() * 200.0 - 100.0
                } else {
                    start * (0.5 + 1.5 * self.rng.unit())
                }
            }
            _ => self.rng.real(),
        }
    }

    /// One random FMI call.
    fn random_call(&mut self) {
        if self.errored && self.rng.chance(0.6) {
            return self.recover();
        }
        match self.rng.below(32) {
            24..=31 => self.model_exchange_call(),
            15..=18 if self.model_exchange => self.of_interface("Co-Simulation", |s| {
                let (current, h) = (s.rng.real(), s.rng.step_size());
                s.call(&format!("do_step({current:e}, {h:e})"), |f| {
                    f.do_step(current, h)
                });
            }),
            0 => {
                let tol = if self.rng.chance(0.7) {
                    10f64.powf(-3.0 - 9.0 * self.rng.unit())
                } else {
                    self.rng.real()
                };
                let start = if self.rng.chance(0.7) {
                    0.0
                } else {
                    self.rng.real()
                };
                let stop = self.rng.chance(0.3).then(|| start + self.rng.real().abs());
                let defined = self.rng.chance(0.8);
                self.call(
                    &format!("setup({defined}, {tol:e}, {start:e}, {stop:?})"),
                    |f| f.setup(defined.then_some(tol), start, stop),
                );
            }
            1 => {
                self.call("enter_init", Instance::enter_init);
            }
            2 | 3 => {
                self.call("exit_init", Instance::exit_init);
            }
            4 => {
                self.call("terminate", Instance::terminate);
            }
            5 => {
                self.call("reset", Instance::reset);
            }
            6 | 7 => {
                let vrs = self.rng.vrs();
                let values: Vec<f64> = vrs.iter().map(|&r| self.value_for(r)).collect();
                self.call(&format!("set_reals({vrs:?}, {values:?})"), |f| {
                    f.set_reals(&vrs, &values)
                });
            }
            8 => {
                let r = self.rng.vr();
                let value = match self.rng.below(3) {
                    0 => self.rng.next() as i32,
                    _ => self.rng.below(6) as i32 - 1,
                };
                self.call(&format!("set_integer({r}, {value})"), |f| {
                    f.set_integer(r, value)
                });
            }
            9 => {
                let r = self.rng.vr();
                let value = self.rng.chance(0.5);
                self.call(&format!("set_boolean({r}, {value})"), |f| {
                    f.set_boolean(r, value)
                });
            }
            10..=12 => self.get_reals(),
            13 => {
                let r = self.rng.vr();
                let mut value = 0;
                let status = self.call(&format!("get_integer({r})"), |f| {
                    let (s, v) = f.get_integer(r);
                    value = v;
                    s
                });
                // Enumerations 0..=3, `sliding` -1..=1.
                if status == OK && !(-1..=3).contains(&value) {
                    self.find(format!("get_integer({r}) = {value} with OK"));
                }
            }
            14 => {
                let r = self.rng.vr();
                self.call(&format!("get_boolean({r})"), |f| f.get_boolean(r).0);
            }
            15..=18 => self.do_step(),
            19 => self.fmu_state_call(),
            20 => self.fmu_state_call(),
            21 => {
                let kind = self.rng.pick(&[0, 1, 2, 3, 4, u32::MAX, 1000]);
                let which = self.rng.below(5);
                self.of_interface("Co-Simulation", |s| {
                    s.call(&format!("get_status[{which}]({kind})"), |f| {
                        status_call(f, which, kind)
                    });
                });
            }
            22 => {
                let on = self.rng.chance(0.5);
                let names = [
                    c"logEvents",
                    c"logCalls",
                    c"logStatusWarning",
                    c"logStatusError",
                    c"logStatusFatal",
                    c"logNothing",
                ];
                let n = self.rng.below(3);
                let chosen: Vec<&std::ffi::CStr> = (0..n).map(|_| self.rng.pick(&names)).collect();
                let ptrs: Vec<fmi2String> = chosen.iter().map(|c| c.as_ptr()).collect();
                // Categories switched off apply to this call's own message already.
                let before = (self.errors_logged, self.warnings_logged);
                for c in &chosen {
                    match c.to_bytes() {
                        b"logStatusError" => self.errors_logged &= on,
                        b"logStatusWarning" => self.warnings_logged &= on,
                        _ => {}
                    }
                }
                let status = self.call(&format!("set_debug_logging({on}, {chosen:?})"), |f| {
                    // SAFETY: `n` valid strings.
                    unsafe {
                        (f.api.set_debug_logging.unwrap())(f.c, i32::from(on), n, ptrs.as_ptr())
                    }
                });
                (self.errors_logged, self.warnings_logged) = before;
                if matches!(status, OK | WARNING) {
                    for c in &chosen {
                        match c.to_bytes() {
                            b"logStatusError" => self.errors_logged = on,
                            b"logStatusWarning" => self.warnings_logged = on,
                            _ => {}
                        }
                    }
                }
            }
            _ => {
                let which = self.rng.below(4);
                let call = |s: &mut Self| {
                    s.call(&format!("unsupported[{which}]"), |f| {
                        unsupported_call(f, which)
                    });
                };
                // The directional derivative is both interfaces'; the rest
                // Co-Simulation's.
                if which == 1 {
                    call(self);
                } else {
                    self.of_interface("Co-Simulation", call);
                }
            }
        }
    }

    /// One Model Exchange call, mostly a step of a forward-Euler importer; on a
    /// Co-Simulation instance every one of them must be refused.
    fn model_exchange_call(&mut self) {
        match self.rng.below(10) {
            // The directional derivative: both interfaces'.
            6 => self.model_exchange_call_of(6),
            which => self.of_interface("Model Exchange", |s| s.model_exchange_call_of(which)),
        }
    }

    /// [`Session::model_exchange_call`] number `which`.
    fn model_exchange_call_of(&mut self, which: usize) {
        const NX: usize = 5;
        const NZ: usize = qzs_isolator::model::indicators::EVENT_INDICATORS;
        // SAFETY (every raw call below): a live instance and arrays of the lengths
        // passed.
        match which {
            0 => {
                self.call("enter_event_mode", |f| unsafe {
                    (f.api.enter_event_mode.unwrap())(f.c)
                });
            }
            1 => self.new_discrete_states(),
            2 => {
                self.call("enter_continuous_time_mode", |f| unsafe {
                    (f.api.enter_continuous_time_mode.unwrap())(f.c)
                });
            }
            3 => {
                let t = self.rng.real();
                self.call(&format!("set_time({t:e})"), |f| unsafe {
                    (f.api.set_time.unwrap())(f.c, t)
                });
            }
            4 => {
                let n = self.rng.pick(&[NX, NX, NX, 0, 2, 3]);
                let x: Vec<f64> = (0..n)
                    .map(|_| match self.rng.below(4) {
                        0 => self.rng.real(),
                        _ => self.rng.unit() * 2.0 - 0.5,
                    })
                    .collect();
                self.call(&format!("set_continuous_states({x:?})"), |f| unsafe {
                    (f.api.set_continuous_states.unwrap())(f.c, x.as_ptr(), x.len())
                });
            }
            5 => {
                let n = self.rng.pick(&[NX, NX, 1, 3]);
                let mut out = vec![f64::NAN; n];
                let which = self.rng.below(3);
                let status = self.call(&format!("get_vector[{which}]({n})"), |f| unsafe {
                    match which {
                        0 => (f.api.get_derivatives.unwrap())(f.c, out.as_mut_ptr(), n),
                        1 => (f.api.get_continuous_states.unwrap())(f.c, out.as_mut_ptr(), n),
                        _ => (f.api.get_nominals_of_continuous_states.unwrap())(
                            f.c,
                            out.as_mut_ptr(),
                            n,
                        ),
                    }
                });
                if status == OK && out.iter().any(|v| !v.is_finite()) {
                    self.find(format!("get_vector[{which}] = {out:?} with OK"));
                }
            }
            6 => {
                let unknowns = self.rng.vrs();
                let knowns = self.rng.vrs();
                let seeds: Vec<f64> = knowns.iter().map(|_| self.rng.real()).collect();
                let mut out = vec![f64::NAN; unknowns.len()];
                let status = self.call(
                    &format!("directional({unknowns:?}, {knowns:?}, {seeds:?})"),
                    |f| unsafe {
                        (f.api.get_directional_derivative.unwrap())(
                            f.c,
                            unknowns.as_ptr(),
                            unknowns.len(),
                            knowns.as_ptr(),
                            knowns.len(),
                            seeds.as_ptr(),
                            out.as_mut_ptr(),
                        )
                    },
                );
                if status == OK && out.iter().any(|v| !v.is_finite()) {
                    self.find(format!("directional derivative {out:?} with OK"));
                }
            }
            _ => {
                // An Euler step as an importer takes it, with the event handling.
                let h = 10f64.powf(self.rng.unit() * 3.0 - 6.0);
                let mut x = [0.0; NX];
                let mut dx = [0.0; NX];
                let got = self.call("euler: get states", |f| unsafe {
                    (f.api.get_continuous_states.unwrap())(f.c, x.as_mut_ptr(), NX)
                });
                let got_d = self.call("euler: get derivatives", |f| unsafe {
                    (f.api.get_derivatives.unwrap())(f.c, dx.as_mut_ptr(), NX)
                });
                if got != OK || got_d != OK {
                    return;
                }
                let y: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + h * d).collect();
                self.call("euler: set states", |f| unsafe {
                    (f.api.set_continuous_states.unwrap())(f.c, y.as_ptr(), NX)
                });
                let mut enter = 0;
                let mut terminate = 0;
                self.call("euler: completed step", |f| unsafe {
                    (f.api.completed_integrator_step.unwrap())(f.c, 1, &mut enter, &mut terminate)
                });
                let mut z = [0.0; NZ];
                let status = self.call("euler: indicators", |f| unsafe {
                    (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), NZ)
                });
                if status == OK && z.iter().any(|&v| v <= 0.0) {
                    self.call("euler: enter_event_mode", |f| unsafe {
                        (f.api.enter_event_mode.unwrap())(f.c)
                    });
                    self.new_discrete_states();
                    self.call("euler: enter_continuous_time_mode", |f| unsafe {
                        (f.api.enter_continuous_time_mode.unwrap())(f.c)
                    });
                }
            }
        }
    }

    /// fmi2NewDiscreteStates and its oracle: one call settles every switch, and
    /// afterwards every event indicator is strictly positive (no event cascade).
    fn new_discrete_states(&mut self) {
        let mut info = None;
        let status = self.call("new_discrete_states", |f| {
            let (s, i) = f.new_discrete_states();
            info = Some(i);
            s
        });
        let info = info.expect("called");
        if status != OK {
            return;
        }
        if info.newDiscreteStatesNeeded != 0 || info.terminateSimulation != 0 {
            self.find("new_discrete_states asks for another iteration".into());
        }
        let mut z = [0.0; qzs_isolator::model::indicators::EVENT_INDICATORS];
        // SAFETY: as above.
        let status = self.call("indicators after the update", |f| unsafe {
            (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), z.len())
        });
        if status == OK && z.iter().any(|&v| v <= 0.0) {
            self.find(format!(
                "an indicator is not positive after the update: {z:?}"
            ));
        }
    }

    /// The usual Model Exchange start: initialization, the first event update, and
    /// continuous-time mode.
    fn initialize_model_exchange(&mut self) {
        self.initialize();
        self.new_discrete_states();
        // SAFETY: a live instance.
        self.call("enter_continuous_time_mode", |f| unsafe {
            (f.api.enter_continuous_time_mode.unwrap())(f.c)
        });
    }

    fn get_reals(&mut self) {
        let vrs = self.rng.vrs();
        let mut values = Vec::new();
        let status = self.call(&format!("get_reals({vrs:?})"), |f| {
            let (s, v) = f.get_reals(&vrs);
            values = v;
            s
        });
        if status == OK && values.iter().any(|v| !v.is_finite()) {
            self.find(format!("get_reals({vrs:?}) = {values:?} with OK"));
        }
    }

    /// A step of random size, mostly from the FMU's time.
    fn do_step(&mut self) {
        let (s, now) = self.fmu.last_successful_time();
        let current = if s == OK && self.rng.chance(0.9) {
            now
        } else {
            self.rng.real()
        };
        let h = self.rng.step_size();
        self.step(current, h);
    }

    /// A step of `h` from the FMU's time (0 if it cannot tell).
    fn step_from_now(&mut self, h: f64) {
        let (s, now) = self.fmu.last_successful_time();
        self.step(if s == OK { now } else { 0.0 }, h);
    }

    /// fmi2DoStep, then the checks of its result.
    fn step(&mut self, current: f64, h: f64) {
        // The FMU's own time: a step runs from there (the master's time may differ
        // within the slack), so it ends at exactly `now + h`.
        let (s_before, now) = self.fmu.last_successful_time();
        let status = self.call(&format!("do_step({current:e}, {h:e})"), |f| {
            f.do_step(current, h)
        });
        if status == OK {
            let (s, after) = self.fmu.last_successful_time();
            if s == OK && s_before == OK && after != now + h {
                self.find(format!(
                    "do_step({current}, {h}) from t = {now} OK but last successful time {after}"
                ));
            }
            self.get_reals();
        }
    }

    fn fmu_state_call(&mut self) {
        match self.rng.below(7) {
            0 | 1 => {
                if self.rng.chance(0.7) || self.states.is_empty() {
                    let mut state = FmuState(std::ptr::null_mut());
                    let status = self.call("get_state(new)", |f| f.get_state_into(&mut state));
                    if status == OK {
                        if state.0.is_null() {
                            self.find("get_state OK but NULL".into());
                        }
                        self.states.push(state);
                    }
                } else {
                    let i = self.rng.below(self.states.len());
                    let mut state =
                        std::mem::replace(&mut self.states[i], FmuState(std::ptr::null_mut()));
                    self.call(&format!("get_state(into #{i})"), |f| {
                        f.get_state_into(&mut state)
                    });
                    self.states[i] = state;
                }
            }
            2 if !self.states.is_empty() => {
                let i = self.rng.below(self.states.len());
                let state = FmuState(self.states[i].0);
                self.call(&format!("set_state(#{i})"), |f| f.set_state(&state));
            }
            3 if !self.states.is_empty() => {
                let i = self.rng.below(self.states.len());
                let mut state = self.states.swap_remove(i);
                let status = self.call(&format!("free_state(#{i})"), |f| f.free_state(&mut state));
                if status == OK {
                    if !state.0.is_null() {
                        self.find("free_state OK but the slot was not cleared".into());
                    }
                } else {
                    self.states.push(state); // kept, freed at the end
                }
            }
            4 if !self.states.is_empty() => {
                let i = self.rng.below(self.states.len());
                let state = FmuState(self.states[i].0);
                let mut bytes = Vec::new();
                let status = self.call(&format!("serialize(#{i})"), |f| {
                    let (s, b) = f.serialize(&state);
                    bytes = b;
                    s
                });
                if status == OK {
                    self.bytes.push(bytes);
                }
            }
            _ => {
                let bytes = match self.bytes.last() {
                    Some(valid) if self.rng.chance(0.6) => {
                        let mut b = valid.clone();
                        mutate(self.rng, &mut b);
                        b
                    }
                    _ => random_bytes(self.rng),
                };
                let mut state = FmuState(std::ptr::null_mut());
                let status = self.call(&format!("deserialize({} bytes)", bytes.len()), |f| {
                    let (s, st) = f.deserialize(&bytes);
                    state = st;
                    s
                });
                match (status, state.0.is_null()) {
                    (OK, false) => self.states.push(state),
                    (OK, true) => self.find("deserialize OK but NULL".into()),
                    (_, false) => {
                        self.find("deserialize refused but made a state".into());
                        self.states.push(state);
                    }
                    _ => {}
                }
            }
        }
    }

    fn finish(mut self) {
        for mut state in std::mem::take(&mut self.states) {
            // Freeing is allowed in every state this FMU can be in but `fatal`.
            self.call("free_state(end)", |f| f.free_state(&mut state));
        }
        let name = self.fmu.name.clone();
        drop(self.fmu);
        common::forget_messages(&name);
    }
}

/// One of the fmi2Get<Type>Status functions, with a valid value pointer.
fn status_call(f: &Instance, which: usize, kind: fmi2StatusKind) -> fmi2Status {
    // SAFETY: a live instance and room for one value of the function's type.
    unsafe {
        match which {
            0 => {
                let mut v = 0;
                (f.api.get_status.unwrap())(f.c, kind, &mut v)
            }
            1 => {
                let mut v = 0.0;
                (f.api.get_real_status.unwrap())(f.c, kind, &mut v)
            }
            2 => {
                let mut v = 0;
                (f.api.get_integer_status.unwrap())(f.c, kind, &mut v)
            }
            3 => {
                let mut v = 0;
                (f.api.get_boolean_status.unwrap())(f.c, kind, &mut v)
            }
            _ => {
                let mut v: fmi2String = std::ptr::null();
                (f.api.get_string_status.unwrap())(f.c, kind, &mut v)
            }
        }
    }
}

/// fmi2CancelStep (which needs a pending step, never there), a directional
/// derivative, and the interpolation calls with valid arguments.
fn unsupported_call(f: &Instance, which: usize) -> fmi2Status {
    let refs = [vr::X, vr::A_BASE];
    let order = [1, 2];
    let mut out = [0.0; 2];
    // SAFETY: arrays of two elements where the counts say two.
    unsafe {
        match which {
            0 => f.cancel_step(),
            1 => (f.api.get_directional_derivative.unwrap())(
                f.c,
                refs.as_ptr(),
                1,
                refs[1..].as_ptr(),
                1,
                [1.0].as_ptr(),
                out.as_mut_ptr(),
            ),
            2 => (f.api.get_real_output_derivatives.unwrap())(
                f.c,
                refs.as_ptr(),
                1,
                order.as_ptr(),
                out.as_mut_ptr(),
            ),
            _ => (f.api.set_real_input_derivatives.unwrap())(
                f.c,
                [vr::A_BASE, vr::F_EXT].as_ptr(),
                2,
                order.as_ptr(),
                [30.0, -1e4].as_ptr(),
            ),
        }
    }
}

/// Offsets in the serialized format (src/fmi/fmu_state.rs): magic, version, payload
/// length, FNV-1a checksum of the payload, then the payload.
const HEADER: usize = 24;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Makes the header of `b` agree with its payload (length and checksum), so that
/// the decoder's checks of the values themselves are what gets tested.
fn fix_header(b: &mut [u8]) {
    if b.len() >= HEADER {
        let len = (b.len() - HEADER) as u32;
        b[12..16].copy_from_slice(&len.to_le_bytes());
        let sum = fnv1a(&b[HEADER..]);
        b[16..24].copy_from_slice(&sum.to_le_bytes());
    }
}

fn random_bytes(rng: &mut Rng) -> Vec<u8> {
    let n = rng.pick(&[0, 1, 8, 23, 24, 25, 100, 400, 700]);
    let mut b: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
    if rng.chance(0.5) && b.len() >= 12 {
        b[..8].copy_from_slice(b"QZSISOST");
        b[8..12].copy_from_slice(&2u32.to_le_bytes());
        fix_header(&mut b);
    }
    b
}

/// A random change to a valid serialized state; the header is fixed afterwards more
/// often than not.
fn mutate(rng: &mut Rng, b: &mut Vec<u8>) {
    let words = b.len().saturating_sub(HEADER) / 8;
    match rng.below(6) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len().max(1));
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
        }
        1 | 2 if words > 0 => {
            // A payload word replaced by a value a decoder must think about.
            let w = HEADER + 8 * rng.below(words);
            let value: u64 = match rng.below(4) {
                0 => rng.real().to_bits(),
                1 => rng.pick(&[0, 1, 2, 3, 4, 8, 9, u64::MAX, 1 << 63]),
                2 => rng.next(),
                _ => (-rng.real().abs()).to_bits(),
            };
            b[w..w + 8].copy_from_slice(&value.to_le_bytes());
        }
        3 if words > 0 => {
            // Two payload words swapped.
            let (i, j) = (rng.below(words), rng.below(words));
            for k in 0..8 {
                b.swap(HEADER + 8 * i + k, HEADER + 8 * j + k);
            }
        }
        4 => {
            let n = rng.below(b.len() + 1);
            b.truncate(n);
        }
        _ => {
            let extra = rng.pick(&[1, 7, 8, 16, 64]);
            b.extend((0..extra).map(|_| rng.next() as u8));
        }
    }
    if rng.chance(0.75) {
        fix_header(b);
    }
}

fn iterations() -> usize {
    std::env::var("QZS_FUZZ_ITERATIONS").ok().map_or(1000, |s| {
        s.parse().expect("QZS_FUZZ_ITERATIONS must be a number")
    })
}

fn seed() -> u64 {
    std::env::var("QZS_FUZZ_SEED")
        .ok()
        .map_or(0x5153_4953_4f4c_4154, |s| {
            s.parse().expect("QZS_FUZZ_SEED must be a number")
        })
}

fn trace() -> bool {
    std::env::var("QZS_FUZZ_TRACE").is_ok_and(|v| v == "1")
}

fn report(test: &str, iterations: usize, tally: &Tally, started: Instant) {
    let mut text = String::new();
    let _ = write!(
        text,
        "{test}: {iterations} iterations, {} calls ({} of the other interface, refused) in {:.1?} (seed {}), statuses {:?}, slowest call {:.1?} ({}), {} findings",
        tally.calls,
        tally.refused_for_interface,
        started.elapsed(),
        seed(),
        tally.statuses,
        tally.slowest.0,
        tally.slowest.1,
        tally.findings.len()
    );
    println!("{text}");
    assert!(
        tally.findings.is_empty(),
        "{text}:\n{}",
        tally
            .findings
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn random_call_sequences() {
    let started = Instant::now();
    let n = iterations();
    let mut tally = Tally::default();
    let trace = trace();
    for i in 0..n {
        let mut rng = Rng::new(seed() ^ (i as u64).wrapping_mul(0x9e37_79b9));
        let label = format!("sequence {i}");
        let fmu = Instance::try_new(&format!("fuzz_{i}"), rng.chance(0.3)).expect("instantiate");
        let calls = 20 + rng.below(80);
        let mut session = Session::new(fmu, &mut rng, &mut tally, label, trace);
        // Most sequences start the usual way, so that stepping gets explored.
        if session.rng.chance(0.7) {
            session.initialize();
        }
        for _ in 0..calls {
            session.random_call();
        }
        session.finish();
    }
    assert!(
        tally.refused_for_interface > 0,
        "no Model Exchange call was made"
    );
    report("random_call_sequences", n, &tally, started);
}

#[test]
fn random_model_exchange_call_sequences() {
    let started = Instant::now();
    let n = iterations() / 2;
    let mut tally = Tally::default();
    let trace = trace();
    for i in 0..n {
        let mut rng = Rng::new(seed() ^ 0x4d45 ^ (i as u64).wrapping_mul(0x9e37_79b9));
        let label = format!("ME sequence {i}");
        let fmu = Instance::model_exchange(&format!("fuzz_me_{i}"), rng.chance(0.3))
            .expect("instantiate");
        let calls = 20 + rng.below(120);
        let mut session = Session::new(fmu, &mut rng, &mut tally, label, trace).model_exchange();
        if session.rng.chance(0.8) {
            session.initialize_model_exchange();
        }
        for _ in 0..calls {
            // Mostly the importer's own calls, so that integration gets explored.
            if session.rng.chance(0.6) {
                session.model_exchange_call();
            } else {
                session.random_call();
            }
        }
        session.finish();
    }
    assert!(
        tally.refused_for_interface > 0,
        "no Co-Simulation call was made"
    );
    report("random_model_exchange_call_sequences", n, &tally, started);
}

/// Valid serialized states from several points of several runs.
fn valid_states() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (i, (spring, friction)) in [(1, 2), (2, 1), (3, 0), (1, 1)].into_iter().enumerate() {
        let fmu = Instance::quiet(&format!("fuzz_source_{i}"));
        assert_eq!(fmu.set_integer(vr::SPRING_MODEL, spring), OK);
        assert_eq!(fmu.set_integer(vr::FRICTION_MODEL, friction), OK);
        let mut grab = |fmu: &Instance| {
            let (s, mut state) = fmu.get_state();
            assert_eq!(s, OK);
            let (s, bytes) = fmu.serialize(&state);
            assert_eq!(s, OK);
            assert_eq!(fmu.free_state(&mut state), OK);
            out.push(bytes);
        };
        grab(&fmu); // instantiated, no simulation yet
        fmu.initialize();
        grab(&fmu);
        for k in 0..4 {
            assert_eq!(fmu.set_real(vr::A_BASE, 5.0 * f64::from(k)), OK);
            assert_eq!(fmu.run(f64::from(k) * 0.2, 1e-3, 200).0, OK);
            grab(&fmu);
        }
        assert_eq!(fmu.terminate(), OK);
        grab(&fmu);
    }
    out
}

#[test]
fn random_and_mutated_serialized_states() {
    let started = Instant::now();
    let n = 10 * iterations();
    let valid = valid_states();
    let mut tally = Tally::default();
    let mut accepted = 0;
    let trace = trace();
    let mut rng = Rng::new(seed() ^ 0xdead_beef);
    for i in 0..n {
        // A new instance per case: a case that broke one must not spoil the next.
        let fmu = Instance::quiet(&format!("fuzz_deserialize_{i}"));
        fmu.initialize();
        let mut session = Session::new(fmu, &mut rng, &mut tally, format!("case {i}"), trace);
        let bytes = if session.rng.chance(0.2) {
            random_bytes(session.rng)
        } else {
            let mut b = valid[session.rng.below(valid.len())].clone();
            for _ in 0..1 + session.rng.below(3) {
                mutate(session.rng, &mut b);
            }
            b
        };
        let mut state = FmuState(std::ptr::null_mut());
        let status = session.call(&format!("deserialize({} bytes)", bytes.len()), |f| {
            let (s, st) = f.deserialize(&bytes);
            state = st;
            s
        });
        if status == OK {
            accepted += 1;
            session.states.push(state);
            // Whatever was accepted must behave: set it, read, step, read.
            let state = FmuState(session.states[0].0);
            if session.call("set_state", |f| f.set_state(&state)) == OK {
                session.get_reals();
                for _ in 0..3 {
                    session.do_step();
                }
                for r in vr::REAL_OUTPUTS {
                    let (s, v) = session.fmu.get_real(r);
                    if s == OK && !v.is_finite() {
                        session.find(format!("output {r} = {v} with OK after a decoded state"));
                    }
                }
            }
        } else if !state.0.is_null() {
            session.find("refused but made a state".into());
        }
        session.finish();
    }
    println!("random_and_mutated_serialized_states: {accepted} of {n} cases accepted");
    report("random_and_mutated_serialized_states", n, &tally, started);
}

/// Values every word of a state is set to in turn: as integers, counts, booleans and
/// codes, and as f64 bit patterns.
fn special_words() -> Vec<u64> {
    let mut words = vec![0, 1, 2, 3, 7, 9, 1 << 32, u64::MAX - 1, u64::MAX, 1 << 63];
    for x in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -1.0,
        -0.0,
        5e-324,
        1e-300,
        0.5,
        1e10,
        1e300,
        f64::MAX,
        -f64::MAX,
    ] {
        words.push(x.to_bits());
    }
    words
}

#[test]
fn every_word_of_a_state_set_to_special_values() {
    let started = Instant::now();
    let valid = valid_states();
    // A few states suffice (the layout is the same, the values differ): just
    // initialized, running with tanh and variable friction, running with the
    // geometric model and constant friction.
    let chosen: Vec<&Vec<u8>> = [1, 3, 9].iter().map(|&i| &valid[i]).collect();
    let mut tally = Tally::default();
    let mut rng = Rng::new(seed());
    let trace = trace();
    let mut cases = 0;
    let mut accepted = 0;
    for (k, original) in chosen.into_iter().enumerate() {
        let words = (original.len() - HEADER) / 8;
        // Each word set to each special value, on one instance per (state, word).
        for w in 0..words {
            let fmu = Instance::quiet(&format!("fuzz_word_{k}_{w}"));
            fmu.initialize();
            let mut session = Session::new(
                fmu,
                &mut rng,
                &mut tally,
                format!("state {k} word {w}"),
                trace,
            );
            for value in special_words() {
                cases += 1;
                let mut bytes = original.clone();
                let at = HEADER + 8 * w;
                bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
                fix_header(&mut bytes);
                let mut state = FmuState(std::ptr::null_mut());
                let status = session.call(&format!("deserialize(word {w} = {value:#x})"), |f| {
                    let (s, st) = f.deserialize(&bytes);
                    state = st;
                    s
                });
                if status != OK {
                    continue;
                }
                accepted += 1;
                let label = session.label.clone();
                session.label = format!("{label} = {value:#x}");
                if session.call("set_state", |f| f.set_state(&state)) == OK {
                    session.get_reals();
                    for h in [1e-3, 0.05, 0.5] {
                        session.step_from_now(h);
                    }
                }
                session.call("free_state", |f| f.free_state(&mut state));
                session.label = label;
                // Start the next value from a known state.
                if session.call("reset", Instance::reset) != OK {
                    break; // fatal: already a finding
                }
                session.fmu.initialize();
            }
            session.finish();
        }
    }
    println!("every_word_of_a_state_set_to_special_values: {accepted} of {cases} accepted");
    report(
        "every_word_of_a_state_set_to_special_values",
        cases,
        &tally,
        started,
    );
}

/// What a run from a state shows: the status of each step and every Real output after
/// it, and `stuck` and `sliding`.
#[derive(Debug, Clone, PartialEq)]
struct Behaviour {
    steps: Vec<(fmi2Status, Vec<u64>, (bool, i32))>,
    /// Refused when set, or a step discarded with its reason.
    refused: bool,
}

/// Communication steps taken from a state: a short one, then one that crosses events.
const FORGERY_STEPS: [f64; 2] = [1e-3, 0.05];

/// Sets `state` into `fmu` and steps it from its own time; `Err` names an invariant
/// the FMU broke: a step that does not return OK, an output that is not finite, `x`
/// outside `[x_min, x_max]`, a friction mode that disagrees with the sign of `v`, or a
/// record of a time after the present one.
fn run_from(fmu: &Instance, state: &FmuState) -> Result<Behaviour, String> {
    let status = fmu.set_state(state);
    if status == ERROR && fmu.logged(&["fmi2SetFMUstate"]) && fmu.messages().len() > 1 {
        // Refused when set, with a message (a state of an instance with other
        // instantiation options): as good as refused when read.
        return Ok(Behaviour {
            steps: Vec::new(),
            refused: true,
        });
    }
    if status != OK {
        return Err(format!(
            "set_state returned {status} for an accepted state: {:?}",
            fmu.messages().last()
        ));
    }
    let mut steps = Vec::new();
    let check = |fmu: &Instance, when: &str| -> Result<(Vec<u64>, (bool, i32)), String> {
        let (s, values) = fmu.get_reals(&vr::REAL_OUTPUTS);
        if s != OK {
            return Err(format!("{when}: reading the outputs returned {s}"));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "{when}: output {} = {}",
                vr::REAL_OUTPUTS[i],
                values[i]
            ));
        }
        let at = |r: u32| values[vr::REAL_OUTPUTS.iter().position(|&o| o == r).unwrap()];
        let (x, v) = (at(vr::X), at(vr::V));
        let (s1, stuck) = fmu.get_boolean(vr::STUCK);
        let (s2, sliding) = fmu.get_integer(vr::SLIDING);
        if s1 != OK || s2 != OK {
            return Err(format!("{when}: reading stuck/sliding failed"));
        }
        // The running extremes include every point output (SPEC: x_max, x_min).
        if !(at(vr::X_MIN) <= x && x <= at(vr::X_MAX)) {
            return Err(format!(
                "{when}: x = {x} outside [x_min, x_max] = [{}, {}]",
                at(vr::X_MIN),
                at(vr::X_MAX)
            ));
        }
        // The friction mode agrees with v: held by static friction means at rest (the
        // Stuck mode integrates v' = 0), sliding down means v >= 0 (v = 0 at a
        // breakaway), sliding up v <= 0 (SPEC: `sliding`, `stuck`).
        let agrees = match sliding {
            0 => stuck && v == 0.0,
            1 => !stuck && v >= 0.0,
            -1 => !stuck && v <= 0.0,
            _ => false,
        };
        if !agrees {
            return Err(format!(
                "{when}: sliding = {sliding}, stuck = {stuck}, v = {v}"
            ));
        }
        let (ts, now) = fmu.last_successful_time();
        for r in [vr::T_LEFT_VALID_RANGE, vr::T_LAST_STICK] {
            // -1: no such time yet (SPEC); otherwise not after the present time.
            if ts == OK && at(r) != -1.0 && at(r) > now {
                return Err(format!("{when}: output {r} = {} after t = {now}", at(r)));
            }
        }
        Ok((
            values.iter().map(|v| v.to_bits()).collect(),
            (stuck, sliding),
        ))
    };
    check(fmu, "after set_state")?;
    for h in FORGERY_STEPS {
        let (s, now) = fmu.last_successful_time();
        // Not allowed in the forged calling-sequence state (initialization mode):
        // refused by the gate, as in that state.
        if s == ERROR && fmu.logged(&["fmi2GetRealStatus", "illegal call"]) {
            break;
        }
        if s != OK {
            return Err(format!("last successful time unreadable: returned {s}"));
        }
        let status = fmu.do_step(now, h);
        // A calling-sequence state in which fmi2DoStep is not allowed (terminated,
        // stepFailed) is a state an instance can be in: refused by the gate, the
        // forgery behaves as that state does.
        if status == ERROR && fmu.logged(&["fmi2DoStep", "illegal call"]) {
            break;
        }
        // A step the integrator cannot take from the state's inputs (an input
        // derivative of 1e25 m/s^4, which fmi2SetRealInputDerivatives accepts as well:
        // any finite value is one) ends in fmi2Discard with the reason, at the last
        // good point: loud, and the invariants still hold there.
        if status == DISCARD && fmu.logged(&["fmi2DoStep", "cannot meet the tolerance"]) {
            check(fmu, "after a discarded step")?;
            return Ok(Behaviour {
                steps,
                refused: true,
            });
        }
        if status != OK {
            return Err(format!(
                "do_step({now}, {h}) returned {status}: {:?}",
                fmu.messages().last()
            ));
        }
        let (values, flags) = check(fmu, &format!("after do_step({now}, {h})"))?;
        steps.push((status, values, flags));
    }
    Ok(Behaviour {
        steps,
        refused: false,
    })
}

/// Forged states: 1 to 3 payload words of a running state replaced, and the checksum
/// recomputed as `fnv1a` does (the header then matches, so only the decoder's checks of
/// the values stand between the forgery and the next step). A forgery the decoder
/// accepts must either behave exactly as the state it was made from, or be
/// consistent: its next steps return OK with finite outputs and the invariants of
/// [`run_from`] hold. The share accepted is printed (`--nocapture`).
#[test]
fn forged_states_are_refused_or_consistent() {
    let started = Instant::now();
    let n = 11 * iterations();
    // The running states (stepComplete, a simulation inside): every run's second to
    // sixth (see `valid_states`).
    let valid: Vec<Vec<u8>> = valid_states()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| (1..=5).contains(&(i % 7)))
        .map(|(_, s)| s)
        .collect();
    let reference = Instance::new("forgery_reference");
    let originals: Vec<Behaviour> = valid
        .iter()
        .map(|bytes| {
            let (s, mut state) = reference.deserialize(bytes);
            assert_eq!(
                s,
                OK,
                "a true state is refused: {:?}",
                reference.messages().last()
            );
            let b = run_from(&reference, &state).expect("a true state behaves");
            assert_eq!(reference.free_state(&mut state), OK);
            b
        })
        .collect();
    let mut rng = Rng::new(seed() ^ 0xf0e9);
    let (mut accepted, mut same, mut refused_later) = (0usize, 0usize, 0usize);
    let mut findings = Vec::new();
    for i in 0..n {
        let k = rng.below(valid.len());
        let mut bytes = valid[k].clone();
        let words = (bytes.len() - HEADER) / 8;
        let mut changed = Vec::new();
        for _ in 0..1 + rng.below(3) {
            let w = rng.below(words);
            let at = HEADER + 8 * w;
            let old = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
            let value: u64 = match rng.below(6) {
                0 => rng.real().to_bits(),
                1 => rng.pick(&[0, 1, 2, 3, 4, 8, 9, u64::MAX, 1 << 63]),
                2 => rng.next(),
                3 => (-rng.real().abs()).to_bits(),
                // A nearby value: a plausible number in the wrong place.
                4 => (f64::from_bits(old) * (1.0 + 0.1 * (rng.unit() - 0.5))).to_bits(),
                _ => (-f64::from_bits(old)).to_bits(),
            };
            bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
            changed.push(format!(
                "word {w}: {:e} -> {:e}",
                f64::from_bits(old),
                f64::from_bits(value)
            ));
        }
        fix_header(&mut bytes);
        let fmu = Instance::new(&format!("forgery_{i}"));
        let (status, mut state) = fmu.deserialize(&bytes);
        if status != OK {
            continue;
        }
        accepted += 1;
        match within(CALL_LIMIT * 4, "forged state run", || {
            run_from(&fmu, &state)
        }) {
            Ok(b) if b == originals[k] => same += 1,
            Ok(b) if b.refused => refused_later += 1,
            Ok(_) => {}
            Err(e) => findings.push(format!("case {i} (state {k}, {}): {e}", changed.join(", "))),
        }
        fmu.free_state(&mut state);
    }
    println!(
        "forged_states_are_refused_or_consistent: {accepted} of {n} forgeries accepted \
         ({:.1} %), {same} of them behave as the original, {refused_later} refused when \
         set or stepped (with a message), {} inconsistent, in {:.1?}",
        100.0 * accepted as f64 / n as f64,
        findings.len(),
        started.elapsed()
    );
    assert!(
        findings.is_empty(),
        "{} accepted forgeries are inconsistent:\n{}",
        findings.len(),
        findings
            .iter()
            .take(80)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}
