//! Physical parameters of the isolator, their defaults (the paper's main case) and
//! their admissible ranges.

use std::fmt;

/// Which elastic characteristic `R(x)` the isolator has (SPEC section 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpringModel {
    /// The paper's fit, eq. 10: `R = h*tanh(k*(x + x0) + d) - a`.
    Tanh = 1,
    /// Two symmetric pairs of inclined linear springs (paper eq. 1, picture 2).
    Geometric = 2,
    /// Reference isolator: `R = c_lin*(x + x0)`.
    Linear = 3,
}

impl SpringModel {
    /// The model for an enumeration value, or `None` outside 1..=3.
    pub fn from_index(index: i32) -> Option<Self> {
        match index {
            1 => Some(Self::Tanh),
            2 => Some(Self::Geometric),
            3 => Some(Self::Linear),
            _ => None,
        }
    }
}

/// How the level `f(x)` of the Coulomb friction force depends on displacement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionModel {
    /// No friction: `f = 0`.
    None = 0,
    /// Constant level `b0/2` (paper, pictures 3-9).
    Constant = 1,
    /// Paper eq. 9: zero for `x <= 0`, a ramp up to `b0/2` at `x_star`, constant beyond.
    Variable = 2,
}

impl FrictionModel {
    /// The model for an enumeration value, or `None` outside 0..=2.
    pub fn from_index(index: i32) -> Option<Self> {
        match index {
            0 => Some(Self::None),
            1 => Some(Self::Constant),
            2 => Some(Self::Variable),
            _ => None,
        }
    }
}

/// The contact law of the end stops ([`super::end_stops`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopLaw {
    /// `F = max(0, k_stop delta + c_stop delta')`: a spring and a damper in parallel.
    KelvinVoigt = 1,
    /// `F = max(0, k_stop delta^n + c_stop delta^n delta')`, `n = stop_exponent`: no
    /// force step at the entry.
    HuntCrossley = 2,
}

impl StopLaw {
    /// The law for an enumeration value, or `None` outside 1..=2.
    pub fn from_index(index: i32) -> Option<Self> {
        match index {
            1 => Some(Self::KelvinVoigt),
            2 => Some(Self::HuntCrossley),
            _ => None,
        }
    }
}

/// All parameters of the isolator, in SI units. Field names are the FMU's variable names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// Protected mass, kg.
    pub m: f64,
    /// Gravity, m/s2 (+ down).
    pub g: f64,
    pub spring_model: SpringModel,
    /// tanh fit: amplitude, N.
    pub h: f64,
    /// tanh fit: rate, 1/m.
    pub k: f64,
    /// tanh fit: phase, 1.
    pub d: f64,
    /// tanh fit: offset, N.
    pub a: f64,
    /// Offset of the characteristic, m: `R(x) = F(x + x0)`.
    pub x0: f64,
    /// Unstrained lengths of the spring pairs, m.
    pub l1: f64,
    pub l2: f64,
    /// Spring rates, N/m.
    pub c1: f64,
    pub c2: f64,
    /// Unstrained inclinations from the axis of motion, rad.
    pub alpha1: f64,
    pub alpha2: f64,
    /// Rate of the linear reference model, N/m.
    pub c_lin: f64,
    pub friction_model: FrictionModel,
    /// Friction scale, N (the friction level is at most `b0/2`).
    pub b0: f64,
    /// End of the friction ramp (section AB), m.
    pub x_star: f64,
    /// Viscous damping, N.s/m.
    pub c_v: f64,
    /// Initial displacement, m.
    pub x_start: f64,
    /// Start at the static equilibrium `R(x) = m (g - a_base(0))` nearest to 0 instead
    /// of at `x_start`.
    pub start_in_equilibrium: bool,
    /// Initial velocity, m/s.
    pub v_start: f64,
    /// Mass of the base, kg: 0 for a base whose motion is prescribed (`a_base`), > 0
    /// for a base mass the FMU carries, driven by the external force `F_ext` (SPEC
    /// 2.3, [`super::coupling`]).
    pub m_base: f64,
    /// Hard end stops at the stroke limits ([`super::end_stops`]).
    pub end_stops: bool,
    /// Compression limit, m: with end stops the body bottoms out past it.
    pub x_stroke_max: f64,
    /// Rebound limit, m: with end stops the body tops out past it.
    pub x_stroke_min: f64,
    /// Contact stiffness of each stop, N/m (N/m^n with Hunt-Crossley).
    pub k_stop: f64,
    /// Contact damping of each stop, N.s/m (N.s/m^(n+1) with Hunt-Crossley).
    pub c_stop: f64,
    /// The stops' contact law.
    pub stop_law: StopLaw,
    /// The exponent `n` of the Hunt-Crossley law, 1.
    pub stop_exponent: f64,
}

