//! An independent solution of the isolator, to test the simulation against.
//!
//! Fixed-step classical Runge-Kutta (RK4) with every switch located as an event by
//! bisection: stops (`v = 0`), the friction law's kinks (`x = 0`, `x = x_star`) and
//! the instants the held base acceleration changes. It has its own equation of motion,
//! friction law and stick-slip rule, written out here from SPEC section 1, and shares
//! with the crate only the restoring force `R(x)` (tested on its own in `spring.rs`)
//! and the parameter struct. Nothing of the crate's solver, event location or extremes
//! is used.
//!
//! Accuracy: RK4's global error is about `(omega h)^4` relative; with the default
//! `h = 2e-5 s` and `omega <= 50 rad/s` that is ~1e-12, and events are bisected to
//! 1e-15 of a step. Running extremes of `a_body` and `F_base` are sampled at every
//! step end and at both sides of every event; between samples a smooth extreme is
//! missed by at most `|a''| h^2 / 8`, ~1e-9 relative here.

#![allow(dead_code)]

use qzs_isolator::model::{FrictionModel, Parameters, restoring_force};

/// Step of the reference, s.
pub const STEP: f64 = 2e-5;

/// The reference's state and its friction mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub x: f64,
    pub v: f64,
    pub e_dissipated: f64,
    pub a_body: f64,
    pub f_base: f64,
    /// `+1` sliding down, `-1` sliding up, `0` stuck.
    pub sliding: i32,
}

/// Running extremes over the whole run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    pub x_max: f64,
    pub x_min: f64,
    pub a_body_max: f64,
    pub a_body_min: f64,
    pub f_base_max: f64,
    pub f_base_min: f64,
}

/// What a run returns: a sample at the end of every input interval, and the extremes.
pub struct Run {
    pub samples: Vec<Sample>,
    pub extremes: Extremes,
    pub events: usize,
}

/// Which formula of the friction law a segment uses (the one the body is in, or
/// moving into when it is exactly on a kink).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Zero,
    Ramp,
    Full,
}

struct Model {
    p: Parameters,
}

impl Model {
    fn level(&self, piece: Piece, x: f64) -> f64 {
        let p = &self.p;
        match p.friction_model {
            FrictionModel::None => 0.0,
            FrictionModel::Constant => p.b0 / 2.0,
            FrictionModel::Variable => match piece {
                Piece::Zero => 0.0,
                Piece::Ramp => p.b0 * x / (2.0 * p.x_star),
                Piece::Full => p.b0 / 2.0,
            },
        }
    }

    fn piece_at(&self, x: f64, dir: i32) -> Piece {
        if self.p.friction_model != FrictionModel::Variable {
            return Piece::Full;
        }
        let xs = self.p.x_star;
        if x < 0.0 || (x == 0.0 && dir <= 0) {
            Piece::Zero
        } else if x < xs || (x == xs && dir < 0) {
            Piece::Ramp
        } else {
            Piece::Full
        }
    }

    fn kinks(&self) -> Vec<f64> {
        match self.p.friction_model {
            FrictionModel::Variable => vec![0.0, self.p.x_star],
            _ => vec![],
        }
    }

    /// `m x'' = m g - m a - R(x) - c v - dir f(x)`, and the dissipated power.
    fn rhs(&self, dir: i32, piece: Piece, a: f64, y: [f64; 3]) -> [f64; 3] {
        let p = &self.p;
        if dir == 0 {
            return [0.0; 3];
        }
        let s = f64::from(dir);
        let f = self.level(piece, y[0]);
        let acc = (p.m * p.g - p.m * a - restoring_force(p, y[0]) - p.c_v * y[1] - s * f) / p.m;
        [y[1], acc, s * f * y[1] + p.c_v * y[1] * y[1]]
    }

    /// Mode of a body at rest at `x`: stuck within the friction level, else the way
    /// the net force pushes.
    fn at_rest(&self, x: f64, a: f64) -> i32 {
        let p = &self.p;
        let net = p.m * (p.g - a) - restoring_force(p, x);
        // Static level = sliding level, f(x) of the law at x.
        if net.abs() <= self.level(self.piece_at(x, 0), x) {
            0
        } else if net > 0.0 {
            1
        } else {
            -1
        }
    }

