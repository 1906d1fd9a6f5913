//! `drape synth KIND SEQ`.

use anyhow::Result;
use drape::synth::color::ColorOptions;
use drape::synth::{self, SynthKind, SynthOptions};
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
    /// Noise preset: `standard` (1 mm depth noise at 1 m, colour noise 2 levels), `stereo`
    /// (3 mm, 3 levels) or `light` (a low-noise sensor: 0.5 mm, 1 level).
    #[arg(long, default_value = "standard")]
    pub sensor: SensorPreset,
    /// Also write registered colour images `color/NNNNNN.png` of the printed sheet.
    #[arg(long)]
    pub color: bool,
    /// Colour pixel noise, 8-bit levels (default: the `--sensor` preset's).
    #[arg(long)]
    pub color_noise: Option<f64>,
    /// Gaussian blur of the colour images, pixels of standard deviation.
    #[arg(long, default_value_t = 0.0)]
    pub color_blur: f64,
    /// No wall behind the sheet.
    #[arg(long)]
    pub no_background: bool,
    /// A hand (palm and fingers) in front of the sheet's first corner; the mask leaves it out.
    #[arg(long)]
    pub hand: bool,
    /// The mask is the sheet's bounding box grown by this many pixels.
    #[arg(long, value_name = "PX")]
    pub box_mask: Option<usize>,
    /// A 14 cm box nearer than the sheet.
    #[arg(long)]
    pub near_box: bool,
    /// clouds/ hold the whole scene (wall and objects), without the boundary property.
    #[arg(long)]
    pub scene_clouds: bool,
    /// clouds/ hold about N points of the masked sheet, without the boundary property.
    #[arg(long, value_name = "N")]
    pub sparse_cloud: Option<usize>,
    /// Replace the sequence already in SEQ (its files are deleted first); without it, a folder
    /// holding a sequence is refused.
    #[arg(long)]
    pub force: bool,
}

/// Noise levels of the simulated depth and colour sensors.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorPreset {
    /// 1 mm depth noise at 1 m, colour noise 2 levels.
    Standard,
    /// Stereo-like: 3 mm depth noise at 1 m, colour noise 3 levels.
    Stereo,
    /// A low-noise ("light") sensor: 0.5 mm at 1 m, colour noise 1 level.
    Light,
}

impl SensorPreset {
    /// Depth noise at 1 m (mm) and colour noise (levels).
    pub fn levels(self) -> (f64, f64) {
        match self {
            SensorPreset::Standard => (1.0, 2.0),
            SensorPreset::Stereo => (3.0, 3.0),
            SensorPreset::Light => (0.5, 1.0),
        }
    }
}

impl Args {
    /// The library's options.
    pub fn options(&self) -> SynthOptions {
        let (depth_noise, color_noise) = self.sensor.levels();
        SynthOptions {
            frames: self.frames,
            seed: self.seed,
            noise: !self.clean,
            depth_noise_mm: self.noise_mm.unwrap_or(depth_noise),
            background: !self.no_background,
            color: self.color.then(|| ColorOptions {
                noise: self.color_noise.unwrap_or(color_noise),
                blur: self.color_blur,
                ..ColorOptions::default()
            }),
            scene: synth::scene::Scene {
                hand: self.hand,
                box_mask: self.box_mask,
                near_box: self.near_box,
                scene_clouds: self.scene_clouds,
                sparse_cloud: self.sparse_cloud,
            },
            ..SynthOptions::default()
        }
    }
}

/// Generates and writes the sequence.
pub fn run(args: Args) -> Result<()> {
    let opts = args.options();
    // Generating validates the options, before an existing folder is replaced.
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
