//! `drape synth KIND SEQ`.

use anyhow::Result;
use drape::synth::{self, SynthKind, SynthOptions};
use serde_json::{json, Value};
use std::path::PathBuf;

/// Options of `drape synth`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// What to generate: flat (rigid motion), bend (isometric bend), wave (stretching cloth),
    /// curl (isometric page curl), isowave (isometric travelling wave), blanket (a sagging
    /// blanket stretched unevenly, up to 7%) or roll (past half a turn).
    pub kind: SynthKind,
    /// Folder to write (intrinsics.json, depth/, mask/, clouds/, truth/, truth.json).
    pub sequence: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = SynthOptions::default().frames)]
    pub frames: usize,
    /// Seed of the sensor artefacts.
    #[arg(long, default_value_t = SynthOptions::default().seed)]
    pub seed: u64,
    /// Exact depth (quantised to mm) and an exact mask: no noise, holes, outliers or flying pixels.
    #[arg(long)]
    pub clean: bool,
    /// Depth noise at 1 m, millimetres (grows with the square of the depth); default 1, or the
    /// `--sensor` preset's.
    #[arg(long)]
    pub noise_mm: Option<f64>,
    /// Disparity quantisation, as a structured-light sensor's: the depth levels' spacing at 1 m,
    /// millimetres (about 2.9 on a Kinect v1), growing with the square of the depth; default 0
    /// (millimetres only).
    #[arg(long, value_name = "MM")]
    pub depth_step_mm: Option<f64>,
    /// Foreground widening at depth edges, as structured-light and stereo sensors show: the
    /// background within PX pixels of the sheet takes the sheet's depth (the mask stays the
    /// sheet's own); default 0.
    #[arg(long, value_name = "PX")]
    pub edge_widening: Option<usize>,
    /// Noise preset: `standard` (1 mm depth noise at 1 m, colour noise 2 levels), `stereo`
    /// (3 mm, 3 levels), `light` (a low-noise sensor: 0.5 mm, 1 level) or `structured` (a
    /// Kinect v1: 1 mm on disparity levels 2.9 mm apart at 1 m, 2 levels).
    #[arg(long, default_value = "standard")]
    pub sensor: SensorPreset,
    /// Also write registered colour images `color/NNNNNN.png` of the printed sheet.
    #[arg(long)]
    pub color: bool,
    /// Colour pixel noise, 8-bit levels (default: the `--sensor` preset's).
    #[arg(long)]
    pub color_noise: Option<f64>,
    /// Gaussian blur of the colour images, pixels of standard deviation [default: 0].
    #[arg(long)]
    pub color_blur: Option<f64>,
    /// No wall behind the sheet.
    #[arg(long)]
    pub no_background: bool,
    /// A hand (palm and fingers) in front of the sheet's first corner; the mask leaves it out.
    #[arg(long)]
    pub hand: bool,
    /// A second hand, at the other corner of the sheet's first row (with `--hand`: both top
    /// corners held); the mask leaves it out.
    #[arg(long)]
    pub second_hand: bool,
    /// The mask is the sheet's bounding box grown by this many pixels.
    #[arg(long, value_name = "PX")]
    pub box_mask: Option<usize>,
    /// The mask misregistered by DX,DY pixels (as one registered from a colour camera a few
    /// pixels off), e.g. 3,-2.
    #[arg(long, value_name = "DX,DY", allow_hyphen_values = true)]
    pub mask_offset: Option<String>,
    /// The mask eroded by a disk of this many pixels (a segmentation kept clear of the
    /// background).
    #[arg(long, value_name = "PX")]
    pub mask_inset: Option<usize>,
    /// A 14 cm box nearer than the sheet.
    #[arg(long)]
    pub near_box: bool,
    /// clouds/ hold the whole scene (wall and objects), without the boundary property.
    #[arg(long)]
    pub scene_clouds: bool,
    /// clouds/ hold about N points of the masked sheet, without the boundary property.
    #[arg(long, value_name = "N")]
    pub sparse_cloud: Option<usize>,
    /// The simulated camera's image size, WIDTHxHEIGHT pixels (default 640x480). Its focal
    /// length and principal point scale with it (525 px at 640 wide: the same field of view)
    /// unless `--focal` is given.
    #[arg(long, value_name = "WxH")]
    pub camera: Option<String>,
    /// The simulated camera's focal length, pixels (fx = fy; default 525, or scaled with
    /// `--camera`).
    #[arg(long, value_name = "PX")]
    pub focal: Option<f64>,
    /// The sheet's size, WIDTHxHEIGHT metres, the long side first (default 0.32x0.24); its
    /// truth grid keeps a 5 mm spacing.
    #[arg(long, value_name = "WxH")]
    pub sheet: Option<String>,
    /// Distance of the sheet's centre from the camera, metres (default 1; the motion is moved
    /// along the optical axis, and the wall stays at least 0.8 m behind the sheet).
    #[arg(long, value_name = "M")]
    pub distance: Option<f64>,
    /// The motion turned about the optical axis, degrees (default 0; 90 stands the sheet on its
    /// short side).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub turn: Option<f64>,
    /// Replace the sequence already in SEQ (its files are deleted first); without it, a folder
    /// holding a sequence is refused.
    #[arg(long)]
    pub force: bool,
}

