//! A generated sequence's options by the long names of `drape synth` (with `-` or `_`), one
//! path for the command line and the Python package: [`from_pairs`] and [`set`].
//!
//! Names: `frames`, `seed`, `clean`, `noise-mm`, `depth-step-mm`, `edge-widening` (pixels),
//! `sensor` (a noise preset: `standard`, `stereo`, `light`, `structured`), `color`,
//! `color-noise`, `color-blur`, `color-gain`, `color-offset`, `no-background`, the scene's
//! `hand`, `second-hand`, `box-mask`, `mask-offset` (`"DX,DY"` pixels or `[dx, dy]`),
//! `mask-inset`, `near-box`, `scene-clouds`, `sparse-cloud`, the conveniences `camera` (`"WxH"`
//! pixels or `[w, h]`: the image size, with
//! the focal length and principal point scaled from the default 640x480 at 525 px, the same
//! field of view), `focal` (pixels, `fx` and `fy`) and `sheet` (`"WxH"` metres or `[w, h]`: the
//! sheet's size, its truth grid keeping the default's 5 mm spacing), the view's `distance`
//! (metres) and `turn` (degrees), and every other field of
//! [`SynthOptions`] by its name (`width`, `fx`, ..., `sheet-width`, `truth-rows`). A colour
//! option without `color` is an error, not ignored.

use super::color::ColorOptions;
use super::SynthOptions;
use crate::error::{DrapeError, Result};
use crate::io::intrinsics::Intrinsics;
use crate::settings::{from_object, replace, to_object};
use serde_json::Value;

/// Noise levels of the simulated depth and colour sensors (`sensor`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sensor {
    /// 1 mm depth noise at 1 m, colour noise 2 levels.
    #[default]
    Standard,
    /// Stereo-like: 3 mm depth noise at 1 m, colour noise 3 levels.
    Stereo,
    /// A low-noise ("light") sensor: 0.5 mm at 1 m, colour noise 1 level.
    Light,
    /// Structured light (a Kinect v1): 1 mm at 1 m on disparity levels 2.9 mm apart at 1 m
    /// ([`SynthOptions::depth_step_mm`]), colour noise 2 levels.
    Structured,
}

impl Sensor {
    /// Depth noise at 1 m (mm) and colour noise (8-bit levels).
    pub fn levels(self) -> (f64, f64) {
        match self {
            Sensor::Standard => (1.0, 2.0),
            Sensor::Stereo => (3.0, 3.0),
            Sensor::Light => (0.5, 1.0),
            Sensor::Structured => (1.0, 2.0),
        }
    }

    /// The spacing of the depth's disparity levels at 1 m, millimetres (0: none).
    pub fn depth_step_mm(self) -> f64 {
        match self {
            Sensor::Structured => 2.9,
            _ => 0.0,
        }
    }

    /// The preset's name (`standard`, `stereo`, `light`).
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Standard => "standard",
            Sensor::Stereo => "stereo",
            Sensor::Light => "light",
            Sensor::Structured => "structured",
        }
    }

    /// The preset named `name`.
    pub fn named(name: &str) -> Option<Sensor> {
        [
            Sensor::Standard,
            Sensor::Stereo,
            Sensor::Light,
            Sensor::Structured,
        ]
        .into_iter()
        .find(|s| s.name() == name)
    }
}

/// Options from `(name, value)` pairs over the defaults (not validated: see
/// [`SynthOptions::validate`]): `color` first, then `sensor` (so that it sets the colour noise
/// too), then `camera` and `sheet`, then the others in order, so that `noise-mm` and
/// `color-noise` override the preset, and `focal` or `fx` the camera's, whatever their place.
pub fn from_pairs<'a>(pairs: impl IntoIterator<Item = (&'a str, Value)>) -> Result<SynthOptions> {
    let rank = |name: &str| match name.replace('_', "-").as_str() {
        "color" => 0,
        "sensor" => 1,
        "camera" | "sheet" => 2,
        _ => 3,
    };
    let mut pairs: Vec<(&str, Value)> = pairs.into_iter().collect();
    pairs.sort_by_key(|(name, _)| rank(name));
    let mut opts = SynthOptions::default();
    for (name, value) in pairs {
        set(&mut opts, name, value)?;
    }
    Ok(opts)
}

