//! A capture of a sequence folder, as `drape capture SEQ -o OUT` runs it.
//!
//! `cargo run --release --example 01_folder_capture -- SEQ OUT [temporal-weight]`; without
//! arguments, a generated sequence is written to a temporary folder and captured.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tmp = std::env::temp_dir().join(format!("drape-example-{}", std::process::id()));
    let (seq, out) = match args.as_slice() {
        [seq, out, ..] => (seq.into(), out.into()),
        _ => {
            let seq = tmp.join("seq");
            let opts = drape::synth::SynthOptions::quarter_resolution(20);
            let generated = drape::synth::generate(drape::synth::SynthKind::Wave, &opts)?;
            drape::synth::write(&generated, &seq)?;
            (seq, tmp.join("out"))
        }
    };
    let temporal: f64 = args.get(2).map_or(Ok(0.01), |s| s.parse())?;
    let captured = drape::Capture::new(&seq)
        .grid(15, 20)
        .option("temporal-weight", temporal)
        .on_frame(|s| println!("frame {:>4} {:?}", s.index, s.status))
        .run(&out)?;
    let t = &captured.report.totals;
    println!(
        "{} fitted, {} carried, {} skipped of {} frames; meshes in {}",
        t.fitted,
        t.carried,
        t.skipped,
        t.frames,
        out.join("frames").display()
    );
    Ok(())
}
