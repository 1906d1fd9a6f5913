//! `drape demo`: the main job on a built-in generated sequence, then its accuracy.

use anyhow::Result;
use drape::synth::SynthKind;
use std::path::PathBuf;

/// Options of `drape demo`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Which generated deformation to capture.
    #[arg(long, default_value = "bend")]
    pub kind: SynthKind,
    /// Number of frames.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Working folder (the sequence goes to DIR/sequence, the capture to DIR/capture; both are
    /// replaced when they exist).
    #[arg(long, default_value = "drape-demo")]
    pub dir: PathBuf,
}

/// Generates, captures, scores.
pub fn run(args: Args) -> Result<()> {
    let seq = args.dir.join("sequence");
    let out = args.dir.join("capture");
    crate::synth::run(crate::synth::Args {
        kind: args.kind,
        sequence: seq.clone(),
        frames: args.frames,
        seed: 1,
        clean: false,
        noise_mm: None,
        depth_step_mm: None,
        edge_widening: None,
        sensor: crate::synth::SensorPreset::Standard,
        color: false,
        color_noise: None,
        color_blur: None,
        no_background: false,
        force: true,
        hand: false,
        second_hand: false,
        box_mask: None,
        mask_offset: None,
        mask_inset: None,
        near_box: false,
        scene_clouds: false,
        sparse_cloud: None,
        camera: None,
        focal: None,
        sheet: None,
        distance: None,
        turn: None,
    })?;
    use clap::Parser;
    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        capture: crate::capture::Args,
    }
    let wrap = Wrap::try_parse_from([
        "drape".as_ref(),
        seq.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--force".as_ref(),
    ])?;
    crate::capture::run(wrap.capture)?;
    crate::evaluate::run(crate::evaluate::Args {
        sequence: seq,
        output: out,
        threshold: 0.005,
        json: None,
    })?;
    Ok(())
}
