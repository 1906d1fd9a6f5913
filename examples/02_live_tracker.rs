//! A live tracker fed depth frames one at a time, as a camera SDK delivers them (here the frames
//! come from drape's generator, frame by frame, instead of a camera).
//!
//! `cargo run --release --example 02_live_tracker`

use drape::synth::{generate_frame, SynthKind, SynthOptions};
use drape::{Settings, Tracker};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sensor = SynthOptions::quarter_resolution(40);
    let mut settings = Settings::default();
    settings.set("grid", serde_json::json!([15, 20]))?;
    settings.set("depth-scale", serde_json::json!(1000.0))?; // the sensor's millimetres
    let mut tracker = Tracker::new(Some(sensor.camera), settings)?;
    for k in 0..sensor.frames {
        // What a camera SDK hands over: a depth image (u16 millimetres) and a mask.
        let frame = generate_frame(SynthKind::Bend, &sensor, k)?;
        let result = tracker.track_depth(&frame.depth, Some(&frame.mask))?;
        let s = &result.summary;
        match &result.grid {
            Some(mesh) => {
                let centre = mesh.at(mesh.rows / 2, mesh.cols / 2);
                println!(
                    "frame {k:>3} {:?}: {} LM steps, centre at ({:+.3}, {:+.3}, {:.3}) m, {:.1} ms",
                    s.status,
                    s.iterations,
                    centre[0],
                    centre[1],
                    centre[2],
                    s.times.total * 1e3
                );
            }
            None => println!(
                "frame {k:>3} skipped: {}",
                s.reason.as_deref().unwrap_or("")
            ),
        }
    }
    Ok(())
}
