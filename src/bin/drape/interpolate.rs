//! `drape interpolate OUT --steps N -o DIR [--method linear|isometric]`.

use anyhow::Result;
use drape::export::write_interpolated;
use drape::interpolate::{IsometricOptions, Method, SampleKind, Timeline};
use std::path::PathBuf;

/// Options of `drape interpolate`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Capture folder (report.json and frames/NNNNNN.obj, as written by `drape capture`).
    pub capture: PathBuf,
    /// In-between meshes per pair of consecutive time steps.
    #[arg(long)]
    pub steps: usize,
    /// Output folder: NNNNNN.obj numbered continuously, and index.json.
    #[arg(short, long)]
    pub output: PathBuf,
    /// How in-betweens and missing frames are computed.
    #[arg(long, value_enum, default_value_t = MethodArg::Linear)]
    pub method: MethodArg,
    /// Print nothing (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--method` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum MethodArg {
    /// Vertex positions blended linearly (the paper's figure 4).
    Linear,
    /// The linear blend made isometric: inextensibility and bending, the blend as a soft target.
    Isometric,
}

/// Writes the meshes and the index; prints a summary.
pub fn run(args: Args) -> Result<()> {
    let (timeline, report) = Timeline::from_capture(&args.capture)?;
    let method = match args.method {
        MethodArg::Linear => Method::Linear,
        MethodArg::Isometric => Method::Isometric,
    };
    let options = IsometricOptions {
        bending: report.options.weights.bending * report.bending_factor,
        inextensibility: report.options.weights.inextensibility,
        ..IsometricOptions::default()
    };
    let index = write_interpolated(
        &args.output,
        &args.capture,
        &timeline,
        report.developed_size,
        args.steps,
        method,
        options,
    )?;
    if args.quiet {
        return Ok(());
    }
    let count = |k: SampleKind| index.meshes.iter().filter(|m| m.kind == k).count();
    println!(
        "wrote {} meshes to {} ({:?}): {} captured, {} filled, {} in between; index in {}",
        index.meshes.len(),
        args.output.display(),
        method,
        count(SampleKind::Captured),
        count(SampleKind::Filled),
        count(SampleKind::InBetween),
        args.output.join("index.json").display()
    );
    if !index.filled_time_steps.is_empty() {
        println!("  filled time steps: {:?}", index.filled_time_steps);
    }
    let between: Vec<f64> = index
        .meshes
        .iter()
        .filter(|m| m.kind != SampleKind::Captured)
        .filter_map(|m| m.mean_abs_stretch)
        .collect();
    if let Some(worst) = between.iter().copied().reduce(f64::max) {
        let mean = between.iter().sum::<f64>() / between.len() as f64;
        println!(
            "  stretch of the new meshes: mean |stretch| {:.2}% (worst mesh {:.2}%)",
            100.0 * mean,
            100.0 * worst
        );
    }
    Ok(())
}
