//! `drape synth KIND SEQ`.

use anyhow::Result;
use drape::synth::{self, SynthKind, SynthOptions};
use std::path::PathBuf;

/// Options of `drape synth`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// What to generate: flat (rigid motion), bend (isometric bend), wave (stretching cloth),
    /// curl (isometric page curl) or isowave (isometric travelling wave).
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