/// Sets option `name` (module docs) to `value`. Not validated: see [`SynthOptions::validate`].
/// Order matters here (`sensor` sets the colour noise only when `color` is already on; `color`
/// keeps the colour options set before): [`from_pairs`] orders the presets first.
pub fn set(opts: &mut SynthOptions, name: &str, value: Value) -> Result<()> {
    let cli = name.replace('_', "-");
    let bad = |message: String| DrapeError::OptionValue {
        name: cli.clone(),
        message,
    };
    let flag = |value: &Value| {
        value
            .as_bool()
            .ok_or_else(|| bad(format!("expected true or false, got {value}")))
    };
    match cli.as_str() {
        "sensor" => {
            let sensor = value.as_str().and_then(Sensor::named).ok_or_else(|| {
                bad(format!(
                    "expected standard, stereo, light or structured, got {value}"
                ))
            })?;
            let (depth, color) = sensor.levels();
            opts.depth_noise_mm = depth;
            opts.depth_step_mm = sensor.depth_step_mm();
            if let Some(c) = opts.color.as_mut() {
                c.noise = color;
            }
            return Ok(());
        }
        "color" => {
            opts.color = flag(&value)?.then(|| opts.color.unwrap_or_default());
            return Ok(());
        }
        "clean" => {
            opts.noise = !flag(&value)?;
            return Ok(());
        }
        "no-background" => {
            opts.background = !flag(&value)?;
            return Ok(());
        }
        "camera" => {
            let (w, h) = size::<usize>(&value).map_err(bad)?;
            let default = SynthOptions::default().camera;
            let focal = default.fx * w as f64 / default.width as f64;
            opts.camera = Intrinsics {
                width: w,
                height: h,
                fx: focal,
                fy: focal,
                cx: (w as f64 - 1.0) / 2.0,
                cy: (h as f64 - 1.0) / 2.0,
            };
            return Ok(());
        }
        "focal" => {
            let f = value
                .as_f64()
                .ok_or_else(|| bad(format!("expected a number of pixels, got {value}")))?;
            (opts.camera.fx, opts.camera.fy) = (f, f);
            return Ok(());
        }
        "sheet" => {
            let (w, h) = size::<f64>(&value).map_err(bad)?;
            let default = SynthOptions::default();
            let spacing = default.sheet_width / (default.truth_cols - 1) as f64;
            // Out-of-range sizes are left to `SynthOptions::validate`, which names them.
            let vertices = |len: f64| ((len / spacing).round().clamp(1.0, 1024.0)) as usize + 1;
            (opts.sheet_width, opts.sheet_height) = (w, h);
            (opts.truth_cols, opts.truth_rows) = (vertices(w), vertices(h));
            return Ok(());
        }
        _ => {}
    }
    if let Some(field) = cli.strip_prefix("color-") {
        let Some(color) = opts.color else {
            return Err(bad("needs colour images: set color too".into()));
        };
        let field = match field {
            "gain" => "gain_amplitude",
            "offset" => "offset_amplitude",
            other => other,
        };
        let mut m = to_object(&color);
        if !replace(&mut m, field, &value) {
            return Err(bad("unknown colour option of a generated sequence".into()));
        }
        opts.color = Some(from_object::<ColorOptions>(m).map_err(bad)?);
        return Ok(());
    }
    let field = match cli.as_str() {
        "noise-mm" => "depth_noise_mm".to_string(),
        "edge-widening" => "edge_widening_px".to_string(),
        other => other.replace('-', "_"),
    };
    // `mask-offset` as "DX,DY" (the command line's form) or [dx, dy].
    let value = match (field.as_str(), &value) {
        ("mask_offset", Value::String(text)) => offset(text).map_err(bad)?,
        _ => value,
    };
    let mut m = to_object(opts);
    let scene = matches!(
        field.as_str(),
        "hand"
            | "second_hand"
            | "box_mask"
            | "mask_offset"
            | "mask_inset"
            | "near_box"
            | "scene_clouds"
            | "sparse_cloud"
    );
    let found = if scene {
        match m.get_mut("scene") {
            Some(Value::Object(inner)) => replace(inner, &field, &value),
            _ => false,
        }
    } else {
        field != "scene" && field != "color" && replace(&mut m, &field, &value)
    };
    if !found {
        return Err(bad("unknown option of a generated sequence".into()));
    }
    *opts = from_object(m).map_err(bad)?;
    Ok(())
}

