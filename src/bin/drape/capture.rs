//! `drape capture SEQ -o OUT`.

use anyhow::{Context, Result};
use drape::capture::{self, CaptureReport, FrameSink, ObjWriter};
use drape::cost::appearance::AppearanceOptions;
use drape::export::sinks::{GlbWriter, PlyMeshWriter, RegisteredWriter};
use drape::export::GlbOptions;
use drape::fit::FrameStatus;
use drape::io::sequence::{ReadOptions, Sequence};
use drape::output_folder::{OutputFolder, Reuse};
use drape::solver::lm::LmOptions;
use drape::Settings;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Options of `drape capture`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Sequence folder: intrinsics.json + depth/*.png (+ mask/*.png), or clouds/*.ply.
    pub sequence: PathBuf,
    /// Output folder (frames/NNNNNN.obj and report.json are written there).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Grid size ROWSxCOLS; rows run along the sheet's short side.
    #[arg(long, default_value = "15x20", value_parser = parse_grid)]
    pub grid: (usize, usize),
    /// Which layout to read when both exist.
    #[arg(long, value_enum, default_value_t = LayoutArg::Auto)]
    pub layout: LayoutArg,
    /// Depth units per metre, as in Open3D (1000 = millimetres).
    #[arg(long, default_value_t = ReadOptions::default().depth_scale)]
    pub depth_scale: f64,
    /// Ignore SEQ/mask even when present.
    #[arg(long)]
    pub no_mask: bool,
    /// Range images: keep the raw depths even when the measured depth noise is above 1.5 mm (by
    /// default interior depths are then averaged over 3x3 or 5x5 pixels and boundary depths
    /// taken from local planes).
    #[arg(long)]
    pub no_depth_smoothing: bool,
    /// Range images: average the interior depths over at least (2N+1)x(2N+1) pixels (N = 1 or
    /// 2) whatever the measured noise; 0, the default, averages only above 1.5 mm of noise. At
    /// 1 mm of noise, 1 lowers the RMS to the surface by 18-42 % on the generated sequences
    /// (with `--boundary-weight 2`, the mean drift too; README, "Depth noise").
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        conflicts_with = "no_depth_smoothing"
    )]
    pub min_smoothing_radius: usize,
    /// Keep every N-th pixel (in x and y) as a non-boundary data point; lowered on a frame
    /// whose sheet would keep fewer than 2,500 such points (a small or distant sheet, a
    /// low-resolution sensor).
    #[arg(long, default_value_t = ReadOptions::default().stride)]
    pub stride: usize,
    /// Ignore depths farther than this, metres (clouds: z in the file's units).
    #[arg(long)]
    pub max_depth: Option<f64>,
    /// Ignore depths nearer than this, metres (clouds: z in the file's units).
    #[arg(long)]
    pub min_depth: Option<f64>,
    /// Range images: use only pixels x0 <= u < x1, y0 <= v < y1.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_roi)]
    pub roi: Option<[usize; 4]>,
    /// Neighbouring depths z1, z2 belong to one surface when |z1 - z2| <= ratio * min(z1, z2).
    #[arg(long, default_value_t = ReadOptions::default().jump_ratio)]
    pub jump_ratio: f64,
    /// Weight preset: paper (stiff; the default) or cloth (stretches: lower inextensibility,
    /// and with colour the plain boundary term). Weights given explicitly override the preset's.
    #[arg(long, value_enum, default_value_t = MaterialArg::Paper)]
    pub material: MaterialArg,
    /// lambda_b, weight of the boundary attraction [default: 1.5].
    #[arg(long)]
    pub boundary_weight: Option<f64>,
    /// lambda_s, weight of the bending energy [default: 1].
    #[arg(long)]
    pub bending_weight: Option<f64>,
    /// lambda_t, weight of the temporal smoothness [default: 0.01].
    #[arg(long)]
    pub temporal_weight: Option<f64>,
    /// lambda_x, weight of the inextensibility [default: 10, cloth 0.3].
    #[arg(long)]
    pub inextensibility_weight: Option<f64>,
    /// lambda_c, weight of the appearance term on frames with SEQ/color images [default: the
    /// preset's, see README].
    #[arg(long)]
    pub color_weight: Option<f64>,
    /// Distance between the appearance term's samples in the reference frame, pixels.
    #[arg(long, default_value_t = AppearanceOptions::default().sample_spacing)]
    pub color_spacing: f64,
    /// Frames between the appearance reference's keyframes, at which the cells it no longer
    /// explains are sampled anew (0: never; the reference stays the first frame's).
    #[arg(long, default_value_t = AppearanceOptions::default().keyframe_interval)]
    pub color_keyframes: usize,
    /// Ignore SEQ/color even when present (no appearance term).
    #[arg(long)]
    pub no_color: bool,
    /// Maximum Levenberg-Marquardt steps per frame.
    #[arg(long, default_value_t = LmOptions::default().max_iterations)]
    pub max_iterations: usize,
    /// Linear solver of each LM step: auto (Cholesky under 700 vertices, multigrid from
    /// there on), cholesky (exact, the reference), multigrid (CG with a multigrid V-cycle).
    #[arg(long, value_enum, default_value_t = SolverArg::Auto)]
    pub solver: SolverArg,
    /// Dense grids (700 vertices or more) first fitted on a coarse grid of the same sheet:
    /// auto (the default) or off (every LM step on the grid itself). See README, Speed.
    #[arg(long, value_enum, default_value_t = CoarseToFineArg::Auto)]
    pub coarse_to_fine: CoarseToFineArg,
    /// First frame's placement: grown (the default: the paper's plane grid grown out to the
    /// data's boundary along the surface, for a bent first frame; a flat one gives the plane's
    /// result) or plane (the paper's robust plane and its rectangle). See README, "The choices
    /// the paper leaves open".
    #[arg(long, value_enum, default_value_t = PlacementArg::Grown)]
    pub placement: PlacementArg,
    /// No progress bar and no summary (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Continue an interrupted capture into the same OUT after its last complete frame (same
    /// sequence and options needed); into a folder without a capture it starts from the first
    /// frame.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace the capture already in OUT (its frames, meshes, report and checkpoint are
    /// deleted first); without it, a folder holding a capture is refused.
    #[arg(long)]
    pub force: bool,
    /// Stop at the first frame that cannot be read (default: record it as carried and go on).
    #[arg(long)]
    pub strict: bool,
    /// Also write OUT/sequence.glb: the sequence as an animated glTF binary at 25 fps (see
    /// `drape export` for a texture or another frame rate).
    #[arg(long)]
    pub glb: bool,
    /// Also write OUT/meshes/NNNNNN.ply: meshes with per-vertex inlier flag, distance, stretch.
    #[arg(long)]
    pub ply: bool,
    /// Also write OUT/registered/NNNNNN.ply: every data point with its (u, v) on the sheet.
    #[arg(long)]
    pub registered: bool,
}

/// `--material` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum MaterialArg {
    /// Stiff sheets: lambda_x 10; with colour, the boundary weighted by the pixel footprint.
    Paper,
    /// Stretching cloth: lambda_x 0.3; with colour, the plain boundary term.
    Cloth,
}

/// `--solver` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum SolverArg {
    /// Cholesky on small grids, multigrid on dense ones.
    Auto,
    /// Sparse Cholesky.
    Cholesky,
    /// Multigrid-preconditioned CG.
    Multigrid,
}

/// `--coarse-to-fine` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum CoarseToFineArg {
    /// Coarse-to-fine from 700 vertices on.
    Auto,
    /// Every LM step on the grid itself.
    Off,
}

/// `--placement` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum PlacementArg {
    /// The robust plane's rectangle, one size-measuring fit.
    Plane,
    /// Grown out to the data's boundary along the surface.
    Grown,
}

/// `--layout` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum LayoutArg {
    /// Range images when SEQ/depth exists, else clouds.
    Auto,
    /// SEQ/depth/*.png with SEQ/intrinsics.json.
    Range,
    /// SEQ/clouds/*.ply.
    Clouds,
}

fn parse_roi(s: &str) -> std::result::Result<[usize; 4], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || format!("'{s}' is not x0,y0,x1,y1 (four pixel coordinates)");
    if parts.len() != 4 {
        return Err(bad());
    }
    let mut out = [0usize; 4];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p.parse().map_err(|_| bad())?;
    }
    Ok(out)
}

fn parse_grid(s: &str) -> std::result::Result<(usize, usize), String> {
    let (r, c) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not ROWSxCOLS, e.g. 15x20"))?;
    let r = r
        .trim()
        .parse::<usize>()
        .map_err(|_| format!("bad row count in '{s}'"))?;
    let c = c
        .trim()
        .parse::<usize>()
        .map_err(|_| format!("bad column count in '{s}'"))?;
    Ok((r, c))
}

impl Args {
    /// The library's settings from the flags, each set by its long name through
    /// [`Settings::from_pairs`] (the preset first, then the weights given explicitly), so that
    /// the names, the presets and the validation are the library's.
    pub fn settings(&self) -> drape::Result<Settings> {
        let (rows, cols) = self.grid;
        let options = [
            ("grid", json!([rows, cols])),
            ("layout", choice(self.layout)),
            ("depth-scale", number("depth-scale", self.depth_scale)?),
            ("no-mask", json!(self.no_mask)),
            ("depth-smoothing", json!(!self.no_depth_smoothing)),
            ("min-smoothing-radius", json!(self.min_smoothing_radius)),
            ("stride", json!(self.stride)),
            ("max-depth", optional("max-depth", self.max_depth)?),
            ("min-depth", optional("min-depth", self.min_depth)?),
            ("roi", json!(self.roi)),
            ("jump-ratio", number("jump-ratio", self.jump_ratio)?),
            ("material", choice(self.material)),
            (
                "color-spacing",
                number("color-spacing", self.color_spacing)?,
            ),
            ("color-keyframes", json!(self.color_keyframes)),
            ("no-color", json!(self.no_color)),
            ("max-iterations", json!(self.max_iterations)),
            ("solver", choice(self.solver)),
            ("coarse-to-fine", choice(self.coarse_to_fine)),
            ("placement", choice(self.placement)),
        ];
        let mut weights = Vec::new();
        for (name, weight) in [
            ("boundary-weight", self.boundary_weight),
            ("bending-weight", self.bending_weight),
            ("temporal-weight", self.temporal_weight),
            ("inextensibility-weight", self.inextensibility_weight),
            ("color-weight", self.color_weight),
        ] {
            if let Some(w) = weight {
                weights.push((name, number(name, w)?));
            }
        }
        Settings::from_pairs(options.into_iter().chain(weights))
    }
}

/// A `--flag VALUE` choice as the library names it: the flag's own value name.
fn choice(value: impl clap::ValueEnum) -> Value {
    let name = value.to_possible_value().map(|v| v.get_name().to_string());
    Value::String(name.unwrap_or_default())
}

/// A number flag as JSON, which has no NaN or infinity: those are refused here, naming the flag.
pub fn number(name: &str, x: f64) -> drape::Result<Value> {
    if x.is_finite() {
        return Ok(json!(x));
    }
    Err(drape::DrapeError::OptionValue {
        name: name.to_string(),
        message: format!("must be a finite number, got {x}"),
    })
}

fn optional(name: &str, x: Option<f64>) -> drape::Result<Value> {
    x.map_or(Ok(Value::Null), |x| number(name, x))
}

/// Runs a capture and prints the summary; returns the report.
pub fn run(args: Args) -> Result<CaptureReport> {
    let settings = args.settings()?;
    // Each validates its own options, before the output folder is touched.
    let tracker = drape::fit::Tracker::new(settings.fit)?;
    let seq = Sequence::open(&args.sequence, settings.read_options())?;
    let folder = OutputFolder::new(&args.output);
    folder.prepare(match (args.force, args.resume) {
        (true, _) => Reuse::Replace,
        (_, true) => Reuse::Resume,
        _ => Reuse::Refuse,
    })?;
    if args.resume {
        folder.check_resumed_outputs(
            seq.len(),
            &[
                (folder.meshes_dir(), "--ply", args.ply),
                (folder.registered_dir(), "--registered", args.registered),
            ],
        )?;
    }
    let frames_dir = folder.frames_dir();
    let mut objs = ObjWriter::new(&frames_dir)?;
    let mut meshes = args
        .ply
        .then(|| PlyMeshWriter::new(&folder.meshes_dir()))
        .transpose()?;
    let mut registered = args
        .registered
        .then(|| RegisteredWriter::new(&folder.registered_dir()))
        .transpose()?;
    let glb_path = folder.glb();
    let mut glb = args
        .glb
        .then(|| GlbWriter::new(&glb_path, GlbOptions::default()))
        .transpose()?
        .map(|w| w.with_frames_dir(&frames_dir));
    let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut objs];
    if let Some(s) = meshes.as_mut() {
        sinks.push(s);
    }
    if let Some(s) = registered.as_mut() {
        sinks.push(s);
    }
    if let Some(s) = glb.as_mut() {
        sinks.push(s);
    }
    // The bar is drawn only on a terminal; frame reasons go to stderr in every case.
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(seq.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} capture [{bar:30}] {pos}/{len} frames {per_sec} eta {eta} {msg}",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let mut progress = |s: &drape::fit::FrameSummary| {
        if s.status != FrameStatus::Fitted {
            let line = format!(
                "frame {} ({}): {:?}: {}",
                s.index,
                s.name,
                s.status,
                s.reason.as_deref().unwrap_or("")
            );
            bar.suspend(|| eprintln!("{line}"));
        }
        bar.inc(1);
    };
    let run = capture::RunOptions {
        checkpoint: Some(capture::Checkpoint {
            dir: &args.output,
            resume: args.resume,
        }),
        strict: args.strict,
    };
    let outcome = capture::run_with(&seq, tracker, &mut sinks, &mut progress, run);
    bar.finish_and_clear();
    let report_path = folder.report();
    let report = match outcome {
        Ok(r) => r,
        Err(capture::Stopped {
            error,
            untouched: true,
            ..
        }) => {
            return Err(error)
                .with_context(|| format!("not resumed, {} left as it was", args.output.display()));
        }
        Err(capture::Stopped { error, report, .. }) => {
            capture::write_report(&report_path, &report)?;
            return Err(error).with_context(|| {
                format!(
                    "capture stopped after {} frames (partial report in {})",
                    report.frames.len(),
                    report_path.display()
                )
            });
        }
    };
    capture::write_report(&report_path, &report)?;
    for w in report
        .warnings
        .iter()
        .cloned()
        .chain(crate::capture_summary::warnings(&report))
    {
        eprintln!("warning: {w}");
    }
    if !args.quiet {
        print_summary(&report, &args);
        for (on, dir) in [(args.ply, "meshes"), (args.registered, "registered")] {
            if on {
                println!("               {}", args.output.join(dir).display());
            }
        }
        if let Some(g) = glb.as_ref().and_then(|g| g.summary.as_ref()) {
            println!("  {}", crate::export::describe(g, &report));
        }
    }
    if report.totals.fitted == 0 {
        const SHOWN: usize = 5;
        let mut reasons = String::new();
        for f in report.frames.iter().take(SHOWN) {
            let why = f.reason.as_deref().unwrap_or("no reason recorded");
            reasons += &format!("\n  frame {} ({}): {why}", f.index, f.name);
        }
        if report.frames.len() > SHOWN {
            reasons += &format!("\n  ... {} more", report.frames.len() - SHOWN);
        }
        anyhow::bail!(
            "no frame of {} could be fitted (reasons per frame in {}); the first:{reasons}",
            args.sequence.display(),
            report_path.display()
        );
    }
    Ok(report)
}

fn print_summary(r: &CaptureReport, args: &Args) {
    let t = &r.totals;
    let ms = |s: f64| s * 1e3;
    println!(
        "drape capture: {} ({} layout), grid {}x{}",
        r.sequence.display(),
        r.layout,
        r.options.rows,
        r.options.cols
    );
    println!(
        "  frames       {} fitted, {} carried, {} skipped of {}",
        t.fitted, t.carried, t.skipped, t.frames
    );
    println!(
        "  LM steps     {:.1} per frame; inner-vertex inliers {:.1}%",
        t.mean_iterations,
        100.0 * t.mean_inlier_share
    );
    for line in crate::capture_summary::quality_lines(r) {
        println!("  {line}");
    }
    let m = &t.mean_times;
    // The appearance stage (the colour term's per-frame set-up) only when it ran.
    let appearance = if m.appearance > 0.0 {
        format!(" + appearance {:.2}", ms(m.appearance))
    } else {
        String::new()
    };
    println!(
        "  ms per frame {:.2} total = read {:.2} + boundary {:.2} + closest {:.2} + assembly {:.2} + factorization {:.2}{appearance} + quality {:.2} + write {:.2}",
        ms(m.total), ms(m.read), ms(m.boundary), ms(m.closest_points), ms(m.assembly), ms(m.factorization), ms(m.quality), ms(m.write)
    );
    println!(
        "  wall         {:.2} s ({:.1} frames/s, reading overlapped with fitting)",
        t.wall_seconds,
        t.frames as f64 / t.wall_seconds.max(1e-9)
    );
    for w in &r.warnings {
        println!("  warning      {w}");
    }
    print_region(r);
    print_turned_edges(r);
    println!(
        "  output       {} and {}",
        args.output.join("frames").display(),
        args.output.join("report.json").display()
    );
}

/// The frames whose boundary targets were moved out at edges turned away (dense grids).
fn print_turned_edges(r: &CaptureReport) {
    if let Some((frames, most)) = nonzero(r.frames.iter().map(|f| f.turned_edge_vertices)) {
        println!(
            "  turned edge  boundary targets moved out in {frames} of {} frames (up to {most} border vertices, edges turned past 60 degrees from the sensor)",
            r.frames.len()
        );
    }
}

/// How many of `counts` are above zero and the largest, or `None` when none is.
fn nonzero(counts: impl Iterator<Item = usize>) -> Option<(usize, usize)> {
    let above: Vec<usize> = counts.filter(|&n| n > 0).collect();
    above.iter().max().map(|&most| (above.len(), most))
}

/// The region taken as the sheet (median frame) and the frames where the choice was close.
fn print_region(r: &CaptureReport) {
    let regions: Vec<_> = r.frames.iter().filter_map(|f| f.region.as_ref()).collect();
    if regions.is_empty() {
        return;
    }
    let mut by_size: Vec<_> = regions.clone();
    by_size.sort_by_key(|g| g.size);
    let m = by_size[by_size.len() / 2];
    println!(
        "  sheet region {} {} at {:.3}, {:.1}% of the frame; contour {} edge, {} occlusion, {} grazing, {} mixed (median frame)",
        m.size,
        if r.layout == "clouds" { "points" } else { "pixels" },
        m.distance,
        100.0 * m.share,
        m.contour[0],
        m.contour[1],
        m.contour[2],
        m.mixed
    );
    if let Some((frames, most)) = nonzero(regions.iter().map(|g| g.occluder)) {
        println!(
            "  held object  taken out of the sheet's region in {frames} of {} frames (up to {most} {}: a hand or a tool in front of the sheet)",
            regions.len(),
            if r.layout == "clouds" { "points" } else { "pixels" }
        );
    }
    if let Some((frames, most)) = nonzero(regions.iter().map(|g| g.to_depth_edge)) {
        println!(
            "  mask edge    inside the sheet's depth edge in {frames} of {} frames: up to {most} boundary points moved out to it",
            regions.len()
        );
    }
    let mut noise: Vec<f64> = regions.iter().filter_map(|g| g.depth_noise).collect();
    if !noise.is_empty() {
        noise.sort_by(f64::total_cmp);
        let smoothed: Vec<usize> = regions.iter().map(|g| g.smoothing_radius).collect();
        let averaged = smoothed.iter().filter(|&&s| s > 0).count();
        let widest = 2 * smoothed.iter().copied().max().unwrap_or(0) + 1;
        let how = if averaged == 0 {
            "raw interior depths".to_string()
        } else {
            let over = if r.layout == "clouds" {
                format!("the {} nearest directions", widest * widest)
            } else {
                format!("{widest}x{widest} pixels")
            };
            format!(
                "interior depths averaged over up to {over} in {averaged} of {} frames",
                smoothed.len()
            )
        };
        let mut levels: Vec<f64> = regions.iter().filter_map(|g| g.depth_levels).collect();
        levels.sort_by(f64::total_cmp);
        let levels = match levels.get(levels.len() / 2) {
            Some(&s) => format!(
                ", on depth levels {} apart (a disparity sensor's; median of {} frames)",
                crate::capture_summary::length(r, s, 2),
                levels.len()
            ),
            None => String::new(),
        };
        // Clouds' coordinates are read as metres by the averaging rule (README, "Depth noise").
        println!(
            "  depth noise  {} (median frame){levels}; {how}",
            crate::capture_summary::length(r, noise[noise.len() / 2], 2)
        );
    }
    let warned: Vec<_> = r
        .frames
        .iter()
        .filter_map(|f| Some((f.index, f.region.as_ref()?.warning()?)))
        .collect();
    if let Some((k, why)) = warned.first() {
        println!(
            "  warning      {} frames with a close second region (first: frame {k}, {why})",
            warned.len()
        );
    }
}
