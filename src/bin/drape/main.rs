//! `drape`: the command line over the drape library. It parses, validates into the library's
//! option structs, calls the library and reports; everything else lives in the library.

mod capture;
mod capture_summary;
mod demo;
mod evaluate;
mod export;
mod interpolate;
mod overlay;
mod render;
mod synth;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "drape",
    version,
    about = "Capture the time-varying 3D shape of a deforming sheet from range images or point clouds"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fit a grid mesh to every frame of a sequence folder.
    Capture(capture::Args),
    /// Write a generated sequence with exact ground truth.
    Synth(synth::Args),
    /// Score a capture against a generated sequence's ground truth.
    Eval(evaluate::Args),
    /// Generate a sequence, capture it and print the accuracy reached (no data needed).
    Demo(demo::Args),
    /// Write a capture as an animated glTF binary (OUT/sequence.glb), missing frames filled.
    Export(export::Args),
    /// Write in-between meshes of a capture (linear or isometric), missing frames filled.
    Interpolate(interpolate::Args),
    /// Render the textured surface of every frame (PNG per frame, contact sheet, GIF).
    Render(render::Args),
    /// Draw every frame's grid wireframe and boundary points over the input image.
    Overlay(overlay::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Capture(a) => capture::run(a).map(|_| ()),
        Command::Synth(a) => synth::run(a),
        Command::Eval(a) => evaluate::run(a).map(|_| ()),
        Command::Demo(a) => demo::run(a),
        Command::Export(a) => export::run(a),
        Command::Interpolate(a) => interpolate::run(a),
        Command::Render(a) => render::run(a),
        Command::Overlay(a) => overlay::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text the message already
/// holds (the library's I/O errors print the OS error after the path, and also return it as
/// their source: printed once).
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}