/// Mass of the paper's experiment, kg.
pub const PAPER_MASS: f64 = 142.85;
/// Impact energy of the paper's experiment, J.
pub const PAPER_IMPACT_ENERGY: f64 = 2000.0;

impl Default for Parameters {
    /// The paper's main case (variable friction, 2000 J impact), SPEC section 2.
    fn default() -> Self {
        Self {
            m: PAPER_MASS,
            g: 9.82,
            spring_model: SpringModel::Tanh,
            h: 53500.0,
            k: 6.5,
            d: 1.74,
            a: 50302.12,
            x0: 0.045,
            l1: 0.60,
            l2: 0.59,
            c1: 57900.0,
            c2: 6960.0,
            alpha1: 65f64.to_radians(),
            alpha2: 12f64.to_radians(),
            c_lin: 31173.0,
            friction_model: FrictionModel::Variable,
            b0: 3366.69,
            x_star: 0.35,
            c_v: 0.0,
            x_start: 0.0,
            start_in_equilibrium: false,
            // sqrt(2 * 2000 J / 142.85 kg)
            v_start: 5.291634914655725,
            m_base: 0.0,
            end_stops: false,
            // The paper's experiment stays within 0.8 m; -0.3 m leaves the rebound free.
            x_stroke_max: 0.8,
            x_stroke_min: -0.3,
            // A stiff elastomer stop: with 142.85 kg a contact period 2 pi sqrt(m/k) of
            // 23.7 ms, damping ratio c / (2 sqrt(k m)) = 0.26, restitution 0.42.
            k_stop: 1e7,
            c_stop: 2e4,
            stop_law: StopLaw::KelvinVoigt,
            // Hertz's exponent for a curved contact.
            stop_exponent: 1.5,
        }
    }
}

/// A parameter outside its admissible range: names it, its value and the range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterError {
    pub name: &'static str,
    pub value: f64,
    pub allowed: &'static str,
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter {} = {} is out of range: {} is required",
            self.name, self.value, self.allowed
        )
    }
}

impl std::error::Error for ParameterError {}

impl Parameters {
    /// Initial velocity that gives `energy` (J) of kinetic energy to mass `m`.
    pub fn impact_velocity(m: f64, energy: f64) -> f64 {
        (2.0 * energy / m).sqrt()
    }

    /// The Real parameters' values, in the order of [`RANGES`].
    fn real_values(&self) -> [f64; 25] {
        [
            self.m,
            self.g,
            self.h,
            self.k,
            self.d,
            self.a,
            self.x0,
            self.l1,
            self.l2,
            self.c1,
            self.c2,
            self.alpha1,
            self.alpha2,
            self.c_lin,
            self.b0,
            self.x_star,
            self.c_v,
            self.x_start,
            self.v_start,
            self.m_base,
            self.x_stroke_max,
            self.x_stroke_min,
            self.k_stop,
            self.c_stop,
            self.stop_exponent,
        ]
    }

    /// Checks every parameter against the range in which the model is defined
    /// ([`RANGES`], which the model description's `min`/`max` come from too).
    /// All parameters are checked, whatever model is selected, so that switching the
    /// model later can never expose an invalid value.
    pub fn validate(&self) -> Result<(), ParameterError> {
        for (&(name, range, allowed), value) in RANGES.iter().zip(self.real_values()) {
            if !range.contains(value) {
                return Err(ParameterError {
                    name,
                    value,
                    allowed,
                });
            }
        }
        if self.x_stroke_min >= self.x_stroke_max {
            return Err(ParameterError {
                name: "x_stroke_min",
                value: self.x_stroke_min,
                allowed: "x_stroke_min < x_stroke_max",
            });
        }
        Ok(())
    }
}

impl Parameters {
    /// The initial displacement with drive acceleration `a_drive` at the start (the
    /// base's acceleration with the body held, [`super::coupling::drive_acceleration`]):
    /// `x_start`, or with `start_in_equilibrium` the static equilibrium nearest to 0
    /// (`None` if the spring cannot carry the load within the search range).
    pub fn initial_displacement(&self, a_drive: f64) -> Option<f64> {
        if !self.start_in_equilibrium {
            return Some(self.x_start);
        }
        super::spring::static_equilibrium(self, self.m * (self.g - a_drive))
    }
}

/// Where a Real parameter is defined: always finite, and within `min`/`max` where
/// given (exclusive bounds where `strict`: a mass must be positive, not zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub strict: bool,
}

