//! Material presets: weights that suit a kind of sheet. `paper` (the default) is nearly
//! inextensible; `cloth` stretches, so its inextensibility weight is lower and the appearance
//! term (the same weight) is then what holds the mesh to the material. On frames with colour,
//! `paper` weights the boundary's pull across an edge by the pixel footprint (the crate's
//! `cost::footprint`), `cloth` keeps the plain boundary term. Any weight given explicitly
//! overrides the preset's (see [`Material::options`]).

use crate::cost::Weights;
use serde::{Deserialize, Serialize};

/// A material preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    /// Paper, card, stiff sheets: lambda_x = 10, colour weight [`PAPER_COLOR_WEIGHT`], the
    /// boundary weighted by the pixel footprint on frames with colour.
    #[default]
    Paper,
    /// Cloth that stretches: lambda_x = 0.3, colour weight [`CLOTH_COLOR_WEIGHT`], the plain
    /// boundary attraction.
    Cloth,
}

/// The colour weight of the `paper` preset.
pub const PAPER_COLOR_WEIGHT: f64 = crate::cost::appearance::DEFAULT_WEIGHT;
/// The colour weight of the `cloth` preset.
pub const CLOTH_COLOR_WEIGHT: f64 = 1000.0;
/// The inextensibility weight of the `cloth` preset.
pub const CLOTH_INEXTENSIBILITY_WEIGHT: f64 = 0.3;

/// Weights given explicitly, each overriding the preset's when set.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WeightOverrides {
    /// lambda_b.
    pub boundary: Option<f64>,
    /// lambda_s.
    pub bending: Option<f64>,
    /// lambda_t.
    pub temporal: Option<f64>,
    /// lambda_x.
    pub inextensibility: Option<f64>,
    /// lambda_c, the appearance term's weight.
    pub color: Option<f64>,
}

impl Material {
    /// The preset's weights of eq. (1) and its colour weight.
    pub fn weights(self) -> (Weights, f64) {
        match self {
            Material::Paper => (Weights::default(), PAPER_COLOR_WEIGHT),
            Material::Cloth => (
                Weights {
                    inextensibility: CLOTH_INEXTENSIBILITY_WEIGHT,
                    ..Weights::default()
                },
                CLOTH_COLOR_WEIGHT,
            ),
        }
    }

    /// Whether the preset weights the boundary's pull across an edge by its pixel footprint on
    /// frames with colour ([`crate::cost::appearance::AppearanceOptions::footprint_boundary`]):
    /// `paper` yes, `cloth` no.
    pub fn footprint_boundary(self) -> bool {
        self == Material::Paper
    }

    /// The preset's weights with every weight of `overrides` that is set put in its place.
    pub fn options(self, overrides: &WeightOverrides) -> (Weights, f64) {
        let (w, c) = self.weights();
        (
            Weights {
                boundary: overrides.boundary.unwrap_or(w.boundary),
                bending: overrides.bending.unwrap_or(w.bending),
                temporal: overrides.temporal.unwrap_or(w.temporal),
                inextensibility: overrides.inextensibility.unwrap_or(w.inextensibility),
            },
            overrides.color.unwrap_or(c),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_and_explicit_weights_override_them() {
        let (paper, pc) = Material::Paper.weights();
        let (cloth, cc) = Material::Cloth.weights();
        assert_eq!(paper, Weights::default());
        assert!(cloth.inextensibility < paper.inextensibility);
        assert!(cc > 0.0 && pc > 0.0);
        let o = WeightOverrides {
            inextensibility: Some(2.0),
            color: Some(7.0),
            ..Default::default()
        };
        let (w, c) = Material::Cloth.options(&o);
        assert_eq!((w.inextensibility, c), (2.0, 7.0));
        assert_eq!(w.boundary, cloth.boundary);
        assert_eq!(
            Material::Paper.options(&WeightOverrides::default()),
            (paper, pc)
        );
    }
}