    /// `a_body` and `F_base` at a state in a mode.
    fn outputs(&self, dir: i32, piece: Piece, a: f64, y: [f64; 3]) -> (f64, f64) {
        let p = &self.p;
        let r = restoring_force(p, y[0]);
        if dir == 0 {
            let friction = p.m * (p.g - a) - r;
            return (a, r + friction);
        }
        let friction = f64::from(dir) * self.level(piece, y[0]);
        let acc = self.rhs(dir, piece, a, y)[1];
        (a + acc, r + friction + p.c_v * y[1])
    }

    fn rk4(&self, dir: i32, piece: Piece, a: f64, y: [f64; 3], h: f64) -> [f64; 3] {
        let add =
            |y: [f64; 3], k: [f64; 3], c: f64| [y[0] + c * k[0], y[1] + c * k[1], y[2] + c * k[2]];
        let k1 = self.rhs(dir, piece, a, y);
        let k2 = self.rhs(dir, piece, a, add(y, k1, h / 2.0));
        let k3 = self.rhs(dir, piece, a, add(y, k2, h / 2.0));
        let k4 = self.rhs(dir, piece, a, add(y, k3, h));
        let mut out = y;
        for i in 0..3 {
            out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }
}

/// Runs from the parameters' initial state at t = 0 through `inputs`: `(t_end, a_base)`
/// pairs, the base acceleration held from the previous `t_end` (or 0) up to `t_end`,
/// and samples at every `t_end`.
pub fn run(p: Parameters, inputs: &[(f64, f64)], h: f64) -> Run {
    let model = Model { p };
    let mut y = [p.x_start, p.v_start, 0.0];
    let mut t = 0.0;
    let mut dir = mode_of(&model, y, 0.0);
    let mut events = 0;
    let mut a_held = 0.0;
    let mut ext: Option<Extremes> = None;
    let note = |ext: &mut Option<Extremes>, y: [f64; 3], ab: f64, fb: f64| {
        let e = ext.get_or_insert(Extremes {
            x_max: y[0],
            x_min: y[0],
            a_body_max: ab,
            a_body_min: ab,
            f_base_max: fb,
            f_base_min: fb,
        });
        e.x_max = e.x_max.max(y[0]);
        e.x_min = e.x_min.min(y[0]);
        e.a_body_max = e.a_body_max.max(ab);
        e.a_body_min = e.a_body_min.min(ab);
        e.f_base_max = e.f_base_max.max(fb);
        e.f_base_min = e.f_base_min.min(fb);
    };
    // The initial point, with no input yet (the FMU starts with a_base = 0).
    let (ab, fb) = model.outputs(dir, model.piece_at(y[0], dir), 0.0, y);
    note(&mut ext, y, ab, fb);
    let mut samples = Vec::with_capacity(inputs.len());
    for &(t_end, a) in inputs {
        // A new input: the mode is decided afresh (breakaway or sticking).
        let before = dir;
        dir = mode_of(&model, y, a);
        let mut piece = model.piece_at(y[0], dir);
        {
            // Left limit (old input) and right limit (new input).
            let (ab, fb) = model.outputs(before, model.piece_at(y[0], before), a_held, y);
            note(&mut ext, y, ab, fb);
            a_held = a;
            let (ab, fb) = model.outputs(dir, piece, a, y);
            note(&mut ext, y, ab, fb);
        }
        // A stuck body stays put until the input changes.
        while t < t_end && dir != 0 {
            let step = h.min(t_end - t);
            let y_new = model.rk4(dir, piece, a, y, step);
            // The earliest event in the step, by bisection on the step's length.
            let mut earliest: Option<(f64, bool, f64)> = None; // (fraction, is_stop, kink)
            let stop_g = |y: [f64; 3]| f64::from(dir) * y[1];
            if stop_g(y_new) <= 0.0 {
                let th = bisect(|th| stop_g(model.rk4(dir, piece, a, y, th * step)));
                earliest = Some((th, true, 0.0));
            }
            for xk in model.kinks() {
                let g0 = y[0] - xk;
                if g0 == 0.0 {
                    continue; // leaving the kink it stands on
                }
                let side = g0.signum();
                if side * (y_new[0] - xk) <= 0.0 {
                    let th = bisect(|th| side * (model.rk4(dir, piece, a, y, th * step)[0] - xk));
                    if earliest.is_none_or(|(e, _, _)| th < e) {
                        earliest = Some((th, false, xk));
                    }
                }
            }
            match earliest {
                None => {
                    y = y_new;
                    t += step;
                    let (ab, fb) = model.outputs(dir, piece, a, y);
                    note(&mut ext, y, ab, fb);
                }
                Some((th, is_stop, xk)) => {
                    events += 1;
                    y = model.rk4(dir, piece, a, y, th * step);
                    t += th * step;
                    let (ab, fb) = model.outputs(dir, piece, a, y);
                    note(&mut ext, y, ab, fb);
                    if is_stop {
                        y[1] = 0.0;
                        dir = model.at_rest(y[0], a);
                    } else {
                        y[0] = xk;
                    }
                    piece = model.piece_at(y[0], dir);
                    let (ab, fb) = model.outputs(dir, piece, a, y);
                    note(&mut ext, y, ab, fb);
                }
            }
        }
        t = t_end;
        let (ab, fb) = model.outputs(dir, model.piece_at(y[0], dir), a, y);
        samples.push(Sample {
            t,
            x: y[0],
            v: y[1],
            e_dissipated: y[2],
            a_body: ab,
            f_base: fb,
            sliding: dir,
        });
    }
    Run {
        samples,
        extremes: ext.expect("at least the start"),
        events,
    }
}

fn mode_of(model: &Model, y: [f64; 3], a: f64) -> i32 {
    if y[1] > 0.0 {
        1
    } else if y[1] < 0.0 {
        -1
    } else {
        model.at_rest(y[0], a)
    }
}

/// The fraction in (0, 1] where `g` (positive at 0, `<= 0` at 1) first becomes `<= 0`.
fn bisect(g: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if g(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// `n` input intervals of `dt` with the same base acceleration `a`.
pub fn constant_input(a: f64, dt: f64, n: u32) -> Vec<(f64, f64)> {
    (1..=n).map(|i| (f64::from(i) * dt, a)).collect()
}

/// The state of the two-mass system in absolute coordinates (+ down): the base at
/// `x_b` with velocity `v_b`, the body at `y` with velocity `w`, and the dissipated
/// work. The isolator's relative displacement is `y - x_b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoMass {
    pub t: f64,
    pub x_b: f64,
    pub v_b: f64,
    pub y: f64,
    pub w: f64,
    pub e_dissipated: f64,
    /// `+1` sliding down, `-1` sliding up, `0` stuck.
    pub sliding: i32,
}

impl TwoMass {
    pub fn x(&self) -> f64 {
        self.y - self.x_b
    }
    pub fn v(&self) -> f64 {
        self.w - self.v_b
    }
}

/// A base mass `p.m_base` under the external force `f_ext` and the isolator's force,
/// and the body on it, each by its own Newton law, with no reduced mass and no
/// relative frame (SPEC 2.3 as written):
/// `m_base x_b'' = m_base g + F_ext + F_base`, `m y'' = m g - F_base`, with
/// `F_base = R(x) + friction + c v` in the relative coordinates `x = y - x_b`. Stuck,
/// both move as one: `(m + m_base) a = (m + m_base) g + F_ext`, and the friction is
/// what holds the body, `m (g - a) - R(x)`; the body sticks and breaks away by the
/// same rule as in [`run`].
pub struct TwoMassModel {
    model: Model,
}

impl TwoMassModel {
    pub fn new(p: Parameters) -> Self {
        Self { model: Model { p } }
    }

    /// The start: base at rest at 0, body at the parameters' initial state.
    pub fn start(&self) -> TwoMass {
        let p = &self.model.p;
        let mut s = TwoMass {
            t: 0.0,
            x_b: 0.0,
            v_b: 0.0,
            y: p.x_start,
            w: p.v_start,
            e_dissipated: 0.0,
            sliding: 0,
        };
        s.sliding = self.mode(&s, 0.0);
        s
    }

    fn held_acceleration(&self, f_ext: f64) -> f64 {
        let p = &self.model.p;
        p.g + f_ext / (p.m + p.m_base)
    }

    fn mode(&self, s: &TwoMass, f_ext: f64) -> i32 {
        let v = s.v();
        if v > 0.0 {
            1
        } else if v < 0.0 {
            -1
        } else {
            self.model.at_rest(s.x(), self.held_acceleration(f_ext))
        }
    }

    /// `d/dt [x_b, v_b, y, w, E]`.
    fn rhs(&self, dir: i32, piece: Piece, f_ext: f64, u: [f64; 5]) -> [f64; 5] {
        let p = &self.model.p;
        if dir == 0 {
            let a = self.held_acceleration(f_ext);
            return [u[1], a, u[3], a, 0.0];
        }
        let (x, v) = (u[2] - u[0], u[3] - u[1]);
        let friction = f64::from(dir) * self.model.level(piece, x);
        let f_base = restoring_force(p, x) + friction + p.c_v * v;
        [
            u[1],
            p.g + (f_ext + f_base) / p.m_base,
            u[3],
            p.g - f_base / p.m,
            (friction + p.c_v * v) * v,
        ]
    }

    fn rk4(&self, dir: i32, piece: Piece, f_ext: f64, u: [f64; 5], h: f64) -> [f64; 5] {
        let add = |u: [f64; 5], k: [f64; 5], c: f64| -> [f64; 5] {
            std::array::from_fn(|i| u[i] + c * k[i])
        };
        let k1 = self.rhs(dir, piece, f_ext, u);
        let k2 = self.rhs(dir, piece, f_ext, add(u, k1, h / 2.0));
        let k3 = self.rhs(dir, piece, f_ext, add(u, k2, h / 2.0));
        let k4 = self.rhs(dir, piece, f_ext, add(u, k3, h));
        std::array::from_fn(|i| u[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// From `s` to `t_end` with `f_ext` held, stops and kinks bisected; returns the
    /// state at `t_end` and the number of events.
    pub fn advance(&self, mut s: TwoMass, f_ext: f64, t_end: f64, h: f64) -> (TwoMass, usize) {
        let mut events = 0;
        s.sliding = if s.sliding == 0 || s.v() == 0.0 {
            self.mode(&s, f_ext)
        } else {
            s.sliding
        };
        let pack = |s: &TwoMass| [s.x_b, s.v_b, s.y, s.w, s.e_dissipated];
        let unpack = |u: [f64; 5], t: f64, sliding: i32| TwoMass {
            t,
            x_b: u[0],
            v_b: u[1],
            y: u[2],
            w: u[3],
            e_dissipated: u[4],
            sliding,
        };
        while s.t < t_end {
            let dir = s.sliding;
            let piece = self.model.piece_at(s.x(), dir);
            let step = h.min(t_end - s.t);
            let u = pack(&s);
            let u_new = self.rk4(dir, piece, f_ext, u, step);
            if dir == 0 {
                s = unpack(u_new, s.t + step, 0);
                continue;
            }
            let stop_g = |u: [f64; 5]| f64::from(dir) * (u[3] - u[1]);
            let mut earliest: Option<(f64, Option<f64>)> = None; // (fraction, kink)
            if stop_g(u_new) <= 0.0 {
                let th = bisect(|th| stop_g(self.rk4(dir, piece, f_ext, u, th * step)));
                earliest = Some((th, None));
            }
            for xk in self.model.kinks() {
                let g0 = s.x() - xk;
                if g0 == 0.0 {
                    continue;
                }
                let side = g0.signum();
                let g = |u: [f64; 5]| side * (u[2] - u[0] - xk);
                if g(u_new) <= 0.0 {
                    let th = bisect(|th| g(self.rk4(dir, piece, f_ext, u, th * step)));
                    if earliest.is_none_or(|(e, _)| th < e) {
                        earliest = Some((th, Some(xk)));
                    }
                }
            }
            match earliest {
                None => s = unpack(u_new, s.t + step, dir),
                Some((th, kink)) => {
                    events += 1;
                    let mut u = self.rk4(dir, piece, f_ext, u, th * step);
                    let t = s.t + th * step;
                    match kink {
                        None => {
                            // The stop: the body moves with the base from here.
                            u[3] = u[1];
                            s = unpack(u, t, 0);
                            s.sliding = self.mode(&s, f_ext);
                        }
                        Some(xk) => {
                            u[2] = u[0] + xk;
                            s = unpack(u, t, dir);
                        }
                    }
                }
            }
        }
        s.t = t_end;
        (s, events)
    }
}

/// Runs from the parameters' initial state at t = 0 with a base acceleration that is
/// the piecewise-linear interpolation of `knots` (`(t, a_base)`, times increasing from
/// 0; held at the last value after the last knot), up to `t_end`; samples at every
/// knot. RK4 evaluates the input at each stage's time, so a linear input is
/// integrated as exactly as the motion. A stuck body breaks away where
/// `|m (g - a(t)) - R(x)|` first exceeds `f(x)`, bisected on the step.
pub fn run_linear(p: Parameters, knots: &[(f64, f64)], t_end: f64, h: f64) -> Vec<Sample> {
    let model = Model { p };
    let input = |t: f64| -> f64 {
        match knots.iter().position(|&(tk, _)| tk > t) {
            None => knots.last().map_or(0.0, |k| k.1),
            Some(0) => knots[0].1,
            Some(i) => {
                let ((t0, a0), (t1, a1)) = (knots[i - 1], knots[i]);
                a0 + (a1 - a0) * (t - t0) / (t1 - t0)
            }
        }
    };
    let rhs = |dir: i32, piece: Piece, t: f64, y: [f64; 3]| model.rhs(dir, piece, input(t), y);
    let rk4 = |dir: i32, piece: Piece, t: f64, y: [f64; 3], h: f64| -> [f64; 3] {
        let add = |y: [f64; 3], k: [f64; 3], c: f64| -> [f64; 3] {
            std::array::from_fn(|i| y[i] + c * k[i])
        };
        let k1 = rhs(dir, piece, t, y);
        let k2 = rhs(dir, piece, t + h / 2.0, add(y, k1, h / 2.0));
        let k3 = rhs(dir, piece, t + h / 2.0, add(y, k2, h / 2.0));
        let k4 = rhs(dir, piece, t + h, add(y, k3, h));
        std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    };
    let sample = |t: f64, y: [f64; 3], dir: i32| {
        let (a_body, f_base) = model.outputs(dir, model.piece_at(y[0], dir), input(t), y);
        Sample {
            t,
            x: y[0],
            v: y[1],
            e_dissipated: y[2],
            a_body,
            f_base,
            sliding: dir,
        }
    };
    let mut y = [p.x_start, p.v_start, 0.0];
    let mut t = 0.0;
    let mut dir = mode_of(&model, y, input(0.0));
    let mut samples = Vec::new();
    // Every knot is a step boundary: the input has a kink there.
    let mut ends: Vec<f64> = knots.iter().map(|k| k.0).filter(|&tk| tk > 0.0).collect();
    ends.push(t_end);
    for &t_stop in ends.iter().filter(|&&tk| tk <= t_end) {
        while t < t_stop {
            let step = h.min(t_stop - t);
            if dir == 0 {
                // Held until the drive breaks it away.
                let margin = |t: f64| {
                    let net = p.m * (p.g - input(t)) - restoring_force(&p, y[0]);
                    model.level(model.piece_at(y[0], 0), y[0]) - net.abs()
                };
                if margin(t + step) < 0.0 {
                    let th = bisect(|th| margin(t + th * step));
                    t += th * step;
                    let net = p.m * (p.g - input(t)) - restoring_force(&p, y[0]);
                    dir = if net > 0.0 { 1 } else { -1 };
                } else {
                    t += step;
                }
                continue;
            }
            let piece = model.piece_at(y[0], dir);
            let y_new = rk4(dir, piece, t, y, step);
            let mut earliest: Option<(f64, Option<f64>)> = None;
            let stop_g = |y: [f64; 3]| f64::from(dir) * y[1];
            if stop_g(y_new) <= 0.0 {
                let th = bisect(|th| stop_g(rk4(dir, piece, t, y, th * step)));
                earliest = Some((th, None));
            }
            for xk in model.kinks() {
                let g0 = y[0] - xk;
                if g0 == 0.0 {
                    continue;
                }
                let side = g0.signum();
                if side * (y_new[0] - xk) <= 0.0 {
                    let th = bisect(|th| side * (rk4(dir, piece, t, y, th * step)[0] - xk));
                    if earliest.is_none_or(|(e, _)| th < e) {
                        earliest = Some((th, Some(xk)));
                    }
                }
            }
            match earliest {
                None => {
                    y = y_new;
                    t += step;
                }
                Some((th, kink)) => {
                    y = rk4(dir, piece, t, y, th * step);
                    t += th * step;
                    match kink {
                        None => {
                            y[1] = 0.0;
                            dir = model.at_rest(y[0], input(t));
                        }
                        Some(xk) => y[0] = xk,
                    }
                }
            }
        }
        t = t_stop;
        samples.push(sample(t, y, dir));
    }
    samples
}
