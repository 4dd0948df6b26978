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

/// One smooth piece of the friction law. Between two kink events the integrator uses
/// the formula of one piece, continued smoothly past the kink it is heading for, so
/// that a step across the kink stays smooth: the crossing is then located on the
/// dense output and the next segment restarts with the next piece, instead of the
/// error control rejecting steps until they straddle the kink.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrictionPiece {
    /// `x <= 0` of the variable law: no friction.
    Zero,
    /// `0 < x < x_star` of the variable law: `b0*x/(2*x_star)`.
    Ramp,
    /// `x >= x_star` of the variable law, and the whole constant law: `b0/2`.
    Saturated,
}

impl FrictionPiece {
    pub const ALL: [Self; 3] = [Self::Zero, Self::Ramp, Self::Saturated];
}

/// The piece in force at `x` for a body moving in `direction` (`+1` down, `-1` up,
/// `0` at rest): exactly at a kink, the piece the body is moving into.
pub fn friction_piece(p: &Parameters, x: f64, direction: f64) -> FrictionPiece {
    match p.friction_model {
        FrictionModel::None | FrictionModel::Constant => FrictionPiece::Saturated,
        FrictionModel::Variable => {
            if x < 0.0 || (x == 0.0 && direction <= 0.0) {
                FrictionPiece::Zero
            } else if x < p.x_star || (x == p.x_star && direction < 0.0) {
                FrictionPiece::Ramp
            } else {
                FrictionPiece::Saturated
            }
        }
    }
}

/// The friction level by the formula of `piece`, also outside the piece's range.
/// Inside its range it equals [`friction_level`].
pub fn piece_friction_level(p: &Parameters, piece: FrictionPiece, x: f64) -> f64 {
    match p.friction_model {
        FrictionModel::None => 0.0,
        FrictionModel::Constant => 0.5 * p.b0,
        FrictionModel::Variable => match piece {
            FrictionPiece::Zero => 0.0,
            FrictionPiece::Ramp => 0.5 * p.b0 * x / p.x_star,
            FrictionPiece::Saturated => 0.5 * p.b0,
        },
    }
}

/// Slope `df/dx` of the friction level by the formula of `piece`, N/m.
pub fn piece_friction_slope(p: &Parameters, piece: FrictionPiece) -> f64 {
    match (p.friction_model, piece) {
        (FrictionModel::Variable, FrictionPiece::Ramp) => 0.5 * p.b0 / p.x_star,
        _ => 0.0,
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
    fn each_piece_agrees_with_the_law_inside_its_range() {
        let p = Parameters::default();
        for i in -50..=100 {
            let x = f64::from(i) * 0.01;
            for direction in [-1.0, 0.0, 1.0] {
                let piece = friction_piece(&p, x, direction);
                assert_eq!(
                    piece_friction_level(&p, piece, x),
                    friction_level(&p, x),
                    "x={x}"
                );
            }
        }
        // At a kink the piece is the one the body moves into.
        assert_eq!(friction_piece(&p, 0.0, 1.0), FrictionPiece::Ramp);
        assert_eq!(friction_piece(&p, 0.0, -1.0), FrictionPiece::Zero);
        assert_eq!(friction_piece(&p, 0.35, 1.0), FrictionPiece::Saturated);
        assert_eq!(friction_piece(&p, 0.35, -1.0), FrictionPiece::Ramp);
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
