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
    #[arg(long, conflicts_with = "texture_from_color")]
    pub texture: Option<PathBuf>,
    /// Embed the sheet's own look: SEQ/color unwrapped into the grid's texture space (see
    /// `drape render --texture-from-color`), also written to CAPTURE/atlas.png.
    #[arg(long)]
    pub texture_from_color: bool,
    /// Average the atlas over every captured frame instead of taking the first.
    #[arg(long, requires = "texture_from_color")]
    pub atlas_blend: bool,
    /// Atlas width in texels (its height keeps the first mesh's aspect).
    #[arg(long, default_value_t = 1024, requires = "texture_from_color")]
    pub atlas_width: usize,
    /// The captured sequence folder, when the path in report.json does not lead to it.
    #[arg(long, requires = "texture_from_color")]
    pub sequence: Option<PathBuf>,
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
    let mut texture = args.texture.clone();
    if args.texture_from_color {
        let folder = crate::render::open_capture(&args.capture, args.sequence.as_ref())?;
        let path = args.capture.join("atlas.png");
        let atlas = atlas_into(&folder, args.atlas_blend, args.atlas_width, &path)?;
        if !args.quiet {
            println!("{atlas}");
        }
        texture = Some(path);
    }
    let options = GlbOptions {
        fps: args.fps,
        texture,
    };
    // export_glb validates the options before it writes anything.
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

/// Unwraps the capture's colour into an atlas PNG at `path`; returns a line saying so.
pub fn atlas_into(
    folder: &drape::render::folder::CaptureFolder,
    blend: bool,
    width: usize,
    path: &std::path::Path,
) -> Result<String> {
    use drape::render::atlas::{atlas_size, unwrap_color, AtlasSource};
    if !(16..=8192).contains(&width) {
        anyhow::bail!("invalid option atlas-width: {width} is not in 16..=8192");
    }
    let first = folder
        .with_mesh()
        .next()
        .ok_or_else(|| anyhow::anyhow!("the capture has no mesh"))?;
    let (w, h) = atlas_size(&folder.read_mesh(first)?, width);
    let source = if blend {
        AtlasSource::All
    } else {
        AtlasSource::First
    };
    let atlas = unwrap_color(folder, source, w, h)?;
    drape::render::write_png(path, &atlas.image)?;
    Ok(format!(
        "wrote {} ({w}x{h}): colour of {} frame(s), {:.1}% of the texels seen, the rest filled",
        path.display(),
        atlas.frames,
        100.0 * atlas.seen_share
    ))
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