impl Range {
    const FINITE: Self = Self {
        min: None,
        max: None,
        strict: false,
    };
    const POSITIVE: Self = Self {
        min: Some(0.0),
        max: None,
        strict: true,
    };
    const NON_NEGATIVE: Self = Self {
        min: Some(0.0),
        max: None,
        strict: false,
    };
    const ANGLE: Self = Self {
        min: Some(0.0),
        max: Some(std::f64::consts::PI),
        strict: true,
    };

    pub fn contains(&self, v: f64) -> bool {
        let above = self
            .min
            .is_none_or(|lo| if self.strict { v > lo } else { v >= lo });
        let below = self
            .max
            .is_none_or(|hi| if self.strict { v < hi } else { v <= hi });
        v.is_finite() && above && below
    }
}

/// The admissible range of every Real parameter, in field order, with the text an
/// error message gives. The single source of `validate` and of the XML's min/max.
pub const RANGES: [(&str, Range, &str); 25] = [
    ("m", Range::POSITIVE, "m > 0 (finite)"),
    ("g", Range::FINITE, "a finite g"),
    ("h", Range::FINITE, "a finite h"),
    ("k", Range::POSITIVE, "k > 0 (finite)"),
    ("d", Range::FINITE, "a finite d"),
    ("a", Range::FINITE, "a finite a"),
    ("x0", Range::FINITE, "a finite x0"),
    ("l1", Range::POSITIVE, "l1 > 0 (finite)"),
    ("l2", Range::POSITIVE, "l2 > 0 (finite)"),
    ("c1", Range::NON_NEGATIVE, "c1 >= 0 (finite)"),
    ("c2", Range::NON_NEGATIVE, "c2 >= 0 (finite)"),
    ("alpha1", Range::ANGLE, "0 < alpha1 < pi rad"),
    ("alpha2", Range::ANGLE, "0 < alpha2 < pi rad"),
    ("c_lin", Range::POSITIVE, "c_lin > 0 (finite)"),
    ("b0", Range::NON_NEGATIVE, "b0 >= 0 (finite)"),
    ("x_star", Range::POSITIVE, "x_star > 0 (finite)"),
    ("c_v", Range::NON_NEGATIVE, "c_v >= 0 (finite)"),
    ("x_start", Range::FINITE, "a finite x_start"),
    ("v_start", Range::FINITE, "a finite v_start"),
    (
        "m_base",
        Range::NON_NEGATIVE,
        "m_base >= 0 (finite; 0: prescribed base motion)",
    ),
    ("x_stroke_max", Range::FINITE, "a finite x_stroke_max"),
    ("x_stroke_min", Range::FINITE, "a finite x_stroke_min"),
    ("k_stop", Range::NON_NEGATIVE, "k_stop >= 0 (finite)"),
    ("c_stop", Range::NON_NEGATIVE, "c_stop >= 0 (finite)"),
    (
        "stop_exponent",
        Range {
            min: Some(1.0),
            max: None,
            strict: false,
        },
        "stop_exponent >= 1 (finite)",
    ),
];

/// The range of the Real parameter `name`, if it is one.
pub fn range_of(name: &str) -> Option<Range> {
    RANGES.iter().find(|r| r.0 == name).map(|r| r.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_give_the_paper_impact_energy() {
        let p = Parameters::default();
        assert!(p.validate().is_ok());
        // 2000 J into 142.85 kg (SPEC section 2).
        let energy = 0.5 * p.m * p.v_start * p.v_start;
        assert!((energy - PAPER_IMPACT_ENERGY).abs() < 1e-9);
        assert!((Parameters::impact_velocity(p.m, PAPER_IMPACT_ENERGY) - p.v_start).abs() < 1e-12);
    }

    #[test]
    fn each_out_of_range_parameter_is_named() {
        type Spoil = fn(&mut Parameters);
        let cases: [(Spoil, &str); 6] = [
            (|p| p.m = 0.0, "m"),
            (|p| p.k = -1.0, "k"),
            (|p| p.b0 = -1.0, "b0"),
            (|p| p.alpha1 = std::f64::consts::PI, "alpha1"),
            (|p| p.c_v = f64::NAN, "c_v"),
            (|p| p.v_start = f64::INFINITY, "v_start"),
        ];
        for (spoil, name) in cases {
            let mut p = Parameters::default();
            spoil(&mut p);
            let err = p.validate().unwrap_err();
            assert_eq!(err.name, name);
            assert!(err.to_string().contains(name));
        }
    }
}
