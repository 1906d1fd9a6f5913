//! `drape synth KIND SEQ`.

use anyhow::Result;
use drape::synth::{self, SynthKind, SynthOptions};
use std::path::PathBuf;

/// Options of `drape synth`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// What to generate: flat (rigid motion), bend (isometric bend), wave (stretching cloth) or
    /// roll (past half a turn).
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
    /// Depth noise at 1 m, millimetres (grows with the square of the depth).
    #[arg(long, default_value_t = SynthOptions::default().depth_noise_mm)]
    pub noise_mm: f64,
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
}

impl Args {
    /// The library's options.
    pub fn options(&self) -> SynthOptions {
        SynthOptions {
            frames: self.frames,
            seed: self.seed,
            noise: !self.clean,
            depth_noise_mm: self.noise_mm,
            background: !self.no_background,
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
    opts.validate()?;
    let seq = synth::generate(args.kind, &opts)?;
    synth::write(&seq, &args.sequence)?;
    println!(
        "wrote {} frames of '{}' to {}",
        opts.frames,
        args.kind.name(),
        args.sequence.display()
    );
    Ok(())
}
