//! `drape render OUT --texture IMAGE -o DIR`: the textured surface of every frame as a PNG, and
//! the contact sheet and GIF options shared with `drape overlay`.

use anyhow::{bail, Context, Result};
use drape::render::folder::CaptureFolder;
use drape::render::texture::Texture;
use drape::render::view::{View, DEFAULT_FOV_DEG};
use drape::render::{self, gif, glob, sheet, RenderOptions};
use image::RgbImage;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `drape render`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Capture folder written by `drape capture` (report.json and frames/).
    pub capture: PathBuf,
    /// Output folder: one DIR/NNNNNN.png per frame with a mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Texture image (PNG or GIF) laid on every frame; u runs along the grid's columns, v along
    /// its rows, grid vertex (0, 0) at the image's top-left.
    #[arg(long, conflicts_with_all = ["video", "checker", "texture_from_color"], required_unless_present_any = ["video", "checker", "texture_from_color"])]
    pub texture: Option<PathBuf>,
    /// The sheet's own look: SEQ/color unwrapped into the grid's texture space (an atlas from
    /// the first frame, or averaged over all frames with --atlas-blend; also written to
    /// DIR/atlas.png).
    #[arg(long, conflicts_with_all = ["video", "checker"])]
    pub texture_from_color: bool,
    /// Average the atlas over every captured frame instead of taking the first.
    #[arg(long, requires = "texture_from_color")]
    pub atlas_blend: bool,
    /// Atlas width in texels (its height keeps the first mesh's aspect).
    #[arg(long, default_value_t = 1024, requires = "texture_from_color")]
    pub atlas_width: usize,
    /// Image sequence laid on the sheet, frame k on mesh k, looping when shorter: a file
    /// pattern with * and ? in the file name ('movie/*.png', quoted) or a folder.
    #[arg(long, conflicts_with = "checker")]
    pub video: Option<String>,
    /// Use the built-in coloured checkerboard as the texture.
    #[arg(long)]
    pub checker: bool,
    /// Viewpoint: 'sensor', 'orbit:AZIMUTH,ELEVATION,DISTANCE' (degrees, degrees, metres,
    /// around the first mesh's centre) or 'lookat:EX,EY,EZ,TX,TY,TZ' (sensor frame, y down).
    #[arg(long, default_value = "sensor", value_parser = parse_view)]
    pub view: View,
    /// Image size WIDTHxHEIGHT (default: the sensor's; 640x480 without one).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(usize, usize)>,
    /// Vertical field of view of orbit and look-at views, degrees (default 50).
    #[arg(long)]
    pub fov: Option<f64>,
    /// Background colour R,G,B (0-255).
    #[arg(long, default_value = "40,40,40", value_parser = parse_background)]
    pub background: [u8; 3],
    /// Samples per pixel along each axis (1-4): 2 smooths the edges.
    #[arg(long, default_value_t = RenderOptions::default().supersample)]
    pub supersample: usize,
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

/// Contact sheet and animated GIF, for `render` and `overlay`.
#[derive(clap::Args, Debug, Clone)]
pub struct Extras {
    /// Also write a contact sheet: evenly spaced frames in one PNG.
    #[arg(long, value_name = "FILE.png")]
    pub contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet.
    #[arg(long, default_value_t = sheet::SheetOptions::default().frames)]
    pub sheet_frames: usize,
    /// Also write an animated GIF of all frames, scaled down to --gif-width.
    #[arg(long, value_name = "FILE.gif")]
    pub gif: Option<PathBuf>,
    /// Frame rate of the GIF, frames per second.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Widest GIF frame, pixels.
    #[arg(long, default_value_t = gif::DEFAULT_GIF_WIDTH)]
    pub gif_width: u32,
    /// Widest contact-sheet tile, pixels (larger frames are scaled down).
    #[arg(long, default_value_t = sheet::SheetOptions::default().tile_width)]
    pub tile_width: u32,
}

fn parse_view(s: &str) -> std::result::Result<View, String> {
    s.parse::<View>().map_err(|e| e.to_string())
}