/// A `"DX,DY"` string of two whole numbers of pixels as `[dx, dy]`.
fn offset(text: &str) -> std::result::Result<Value, String> {
    let (a, b) = text
        .split_once(',')
        .ok_or_else(|| format!("'{text}' is not DX,DY, e.g. 3,-2"))?;
    let number = |t: &str| {
        t.trim()
            .parse::<i32>()
            .map_err(|_| format!("bad whole number '{t}' in '{text}'"))
    };
    Ok(serde_json::json!([number(a)?, number(b)?]))
}

/// A `"WxH"` string (or `"WXH"`) or a `[w, h]` array as two numbers.
fn size<T: std::str::FromStr + serde::de::DeserializeOwned>(
    value: &Value,
) -> std::result::Result<(T, T), String> {
    if let Value::String(s) = value {
        let (a, b) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT, e.g. 320x240"))?;
        let number = |t: &str| {
            t.trim()
                .parse::<T>()
                .map_err(|_| format!("bad number '{t}' in '{s}'"))
        };
        return Ok((number(a)?, number(b)?));
    }
    serde_json::from_value::<(T, T)>(value.clone())
        .map_err(|_| format!("expected \"WIDTHxHEIGHT\" or [width, height], got {value}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn every_cli_name_sets_its_field() {
        let o = from_pairs([
            ("clean", json!(true)),
            ("seed", json!(9)),
            ("width", json!(320)),
            ("fx", json!(262.5)),
            ("hand", json!(true)),
            ("second-hand", json!(true)),
            ("box_mask", json!(40)),
            ("near-box", json!(true)),
            ("scene_clouds", json!(true)),
            ("sparse-cloud", json!(1500)),
            ("sheet_width", json!(0.5)),
        ])
        .unwrap();
        assert!(!o.noise && o.seed == 9 && o.sheet_width == 0.5);
        assert_eq!((o.camera.width, o.camera.fx), (320, 262.5));
        assert_eq!(o.camera.height, SynthOptions::default().camera.height);
        let s = o.scene;
        assert!(s.hand && s.second_hand && s.near_box && s.scene_clouds);
        assert_eq!((s.box_mask, s.sparse_cloud), (Some(40), Some(1500)));
        let o = from_pairs([("edge-widening", json!(2))]).unwrap();
        assert_eq!(o.edge_widening_px, 2);
        let o = from_pairs([("mask-offset", json!("3,-2")), ("mask_inset", json!(2))]).unwrap();
        assert_eq!(
            (o.scene.mask_offset, o.scene.mask_inset),
            (Some([3, -2]), Some(2))
        );
        let o = from_pairs([("mask_offset", json!([-1, 4]))]).unwrap();
        assert_eq!(o.scene.mask_offset, Some([-1, 4]));
        for bad in ["3", "3,x", "1.5,2"] {
            let e = from_pairs([("mask-offset", json!(bad))]).unwrap_err();
            assert!(e.to_string().contains("mask-offset"), "{e}");
        }
    }

    #[test]
    fn camera_focal_and_sheet_set_their_fields_whatever_the_order() {
        let o = from_pairs([("focal", json!(300.0)), ("camera", json!("320x240"))]).unwrap();
        let k = o.camera;
        assert_eq!((k.width, k.height, k.fx, k.fy), (320, 240, 300.0, 300.0));
        assert_eq!((k.cx, k.cy), (159.5, 119.5));
        // Without a focal length it scales with the image: the default's field of view.
        let o = from_pairs([("camera", json!([1280, 960]))]).unwrap();
        assert_eq!((o.camera.fx, o.camera.cx), (1050.0, 639.5));
        let o = from_pairs([("fx", json!(400.0)), ("camera", json!("320X240"))]).unwrap();
        assert_eq!((o.camera.fx, o.camera.fy), (400.0, 262.5));
        let o = from_pairs([("sheet", json!("0.16x0.12"))]).unwrap();
        assert_eq!((o.sheet_width, o.sheet_height), (0.16, 0.12));
        assert_eq!((o.truth_cols, o.truth_rows), (33, 25));
        let o = from_pairs([("sheet", json!([0.64, 0.48]))]).unwrap();
        assert_eq!((o.truth_cols, o.truth_rows), (129, 97));
        let o = from_pairs([("distance", json!(1.5)), ("turn", json!(-30))]).unwrap();
        assert_eq!((o.distance, o.turn), (1.5, -30.0));
        for (name, value, message) in [
            ("camera", json!("320"), "is not WIDTHxHEIGHT"),
            (
                "camera",
                json!([320]),
                "expected \"WIDTHxHEIGHT\" or [width, height]",
            ),
            ("sheet", json!("0.1xfoo"), "bad number 'foo'"),
            ("focal", json!("wide"), "expected a number of pixels"),
        ] {
            let e = from_pairs([(name, value)]).unwrap_err().to_string();
            assert!(e.contains(name) && e.contains(message), "{e}");
        }
        // Out of range: the validation names the field.
        let o = from_pairs([("sheet", json!("2x1"))]).unwrap();
        assert!(o
            .validate()
            .unwrap_err()
            .to_string()
            .contains("sheet-width"));
    }

    #[test]
    fn presets_are_overridden_whatever_the_order() {
        // The sensor preset sets both noises, colour given after it or before.
        let o = from_pairs([("sensor", json!("stereo")), ("color", json!(true))]).unwrap();
        assert_eq!((o.depth_noise_mm, o.color.unwrap().noise), (3.0, 3.0));
        let o = from_pairs([
            ("noise_mm", json!(2.0)),
            ("color-noise", json!(0.5)),
            ("sensor", json!("light")),
            ("color", json!(true)),
            ("color_blur", json!(1.5)),
        ])
        .unwrap();
        let c = o.color.unwrap();
        assert_eq!((o.depth_noise_mm, c.noise, c.blur), (2.0, 0.5, 1.5));
        // The structured-light preset puts the depths on disparity levels; the step given
        // before it still wins.
        let o = from_pairs([("sensor", json!("structured"))]).unwrap();
        assert_eq!((o.depth_noise_mm, o.depth_step_mm), (1.0, 2.9));
        let o = from_pairs([
            ("depth_step_mm", json!(4.0)),
            ("sensor", json!("structured")),
        ]);
        assert_eq!(o.unwrap().depth_step_mm, 4.0);
        assert_eq!(from_pairs([]).unwrap().depth_step_mm, 0.0);
    }

    #[test]
    fn bad_names_and_values_name_the_option() {
        let msg = |pairs: Vec<(&str, Value)>| from_pairs(pairs).unwrap_err().to_string();
        assert!(msg(vec![("colour", json!(1))]).contains("colour"));
        assert!(msg(vec![("color-noise", json!(1.0))]).contains("set color too"));
        assert!(msg(vec![("sensor", json!("kinect"))]).contains("stereo"));
        assert!(msg(vec![("hand", json!(3))]).contains("hand"));
        assert!(msg(vec![("scene", json!({}))]).contains("unknown"));
        assert!(msg(vec![("color", json!(true)), ("color-hue", json!(1))]).contains("hue"));
    }
}