/// `--sensor` values (see `drape::synth::named::Sensor`).
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorPreset {
    /// 1 mm depth noise at 1 m, colour noise 2 levels.
    Standard,
    /// Stereo-like: 3 mm depth noise at 1 m, colour noise 3 levels.
    Stereo,
    /// A low-noise ("light") sensor: 0.5 mm at 1 m, colour noise 1 level.
    Light,
    /// Structured light (a Kinect v1): 1 mm at 1 m on disparity levels 2.9 mm apart at 1 m,
    /// colour noise 2 levels.
    Structured,
}

impl From<SensorPreset> for synth::named::Sensor {
    fn from(p: SensorPreset) -> Self {
        match p {
            SensorPreset::Standard => synth::named::Sensor::Standard,
            SensorPreset::Stereo => synth::named::Sensor::Stereo,
            SensorPreset::Light => synth::named::Sensor::Light,
            SensorPreset::Structured => synth::named::Sensor::Structured,
        }
    }
}

impl Args {
    /// The library's options, built by name as the Python package builds them
    /// (`drape::synth::named`): only the flags given are passed.
    pub fn options(&self) -> drape::Result<SynthOptions> {
        let sensor = synth::named::Sensor::from(self.sensor).name();
        let mut pairs: Vec<(&str, Value)> = vec![
            ("frames", json!(self.frames)),
            ("seed", json!(self.seed)),
            ("sensor", json!(sensor)),
        ];
        for (name, on) in [
            ("clean", self.clean),
            ("color", self.color),
            ("no-background", self.no_background),
            ("hand", self.hand),
            ("second-hand", self.second_hand),
            ("near-box", self.near_box),
            ("scene-clouds", self.scene_clouds),
        ] {
            if on {
                pairs.push((name, json!(true)));
            }
        }
        for (name, x) in [
            ("noise-mm", self.noise_mm),
            ("depth-step-mm", self.depth_step_mm),
            ("color-noise", self.color_noise),
            ("color-blur", self.color_blur),
            ("distance", self.distance),
            ("turn", self.turn),
        ] {
            if let Some(x) = x {
                pairs.push((name, crate::capture::number(name, x)?));
            }
        }
        for (name, n) in [
            ("box-mask", self.box_mask),
            ("mask-inset", self.mask_inset),
            ("edge-widening", self.edge_widening),
            ("sparse-cloud", self.sparse_cloud),
        ] {
            if let Some(n) = n {
                pairs.push((name, json!(n)));
            }
        }
        for (name, text) in [
            ("camera", &self.camera),
            ("sheet", &self.sheet),
            ("mask-offset", &self.mask_offset),
        ] {
            if let Some(text) = text {
                pairs.push((name, json!(text)));
            }
        }
        if let Some(f) = self.focal {
            pairs.push(("focal", crate::capture::number("focal", f)?));
        }
        synth::named::from_pairs(pairs)
    }
}

/// Generates and writes the sequence.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options()?;
    // A folder holding a sequence is refused before the work; it is replaced (--force) only
    // once generating (which validates the options) has succeeded.
    if !args.force {
        synth::write::prepare_folder(&args.sequence, false)?;
    }
    let seq = synth::generate(args.kind, &opts)?;
    synth::write::prepare_folder(&args.sequence, args.force)?;
    synth::write(&seq, &args.sequence)?;
    println!(
        "wrote {} frames of '{}' to {}",
        opts.frames,
        args.kind.name(),
        args.sequence.display()
    );
    Ok(())
}
