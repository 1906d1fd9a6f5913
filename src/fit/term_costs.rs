//! The cost of a fit per term of eq. (1) (and the appearance and free-space terms), as the report
//! gives it.

use serde::de::{Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};

/// Weighted cost per term at one point of a fit, in data units squared; `None` for a term that
/// is not in the frame's cost (temporal on a frame fitted from scratch, appearance without a
/// colour image or reference).
///
/// In `report.json` it is a list of `[name, cost]` pairs of the terms present, in this order,
/// named as `crate::cost::Term::name` names them: `"global"` (the data term),
/// `"boundary"`, `"bending"`, `"temporal"`, `"inextensibility"`, `"appearance"`, `"free_space"`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TermCosts {
    /// e_g, global attraction of the inner vertices to the data (`"global"`).
    pub data: Option<f64>,
    /// lambda_b * e_b, boundary attraction of the border vertices (`"boundary"`).
    pub boundary: Option<f64>,
    /// lambda_s * e_s, bending (`"bending"`).
    pub bending: Option<f64>,
    /// lambda_t * e_t, temporal smoothness (`"temporal"`).
    pub temporal: Option<f64>,
    /// lambda_x * e_x, inextensibility (`"inextensibility"`).
    pub inextensibility: Option<f64>,
    /// lambda_c * e_c, appearance (`"appearance"`).
    pub appearance: Option<f64>,
    /// Free space (`"free_space"`, `cost::free_space`): on range images whose mesh turns more
    /// than 70 degrees from the rays somewhere.
    pub free_space: Option<f64>,
}

/// The report's term names, in the report's order.
const NAMES: [&str; 7] = [
    "global",
    "boundary",
    "bending",
    "temporal",
    "inextensibility",
    "appearance",
    "free_space",
];

impl TermCosts {
    /// The costs of the terms named `names` (as [`crate::cost::Term::name`]), `values` in the
    /// same order. `None` when a name is not one of the report's.
    pub(crate) fn from_named<'a>(
        names: impl IntoIterator<Item = &'a str>,
        values: impl IntoIterator<Item = f64>,
    ) -> Option<TermCosts> {
        let mut costs = TermCosts::default();
        for (name, value) in names.into_iter().zip(values) {
            *costs.field_mut(name)? = Some(value);
        }
        Some(costs)
    }

    /// The terms present, `(name, cost)`, in the report's order.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        let values = [
            self.data,
            self.boundary,
            self.bending,
            self.temporal,
            self.inextensibility,
            self.appearance,
            self.free_space,
        ];
        NAMES
            .iter()
            .zip(values)
            .filter_map(|(&n, v)| v.map(|v| (n, v)))
            .collect()
    }

    /// The sum over the terms present: the cost of eq. (1).
    pub fn total(&self) -> f64 {
        self.named().iter().map(|(_, v)| v).sum()
    }

    fn field_mut(&mut self, name: &str) -> Option<&mut Option<f64>> {
        Some(match name {
            "global" => &mut self.data,
            "boundary" => &mut self.boundary,
            "bending" => &mut self.bending,
            "temporal" => &mut self.temporal,
            "inextensibility" => &mut self.inextensibility,
            "appearance" => &mut self.appearance,
            "free_space" => &mut self.free_space,
            _ => return None,
        })
    }
}

impl Serialize for TermCosts {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let named = self.named();
        let mut seq = serializer.serialize_seq(Some(named.len()))?;
        for pair in &named {
            seq.serialize_element(pair)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for TermCosts {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<TermCosts, D::Error> {
        struct Pairs;
        impl<'de> Visitor<'de> for Pairs {
            type Value = TermCosts;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a list of [term name, cost] pairs")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<TermCosts, A::Error> {
                let mut costs = TermCosts::default();
                while let Some((name, value)) = seq.next_element::<(String, f64)>()? {
                    let field = costs
                        .field_mut(&name)
                        .ok_or_else(|| serde::de::Error::unknown_variant(&name, &NAMES))?;
                    if field.replace(value).is_some() {
                        return Err(serde::de::Error::custom(format!("term {name} given twice")));
                    }
                }
                Ok(costs)
            }
        }
        deserializer.deserialize_seq(Pairs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::scale::Discretisation;
    use crate::cost::Weights;
    use crate::grid::Grid;

    #[test]
    fn every_term_of_the_full_cost_has_a_field() {
        let disc = Discretisation::new(4, 5, [0.3, 0.2]);
        let grid = Grid::zeros(4, 5);
        let previous = grid.positions.clone();
        let edges = grid.edges();
        let rest = vec![0.05; edges.len()];
        let cost = crate::fit::problem::build_cost(
            &disc,
            &Weights::default(),
            Some(&previous),
            Some((&edges, &rest)),
        );
        let names = cost.names();
        let values: Vec<f64> = (1..=names.len()).map(|k| k as f64).collect();
        let costs = TermCosts::from_named(names.iter().copied(), values.iter().copied()).unwrap();
        let named = costs.named();
        assert_eq!(named.len(), names.len());
        // The report's order is the cost's order.
        for ((n, v), (m, w)) in named.iter().zip(names.iter().zip(&values)) {
            assert_eq!((n, v), (m, w));
        }
        assert_eq!(costs.temporal, Some(4.0));
        assert_eq!(costs.appearance, None);
        assert!(TermCosts::from_named(["elastic"], [1.0]).is_none());
    }

    #[test]
    fn json_is_the_list_of_pairs_and_reads_back() {
        let costs = TermCosts {
            data: Some(0.5),
            boundary: Some(0.25),
            bending: Some(0.125),
            appearance: Some(1e-7),
            ..TermCosts::default()
        };
        let text = serde_json::to_string(&costs).unwrap();
        assert_eq!(
            text,
            r#"[["global",0.5],["boundary",0.25],["bending",0.125],["appearance",1e-7]]"#
        );
        assert_eq!(serde_json::from_str::<TermCosts>(&text).unwrap(), costs);
        assert_eq!(serde_json::to_string(&TermCosts::default()).unwrap(), "[]");
        assert!((costs.total() - 0.8750001).abs() < 1e-12);
        for bad in [r#"[["elastic",1.0]]"#, r#"[["global",1.0],["global",2.0]]"#] {
            assert!(serde_json::from_str::<TermCosts>(bad).is_err(), "{bad}");
        }
    }
}
