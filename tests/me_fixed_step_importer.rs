//! Model Exchange under a fixed-step importer, through the built library's raw C API:
//! classic RK4 with the event handling of Simulink's ode4 with zero-crossing
//! detection off, OMSimulator's and fmusim's fixed-step loops. The importer steps,
//! accepts the step (fmi2CompletedIntegratorStep), reads the outputs, and where an
//! event indicator changed sign over the step, handles the event at the end of that
//! step (the body is then past its turning point) and reads the outputs again.
//!
//! Whatever the importer's event handling, the running extremes must never decrease
//! and must bound every value that was output.

mod common;

use common::{Instance, OK, vr};

const NX: usize = 5;
const NZ: usize = qzs_isolator::model::indicators::EVENT_INDICATORS;

// SAFETY (all): a live instance; the arrays have the lengths passed.
fn set_time(f: &Instance, t: f64) {
    assert_eq!(unsafe { (f.api.set_time.unwrap())(f.c, t) }, OK);
}
fn set_states(f: &Instance, x: &[f64; NX]) {
    let s = unsafe { (f.api.set_continuous_states.unwrap())(f.c, x.as_ptr(), NX) };
    assert_eq!(s, OK, "{:?}", f.messages());
}
fn states(f: &Instance) -> [f64; NX] {
    let mut x = [f64::NAN; NX];
    let s = unsafe { (f.api.get_continuous_states.unwrap())(f.c, x.as_mut_ptr(), NX) };
    assert_eq!(s, OK);
    x
}
fn derivatives(f: &Instance) -> [f64; NX] {
    let mut dx = [f64::NAN; NX];
    let s = unsafe { (f.api.get_derivatives.unwrap())(f.c, dx.as_mut_ptr(), NX) };
    assert_eq!(s, OK, "{:?}", f.messages());
    dx
}
fn indicators(f: &Instance) -> [f64; NZ] {
    let mut z = [f64::NAN; NZ];
    let s = unsafe { (f.api.get_event_indicators.unwrap())(f.c, z.as_mut_ptr(), NZ) };
    assert_eq!(s, OK);
    z
}
fn completed_integrator_step(f: &Instance) {
    let (mut enter, mut terminate) = (9, 9);
    let s =
        unsafe { (f.api.completed_integrator_step.unwrap())(f.c, 1, &mut enter, &mut terminate) };
    assert_eq!((s, enter, terminate), (OK, 0, 0));
}
fn handle_event(f: &Instance) {
    assert_eq!(unsafe { (f.api.enter_event_mode.unwrap())(f.c) }, OK);
    loop {
        let (s, info) = f.new_discrete_states();
        assert_eq!(s, OK, "{:?}", f.messages());
        if info.newDiscreteStatesNeeded == 0 {
            break;
        }
    }
    assert_eq!(
        unsafe { (f.api.enter_continuous_time_mode.unwrap())(f.c) },
        OK
    );
}

/// `y + h k`.
fn axpy(y: &[f64; NX], h: f64, k: &[f64; NX]) -> [f64; NX] {
    std::array::from_fn(|i| y[i] + h * k[i])
}

/// The outputs the importer records at each output point.
const OUTPUTS: [u32; 10] = [
    vr::X,
    vr::X_MAX,
    vr::X_MIN,
    vr::STROKE_MARGIN,
    vr::A_BODY,
    vr::A_BODY_MAX,
    vr::A_BODY_MIN,
    vr::F_BASE,
    vr::F_BASE_MAX,
    vr::F_BASE_MIN,
];

/// What the outputs so far say, checked at each output point.
struct Record {
    /// The previous output of each running extreme.
    last: Option<[f64; OUTPUTS.len()]>,
    /// The extremes of every `x`, `a_body` and `F_base` output so far.
    x: (f64, f64),
    a_body: (f64, f64),
    f_base: (f64, f64),
    /// The first failure, if any: `(t, what)`.
    failure: Option<(f64, String)>,
    stroke: (f64, f64),
}

impl Record {
    fn fail(&mut self, t: f64, what: String) {
        self.failure.get_or_insert((t, what));
    }

