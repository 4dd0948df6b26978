//! Level `f(x) >= 0` of the Coulomb friction force (the paper's `b(x)/2`).

use super::parameters::{FrictionModel, Parameters};

/// Friction level `f(x)`, N: the largest force friction can exert on the body.
pub fn friction_level(p: &Parameters, x: f64) -> f64 {
    match p.friction_model {
        FrictionModel::None => 0.0,
        FrictionModel::Constant => 0.5 * p.b0,
        // Paper eq. 9: b(x)/2 = b0*x/(2*x_star) on the ramp 0 < x < x_star (section AB).
        FrictionModel::Variable => {
            if x <= 0.0 {
                0.0
            } else if x < p.x_star {
                0.5 * p.b0 * x / p.x_star
            } else {
                0.5 * p.b0
            }
        }
    }
}

/// Displacements at which `f(x)` has a kink, where the right-hand side of the equation
/// of motion is not smooth and the integrator must restart.
pub fn friction_kinks(p: &Parameters) -> &'static [KinkSite] {
    match p.friction_model {
        FrictionModel::Variable => &[KinkSite::RampStart, KinkSite::RampEnd],
        FrictionModel::None | FrictionModel::Constant => &[],
    }
}

/// A kink of the friction law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KinkSite {
    /// `x = 0`, where the ramp starts.
    RampStart,
    /// `x = x_star`, where the ramp ends.
    RampEnd,
}

impl KinkSite {
    /// Where the kink is, m.
    pub fn position(self, p: &Parameters) -> f64 {
        match self {
            Self::RampStart => 0.0,
            Self::RampEnd => p.x_star,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variable_friction_follows_paper_eq_9() {
        let p = Parameters::default();
        assert_eq!(friction_level(&p, -0.1), 0.0);
        assert_eq!(friction_level(&p, 0.0), 0.0);
        // Half way up the ramp: b0/4.
        assert!((friction_level(&p, 0.175) - p.b0 / 4.0).abs() < 1e-12);
        assert_eq!(friction_level(&p, 0.35), p.b0 / 2.0);
        assert_eq!(friction_level(&p, 0.9), p.b0 / 2.0);
        assert_eq!(friction_kinks(&p).len(), 2);
    }

    #[test]
    fn constant_and_no_friction_have_no_kinks() {
        for (model, level) in [
            (FrictionModel::None, 0.0),
            (FrictionModel::Constant, 1683.345),
        ] {
            let p = Parameters {
                friction_model: model,
                ..Parameters::default()
            };
            assert!(friction_kinks(&p).is_empty());
            for x in [-0.2, 0.0, 0.2, 0.8] {
                assert!((friction_level(&p, x) - level).abs() < 1e-9);
            }
        }
    }
}
