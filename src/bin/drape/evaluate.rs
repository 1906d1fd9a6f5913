//! `drape eval SEQ OUT`.

use anyhow::Result;
use drape::eval::{self, EvalOptions, EvalReport};
use std::path::PathBuf;

/// Options of `drape eval`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A generated sequence folder (with truth.json).
    pub sequence: PathBuf,
    /// The capture's output folder.
    pub output: PathBuf,
    /// Distance within which a true point counts as covered, metres.
    #[arg(long, default_value_t = EvalOptions::default().completeness_threshold)]
    pub threshold: f64,
    /// Also write the scores as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Scores and prints.
pub fn run(args: Args) -> Result<EvalReport> {
    let opts = EvalOptions {
        completeness_threshold: args.threshold,
    };
    let report = eval::evaluate(&args.sequence, &args.output, &opts)?;
    print!("{}", report.summary_text());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        drape::io::atomic::write_atomic(path, text.as_bytes())?;
    }
    Ok(report)
}
