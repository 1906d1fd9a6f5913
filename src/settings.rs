//! All options of a capture in one value, settable by the command line's long option names.
//!
//! [`Settings`] holds the reading options ([`ReadOptions`]) and the fitting options
//! ([`CaptureOptions`]). [`Settings::set`] takes a name as on the command line (`temporal-weight`,
//! or `temporal_weight` as a Python keyword) and a JSON value, so that a program, the Python
//! package or a configuration file drives drape with the CLI's vocabulary and no per-option code:
//!
//! - `grid` takes `[rows, cols]` or `"15x20"`; `no-mask` and `no-color` set `use_mask` and
//!   `use_color` to their negation; `layout` takes `"auto"`, `"range"` or `"clouds"`; `solver`
//!   (the LM's `linear_solver`) takes `"auto"`, `"cholesky"` or `"multigrid"`.
//! - `material` (`"paper"` or `"cloth"`, [`crate::fit::material`]) replaces the weights and the
//!   colour weight by the preset's; weights set after it override the preset's, and
//!   [`Settings::from_pairs`] applies it first whatever its place, as the command line does.
//! - `NAME-weight` sets field `NAME` of [`crate::cost::Weights`] (`boundary-weight`,
//!   `bending-weight`, `temporal-weight`, `inextensibility-weight`); `color-NAME` sets field
//!   `NAME` of [`crate::cost::appearance::AppearanceOptions`] (`color-weight`,
//!   `color-sample-spacing`, alias `color-spacing`, `color-keyframe-interval`, alias
//!   `color-keyframes`, ...).
//! - Any other name `a-b` sets the field `a_b` of [`ReadOptions`], else of [`CaptureOptions`],
//!   else of [`crate::solver::lm::LmOptions`] (`max-iterations`, `x84-floor`, `stride`, ...).
//!   A field added to one of these structs is settable by its name without code here (fields
//!   are found through their serde form).
//!
//! A value of the wrong type, or an unknown name, is [`DrapeError::OptionValue`]; a value out of
//! range is caught by [`Settings::validate`], the same validation the CLI runs, with the same
//! messages ([`DrapeError::InvalidOption`] names the field as on the command line).

use crate::error::{DrapeError, Result};
use crate::fit::material::Material;
use crate::fit::CaptureOptions;
use crate::io::sequence::ReadOptions;
use serde_json::{Map, Value};

/// Reading and fitting options of a capture.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Settings {
    /// How frames are read and their boundary found.
    pub read: ReadOptions,
    /// How frames are fitted (grid size, weights, solver).
    pub fit: CaptureOptions,
}

impl Settings {
    /// Checks every option; the error names the first broken one as on the command line.
    pub fn validate(&self) -> Result<()> {
        self.read.validate()?;
        self.fit.validate()
    }

