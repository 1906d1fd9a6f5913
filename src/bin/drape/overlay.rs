//! `drape overlay OUT -o DIR`: every frame's grid wireframe over the input image, with the
//! boundary points marked, to check a capture by eye.

use crate::render::{open_capture, Extras};
use anyhow::{bail, Result};
use drape::render::camera::Camera;
use drape::render::overlay;
use drape::DrapeError;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `drape overlay`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Capture folder written by `drape capture` from range images (report.json and frames/).
    pub capture: PathBuf,
    /// Output folder: one DIR/NNNNNN.png per input frame.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The captured sequence folder, when the path in report.json does not lead to it.
    #[arg(long)]
    pub sequence: Option<PathBuf>,
    /// Contact sheet and GIF.
    #[command(flatten)]
    pub extras: Extras,
    /// Print errors only.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Draws every input frame.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let folder = open_capture(&args.capture, args.sequence.as_ref())?;
    args.extras.prepare()?;
    let seq = folder.open_range_sequence()?;
    if seq.len() != folder.frames.len() {
        bail!(
            "{}: {} frames, but the capture in {} has {}: not the captured sequence? (see --sequence)",
            seq.root.display(),
            seq.len(),
            folder.root.display(),
            folder.frames.len()
        );
    }
    let k = seq.intrinsics.expect("a range sequence has intrinsics");
    let camera = Camera::sensor(&k);
    std::fs::create_dir_all(&args.output).map_err(|e| DrapeError::io(&args.output, e))?;
    let picks = args.extras.sheet_positions(seq.len());
    let results = folder
        .frames
        .par_iter()
        .map(|f| -> Result<_> {
            let input = overlay::input_image(&seq, f.index)?;
            let grid = match f.mesh {
                Some(_) => Some(folder.read_mesh(f)?),
                None => None,
            };
            let (boundary, note) = match seq.load(f.index)? {
                l if l.unusable.is_some() => (Vec::new(), l.unusable),
                l => (l.boundary_pixels, None),
            };
            let image = overlay::overlay(input, grid.as_ref(), &camera, &boundary);
            drape::render::write_png(
                &args
                    .output
                    .join(drape::output_folder::frame_file(f.index, "png")),
                &image,
            )?;
            Ok((args.extras.keep(image, f.index, &picks), note))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut kept = Vec::with_capacity(results.len());
    for (f, (keep, note)) in folder.frames.iter().zip(results) {
        if !args.quiet {
            if f.mesh.is_none() {
                println!(
                    "frame {} ({}): skipped in the capture, input only",
                    f.index, f.name
                );
            }
            if let Some(n) = note {
                println!("frame {} ({}): no boundary points: {n}", f.index, f.name);
            }
        }
        kept.push(keep);
    }
    if !args.quiet {
        println!(
            "drew {} frames ({}x{}) to {} in {:.2} s",
            kept.len(),
            k.width,
            k.height,
            args.output.display(),
            start.elapsed().as_secs_f64()
        );
    }
    args.extras.finish(kept, args.quiet)
}