fn parse_background(s: &str) -> std::result::Result<[u8; 3], String> {
    render::parse_rgb(s, "background").map_err(|e| e.to_string())
}

fn parse_size(s: &str) -> std::result::Result<(usize, usize), String> {
    let bad = || format!("'{s}' is not WIDTHxHEIGHT in pixels, e.g. 640x480");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w = w.trim().parse::<usize>().map_err(|_| bad())?;
    let h = h.trim().parse::<usize>().map_err(|_| bad())?;
    if !(1..=1 << 15).contains(&w) || !(1..=1 << 15).contains(&h) {
        return Err(format!("'{s}': width and height must be in 1..=32768"));
    }
    Ok((w, h))
}

/// What one frame's job hands back: the contact-sheet tile and the GIF frame it was asked for.
pub struct Kept {
    /// Full-size image, for frames on the contact sheet.
    pub tile: Option<RgbImage>,
    /// Scaled-down image, when a GIF is asked for.
    pub gif_frame: Option<RgbImage>,
}

impl Extras {
    /// Checks the options before any work is done; creates the folders of the output files.
    pub fn prepare(&self) -> Result<()> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            bail!("invalid option fps: {} must be a positive number", self.fps);
        }
        if self.sheet_frames == 0 {
            bail!("invalid option sheet-frames: must be at least 1");
        }
        if self.tile_width < 8 {
            bail!(
                "invalid option tile-width: {} px is below 8 px",
                self.tile_width
            );
        }
        if self.gif_width < 8 {
            bail!(
                "invalid option gif-width: {} px is below 8 px",
                self.gif_width
            );
        }
        for p in [&self.contact_sheet, &self.gif].into_iter().flatten() {
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
        }
        Ok(())
    }

    /// Positions (among `count` images) that go on the contact sheet.
    pub fn sheet_positions(&self, count: usize) -> Vec<usize> {
        match self.contact_sheet {
            Some(_) => sheet::evenly_spaced(count, self.sheet_frames),
            None => Vec::new(),
        }
    }

    /// Keeps what the contact sheet and the GIF need of the image at `position`.
    pub fn keep(&self, image: RgbImage, position: usize, sheet_positions: &[usize]) -> Kept {
        Kept {
            gif_frame: self
                .gif
                .as_ref()
                .map(|_| sheet::fit_width(&image, self.gif_width)),
            tile: sheet_positions.contains(&position).then_some(image),
        }
    }

    /// Writes the contact sheet and the GIF from the frames' kept images, in order.
    pub fn finish(&self, kept: Vec<Kept>, quiet: bool) -> Result<()> {
        let (mut tiles, mut frames) = (Vec::new(), Vec::new());
        for k in kept {
            tiles.extend(k.tile);
            frames.extend(k.gif_frame);
        }
        if let Some(path) = &self.contact_sheet {
            let opts = sheet::SheetOptions {
                tile_width: self.tile_width,
                ..Default::default()
            };
            let image = sheet::contact_sheet(&tiles, &opts);
            render::write_png_compact(path, &image)?;
            if !quiet {
                let ((w, h), n) = (image.dimensions(), tiles.len());
                let frames = if n == 1 { "frame" } else { "frames" };
                println!("contact sheet {} ({n} {frames}, {w}x{h})", path.display());
            }
        }
        if let Some(path) = &self.gif {
            gif::write_gif(path, &frames, self.fps, self.gif_width)?;
            if !quiet {
                let (w, h) = frames.first().map_or((0, 0), |f| f.dimensions());
                let fps = 100.0 / gif::delay_centiseconds(self.fps) as f64;
                println!(
                    "gif {} ({} frames, {w}x{h}, {fps:.3} fps)",
                    path.display(),
                    frames.len()
                );
            }
        }
        Ok(())
    }
}

/// Opens the capture folder, with the sequence path overridden when asked.
pub fn open_capture(capture: &Path, sequence: Option<&PathBuf>) -> Result<CaptureFolder> {
    let mut folder = CaptureFolder::open(capture)?;
    if let Some(s) = sequence {
        folder.sequence = s.clone();
    }
    Ok(folder)
}