    /// Settings from `(name, value)` pairs applied over the defaults (not validated): a
    /// `material` first, so that weights given explicitly override its preset whatever their
    /// place, then the others in order.
    pub fn from_pairs<'a>(pairs: impl IntoIterator<Item = (&'a str, Value)>) -> Result<Settings> {
        let (material, others): (Vec<_>, Vec<_>) = pairs
            .into_iter()
            .partition(|(name, _)| name.replace('_', "-") == "material");
        let mut s = Settings::default();
        for (name, value) in material.into_iter().chain(others) {
            s.set(name, value)?;
        }
        Ok(s)
    }

    /// The reading options a capture uses: `read`, except that colour images are not read when
    /// the colour weight is 0 (they would not be used).
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            use_color: self.read.use_color && self.fit.appearance.weight > 0.0,
            ..self.read
        }
    }

    /// Sets the option `name` (a long option of `drape capture`, with `-` or `_`) to `value`.
    /// The value is not range-checked here: call [`Settings::validate`] once all are set.
    pub fn set(&mut self, name: &str, value: Value) -> Result<()> {
        let cli = name.replace('_', "-");
        let bad = |message: String| DrapeError::OptionValue {
            name: cli.clone(),
            message,
        };
        match cli.as_str() {
            "grid" => {
                let (rows, cols) = parse_grid(&value).map_err(bad)?;
                self.fit.rows = rows;
                self.fit.cols = cols;
                return Ok(());
            }
            "no-mask" | "no-color" => {
                let off = value
                    .as_bool()
                    .ok_or_else(|| bad(format!("expected true or false, got {value}")))?;
                match cli.as_str() {
                    "no-mask" => self.read.use_mask = !off,
                    _ => self.read.use_color = !off,
                }
                return Ok(());
            }
            "material" => {
                let material: Material = serde_json::from_value(value.clone())
                    .map_err(|_| bad(format!("expected \"paper\" or \"cloth\", got {value}")))?;
                (self.fit.weights, self.fit.appearance.weight) = material.weights();
                self.fit.appearance.footprint_boundary = material.footprint_boundary();
                return Ok(());
            }
            _ => {}
        }
        let field = field_name(&cli);
        let value = match (field.as_str(), value) {
            // The CLI spells layouts in lower case; serde spells the variants capitalised.
            ("layout", Value::String(s)) => Value::String(capitalise(&s)),
            (_, v) => v,
        };
        let mut read = to_object(&self.read);
        if replace(&mut read, &field, &value) {
            self.read = from_object(read).map_err(bad)?;
            return Ok(());
        }
        let mut fit = to_object(&self.fit);
        let weight = field.strip_suffix("_weight");
        let color = field.strip_prefix("color_");
        let placed = replace(&mut fit, &field, &value)
            || weight.is_some_and(|w| replace_in(&mut fit, "weights", w, &value))
            || color.is_some_and(|c| replace_in(&mut fit, "appearance", c, &value))
            || replace_in(&mut fit, "lm", &field, &value);
        if placed {
            self.fit = from_object(fit).map_err(bad)?;
            // A bending weight asked for is the one used (`fit::folds`).
            if field == "bending_weight" {
                self.fit.fold_bending = false;
            }
            return Ok(());
        }
        Err(bad(format!(
            "unknown option (known: {})",
            Settings::names().join(", ")
        )))
    }

    /// The current value of option `name` in the form [`Settings::set`] takes; `None` for an
    /// unknown name.
    /// `material` is a preset, not a value kept: `None`.
    pub fn get(&self, name: &str) -> Option<Value> {
        let field = field_name(&name.replace('_', "-"));
        match field.as_str() {
            "grid" => return Some(serde_json::json!([self.fit.rows, self.fit.cols])),
            "no_mask" => return Some(Value::Bool(!self.read.use_mask)),
            "no_color" => return Some(Value::Bool(!self.read.use_color)),
            _ => {}
        }
        let (read, fit) = (to_object(&self.read), to_object(&self.fit));
        let inner = |outer: &str, key: &str| fit.get(outer)?.get(key).cloned();
        let v = read
            .get(&field)
            .cloned()
            .or_else(|| fit.get(&field).cloned())
            .or_else(|| inner("weights", field.strip_suffix("_weight")?))
            .or_else(|| inner("appearance", field.strip_prefix("color_")?))
            .or_else(|| inner("lm", &field))?;
        match (field.as_str(), v) {
            ("layout", Value::String(s)) => Some(Value::String(s.to_lowercase())),
            (_, v) => Some(v),
        }
    }

    /// Every name [`Settings::set`] accepts, in command-line form.
    pub fn names() -> Vec<String> {
        let mut names = ["grid", "no-mask", "no-color", "material"]
            .map(String::from)
            .to_vec();
        let s = Settings::default();
        let read = to_object(&s.read);
        let fit = to_object(&s.fit);
        let cli = |k: &str| k.replace('_', "-");
        names.extend(
            read.keys()
                .filter(|k| !matches!(k.as_str(), "use_mask" | "use_color"))
                .map(|k| cli(k)),
        );
        for (k, v) in &fit {
            match (k.as_str(), v) {
                ("rows" | "cols", _) => {}
                ("weights", Value::Object(w)) => {
                    names.extend(w.keys().map(|k| format!("{}-weight", cli(k))))
                }
                ("appearance", Value::Object(a)) => {
                    names.extend(a.keys().map(|k| format!("color-{}", cli(k))))
                }
                ("lm", Value::Object(lm)) => names.extend(lm.keys().map(|k| match k.as_str() {
                    "linear_solver" => "solver".to_string(),
                    _ => cli(k),
                })),
                _ => names.push(cli(k)),
            }
        }
        names
    }
}

