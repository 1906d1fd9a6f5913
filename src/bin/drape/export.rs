//! `drape export OUT [--texture PNG] [--fps N]`: the capture as an animated glTF binary.

use anyhow::Result;
use drape::capture::CaptureReport;
use drape::export::{export_glb, GlbOptions, GlbSummary};
use drape::interpolate::Timeline;
use std::path::PathBuf;

/// Options of `drape export`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Capture folder (report.json and frames/NNNNNN.obj, as written by `drape capture`).
    pub capture: PathBuf,
    /// A PNG image laid on the sheet (u along the grid's columns, v along its rows).
    #[arg(long)]
    pub texture: Option<PathBuf>,
    /// Time steps per second of the animation.
    #[arg(long, default_value_t = GlbOptions::default().fps)]
    pub fps: f64,
    /// Output file [default: CAPTURE/sequence.glb].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print nothing (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

/// Writes the GLB and prints what was written.
pub fn run(args: Args) -> Result<()> {
    let options = GlbOptions {
        fps: args.fps,
        texture: args.texture.clone(),
    };
    options.validate()?;
    let (timeline, report) = Timeline::from_capture(&args.capture)?;
    let path = args
        .output
        .clone()
        .unwrap_or_else(|| args.capture.join("sequence.glb"));
    let summary = export_glb(&path, &timeline, &options)?;
    if !args.quiet {
        println!("{}", describe(&summary, &report));
    }
    Ok(())
}

/// A few lines on a written GLB: size, time steps, frame rate, the filled time steps and why.
pub fn describe(s: &GlbSummary, report: &CaptureReport) -> String {
    let mut text = format!(
        "wrote {} ({:.1} kB): {} time steps at {} fps ({:.2} s), {} captured, {} filled",
        s.path.display(),
        s.bytes as f64 / 1e3,
        s.time_steps,
        s.fps,
        s.time_steps as f64 / s.fps,
        s.time_steps - s.filled.len(),
        s.filled.len()
    );
    if !s.filled.is_empty() {
        let reasons: Vec<String> = s
            .filled
            .iter()
            .map(
                |&(step, frame)| match frame.and_then(|f| report.frames.get(f)) {
                    Some(f) => format!("{step} ({:?} frame {})", f.status, f.name).to_lowercase(),
                    None => format!("{step} (gap in the numbering)"),
                },
            )
            .collect();
        text += &format!(" by linear interpolation: {}", reasons.join(", "));
    }
    if !report.complete {
        text += "\nnote: the capture is incomplete (report.json says complete: false)";
    }
    text
}