/// The texture of every frame: one image, or an image sequence (loaded frame by frame).
enum Textures {
    One(Texture),
    Video(Vec<PathBuf>),
}

impl Textures {
    fn for_frame(&self, index: usize) -> Result<std::borrow::Cow<'_, Texture>> {
        use std::borrow::Cow;
        match self {
            Textures::One(t) => Ok(Cow::Borrowed(t)),
            Textures::Video(files) => Ok(Cow::Owned(Texture::load(&files[index % files.len()])?)),
        }
    }
}

/// Renders every frame with a mesh.
pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let folder = open_capture(&args.capture, args.sequence.as_ref())?;
    args.extras.prepare()?;
    let options = RenderOptions {
        background: args.background,
        supersample: args.supersample,
        ..RenderOptions::default()
    };
    options.validate()?;
    let textures = if let Some(p) = &args.texture {
        Textures::One(Texture::load(p)?)
    } else if args.texture_from_color {
        std::fs::create_dir_all(&args.output)
            .with_context(|| format!("creating {}", args.output.display()))?;
        let path = args.output.join("atlas.png");
        let atlas = crate::export::atlas_into(&folder, args.atlas_blend, args.atlas_width, &path)?;
        if !args.quiet {
            println!("{atlas}");
        }
        Textures::One(Texture::load(&path)?)
    } else if let Some(pattern) = &args.video {
        let files = glob::expand(pattern)?;
        Texture::load(&files[0])?;
        Textures::Video(files)
    } else {
        Textures::One(Texture::checkerboard(800, 600, 8, 6))
    };
    let frames: Vec<_> = folder.with_mesh().cloned().collect();
    let first = folder.read_mesh(&frames[0])?;
    let centre = mean(&first.positions);
    let options = RenderOptions {
        flip_normals: !drape::render::shade::normals_face(&first, [0.0; 3]),
        ..options
    };
    let intrinsics = match args.view {
        View::Sensor => Some(folder.intrinsics()?),
        _ => folder.intrinsics().ok(),
    };
    let camera = match args.view {
        View::Sensor => {
            if args.fov.is_some() {
                bail!("invalid option fov: the sensor view has the sensor's field of view; use it with --view orbit:... or lookat:...");
            }
            let k = intrinsics.expect("loaded above");
            let k = args.size.map_or(k, |s| k.resized(s.0, s.1));
            drape::render::camera::Camera::sensor(&k)
        }
        v => v.camera(
            intrinsics.as_ref(),
            centre,
            args.size,
            args.fov.unwrap_or(DEFAULT_FOV_DEG),
        )?,
    };
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("creating {}", args.output.display()))?;
    if !args.quiet {
        for f in folder.frames.iter().filter(|f| f.mesh.is_none()) {
            println!(
                "frame {} ({}): skipped in the capture, no mesh: not rendered",
                f.index, f.name
            );
        }
    }
    let picks = args.extras.sheet_positions(frames.len());
    let kept = frames
        .par_iter()
        .enumerate()
        .map(|(pos, f)| -> Result<Kept> {
            let grid = if pos == 0 {
                first.clone()
            } else {
                folder.read_mesh(f)?
            };
            let texture = textures.for_frame(f.index)?;
            let image = render::render(&grid, &camera, &texture, &options);
            render::write_png(
                &args
                    .output
                    .join(drape::output_folder::frame_file(f.index, "png")),
                &image,
            )?;
            Ok(args.extras.keep(image, pos, &picks))
        })
        .collect::<Result<Vec<_>>>()?;
    let seconds = start.elapsed().as_secs_f64();
    if !args.quiet {
        println!(
            "rendered {} frames ({}x{}) to {} in {seconds:.2} s",
            frames.len(),
            camera.intrinsics.width,
            camera.intrinsics.height,
            args.output.display()
        );
    }
    args.extras.finish(kept, args.quiet)
}

fn mean(points: &[[f64; 3]]) -> [f64; 3] {
    let n = points.len().max(1) as f64;
    let mut s = [0.0; 3];
    for p in points {
        for k in 0..3 {
            s[k] += p[k] / n;
        }
    }
    s
}