/// The field name (with `_`) of the command-line name `cli` (with `-`), through the command
/// line's aliases: `solver` is the LM's `linear_solver`, `color-spacing` and `color-keyframes`
/// the appearance term's `sample_spacing` and `keyframe_interval`.
fn field_name(cli: &str) -> String {
    match cli {
        "solver" => "linear_solver".to_string(),
        "color-spacing" => "color_sample_spacing".to_string(),
        "color-keyframes" => "color_keyframe_interval".to_string(),
        _ => cli.replace('-', "_"),
    }
}

fn parse_grid(value: &Value) -> std::result::Result<(usize, usize), String> {
    let expected = || format!("expected [rows, cols] or \"ROWSxCOLS\", got {value}");
    match value {
        Value::Array(a) if a.len() == 2 => {
            let n = |v: &Value| v.as_u64().map(|n| n as usize).ok_or_else(expected);
            Ok((n(&a[0])?, n(&a[1])?))
        }
        Value::String(s) => {
            let (r, c) = s.split_once(['x', 'X']).ok_or_else(expected)?;
            let n = |t: &str| t.trim().parse::<usize>().map_err(|_| expected());
            Ok((n(r)?, n(c)?))
        }
        _ => Err(expected()),
    }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f
            .to_uppercase()
            .chain(c.flat_map(|c| c.to_lowercase()))
            .collect(),
        None => String::new(),
    }
}

pub(crate) fn to_object<T: serde::Serialize>(t: &T) -> Map<String, Value> {
    match serde_json::to_value(t) {
        Ok(Value::Object(m)) => m,
        _ => Map::new(),
    }
}

pub(crate) fn from_object<T: serde::de::DeserializeOwned>(
    m: Map<String, Value>,
) -> std::result::Result<T, String> {
    serde_json::from_value(Value::Object(m)).map_err(|e| e.to_string())
}

/// Replaces `m[key]` by `value` when the key exists.
pub(crate) fn replace(m: &mut Map<String, Value>, key: &str, value: &Value) -> bool {
    match m.get_mut(key) {
        Some(slot) => {
            *slot = value.clone();
            true
        }
        None => false,
    }
}