    /// Reads the outputs at `t` and checks them against those before.
    fn read(&mut self, f: &Instance, t: f64) {
        let (s, o) = f.get_reals(&OUTPUTS);
        assert_eq!(s, OK, "t = {t}: {:?}", f.messages());
        let [x, x_max, x_min, margin, a, a_max, a_min, fb, fb_max, fb_min] = o[..] else {
            unreachable!()
        };
        let widen = |r: &mut (f64, f64), v: f64| *r = (r.0.min(v), r.1.max(v));
        widen(&mut self.x, x);
        widen(&mut self.a_body, a);
        widen(&mut self.f_base, fb);
        // The running extremes bound every value output so far (exactly: each is one
        // of the values compared, no tolerance).
        for (name, lo, hi, range) in [
            ("x", x_min, x_max, self.x),
            ("a_body", a_min, a_max, self.a_body),
            ("F_base", fb_min, fb_max, self.f_base),
        ] {
            if lo > range.0 || hi < range.1 {
                self.fail(
                    t,
                    format!("{name} was output in {range:?}, but its extremes are [{lo}, {hi}]"),
                );
            }
        }
        let margin_bound = (self.stroke.1 - self.x.1).min(self.x.0 - self.stroke.0);
        if margin > margin_bound {
            self.fail(
                t,
                format!("stroke_margin {margin} is above {margin_bound}, from the x output"),
            );
        }
        // Never decreasing: maxima never fall, minima (and the margin) never rise.
        if let Some(last) = self.last {
            let grows = [
                false, true, false, false, false, true, false, false, true, false,
            ];
            let falls = [
                false, false, true, true, false, false, true, false, false, true,
            ];
            for i in 0..OUTPUTS.len() {
                if (grows[i] && o[i] < last[i]) || (falls[i] && o[i] > last[i]) {
                    self.fail(
                        t,
                        format!("output {} went from {} to {}", OUTPUTS[i], last[i], o[i]),
                    );
                }
            }
        }
        self.last = Some([x, x_max, x_min, margin, a, a_max, a_min, fb, fb_max, fb_min]);
    }
}

/// The default experiment (2 s), with `end_stops` and `x_stroke_max` as given, under
/// fixed-step RK4 with step `h`: the first failure of the record, if any.
fn rk4_run(h: f64, stops: Option<f64>) -> Option<(f64, String)> {
    let name = format!("rk4_{h}_{stops:?}");
    let f = Instance::model_exchange(&name, false).expect("fmi2Instantiate(ModelExchange)");
    assert_eq!(f.setup(Some(1e-8), 0.0, None), OK);
    assert_eq!(f.enter_init(), OK);
    if let Some(x_stroke_max) = stops {
        assert_eq!(f.set_boolean(vr::END_STOPS, true), OK);
        assert_eq!(f.set_real(vr::X_STROKE_MAX, x_stroke_max), OK);
    }
    let stroke = (f.real(vr::X_STROKE_MIN), f.real(vr::X_STROKE_MAX));
    assert_eq!(f.exit_init(), OK);
    handle_event(&f);
    let mut record = Record {
        last: None,
        x: (f64::INFINITY, f64::NEG_INFINITY),
        a_body: (f64::INFINITY, f64::NEG_INFINITY),
        f_base: (f64::INFINITY, f64::NEG_INFINITY),
        failure: None,
        stroke,
    };
    record.read(&f, 0.0);
    let mut z = indicators(&f);
    let steps = (2.0 / h).round() as usize;
    for n in 0..steps {
        let t = n as f64 * h;
        let y = states(&f);
        let k1 = derivatives(&f);
        set_time(&f, t + h / 2.0);
        set_states(&f, &axpy(&y, h / 2.0, &k1));
        let k2 = derivatives(&f);
        set_states(&f, &axpy(&y, h / 2.0, &k2));
        let k3 = derivatives(&f);
        set_time(&f, t + h);
        set_states(&f, &axpy(&y, h, &k3));
        let k4 = derivatives(&f);
        let y1: [f64; NX] =
            std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        set_states(&f, &y1);
        completed_integrator_step(&f);
        let t1 = (n + 1) as f64 * h;
        record.read(&f, t1);
        let z_new = indicators(&f);
        if z.iter().zip(&z_new).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            handle_event(&f);
            record.read(&f, t1);
        }
        z = indicators(&f);
    }
    record.failure
}

#[test]
fn running_extremes_never_decrease_and_bound_every_output_under_fixed_step_rk4() {
    // The defaults (no end stops) and the end stops at x_stroke_max = 0.6 m, which the
    // paper's 0.6999 m stroke reaches; step sizes from coarse (the lower stop falls
    // 8 mm past the turning point at 1e-2 s) to fine.
    let mut failures = Vec::new();
    for stops in [None, Some(0.6)] {
        for h in [1e-2, 5e-3, 2e-3, 1e-3] {
            if let Some((t, what)) = rk4_run(h, stops) {
                failures.push(format!("h = {h}, stops {stops:?}, t = {t}: {what}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