/// Replaces `m[outer][key]` by `value` when both exist.
fn replace_in(m: &mut Map<String, Value>, outer: &str, key: &str, value: &Value) -> bool {
    match m.get_mut(outer) {
        Some(Value::Object(inner)) => replace(inner, key, value),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::sequence::Layout;
    use serde_json::json;

    #[test]
    fn names_reach_every_field() {
        let s = Settings::from_pairs([
            ("grid", json!([12, 17])),
            ("temporal_weight", json!(0.05)),
            ("boundary-weight", json!(2)),
            ("max-iterations", json!(7)),
            ("x84_floor", json!(0.5)),
            ("stride", json!(3)),
            ("max_depth", json!(1.5)),
            ("no_mask", json!(true)),
            ("layout", json!("clouds")),
            ("depth_scale", json!(5000.0)),
        ])
        .unwrap();
        assert_eq!((s.fit.rows, s.fit.cols), (12, 17));
        assert_eq!(s.fit.weights.temporal, 0.05);
        assert_eq!(s.fit.weights.boundary, 2.0);
        assert_eq!(s.fit.lm.max_iterations, 7);
        assert_eq!(s.fit.x84_floor, 0.5);
        assert_eq!(s.read.stride, 3);
        assert_eq!(s.read.max_depth, Some(1.5));
        assert!(!s.read.use_mask);
        assert_eq!(s.read.layout, Layout::Clouds);
        assert_eq!(s.read.depth_scale, 5000.0);
        let grid = Settings::from_pairs([("grid", json!("9x11"))]).unwrap();
        assert_eq!((grid.fit.rows, grid.fit.cols), (9, 11));
        // Every listed name but the preset is read back and accepted with its current value.
        for name in Settings::names().into_iter().filter(|n| n != "material") {
            let mut t = s;
            let v = s
                .get(&name)
                .unwrap_or_else(|| panic!("{name} not readable"));
            t.set(&name, v).unwrap_or_else(|e| panic!("{name}: {e}"));
            if name == "bending-weight" {
                // A bending weight asked for is kept as given (`fit::folds`).
                assert!(s.fit.fold_bending && !t.fit.fold_bending);
                t.fit.fold_bending = true;
            }
            assert_eq!(t, s, "{name}");
        }
    }

    #[test]
    fn material_colour_and_solver_by_name() {
        let s = Settings::from_pairs([
            ("inextensibility-weight", json!(2.0)),
            ("material", json!("cloth")),
            ("color_spacing", json!(3.0)),
            ("no-color", json!(true)),
            ("solver", json!("multigrid")),
        ])
        .unwrap();
        // The preset first: the explicit weight overrides it, the colour weight is the preset's.
        let (cloth, color) = Material::Cloth.weights();
        assert_eq!(s.fit.weights.inextensibility, 2.0);
        assert_eq!(s.fit.weights.boundary, cloth.boundary);
        assert_eq!(s.fit.appearance.weight, color);
        assert_eq!(s.fit.appearance.sample_spacing, 3.0);
        assert!(!s.read.use_color);
        assert_eq!(
            s.fit.lm.linear_solver,
            crate::solver::linear::LinearSolverKind::Multigrid
        );
        assert_eq!(s.get("solver"), Some(json!("multigrid")));
        assert_eq!(s.get("color-spacing"), Some(json!(3.0)));
        // The cloth preset uses the plain boundary with colour; the name sets it back.
        assert!(!s.fit.appearance.footprint_boundary);
        assert!(Settings::default().fit.appearance.footprint_boundary);
        let mut f = s;
        f.set("color-footprint-boundary", json!(true)).unwrap();
        assert!(f.fit.appearance.footprint_boundary);
        let e = Settings::default()
            .set("material", json!("rubber"))
            .unwrap_err();
        assert!(e.to_string().contains("cloth"), "{e}");
        // No colour images are read with a zero colour weight.
        let mut t = Settings::default();
        assert!(t.read_options().use_color);
        t.set("color-weight", json!(0.0)).unwrap();
        assert!(!t.read_options().use_color);
    }

    #[test]
    fn bad_names_and_values_name_the_option() {
        let mut s = Settings::default();
        let e = s.set("temporal_wieght", json!(1.0)).unwrap_err();
        assert!(e.to_string().contains("temporal-wieght") && e.to_string().contains("unknown"));
        let e = s.set("stride", json!(2.5)).unwrap_err();
        assert!(e.to_string().starts_with("invalid option stride:"), "{e}");
        let e = s.set("grid", json!("15-20")).unwrap_err();
        assert!(e.to_string().contains("ROWSxCOLS"), "{e}");
        // Out of range is the validation's message, shared with the CLI.
        s.set("depth-scale", json!(-1.0)).unwrap();
        let e = s.validate().unwrap_err();
        assert!(matches!(
            e,
            DrapeError::InvalidOption {
                field: "depth-scale",
                ..
            }
        ));
    }
}
