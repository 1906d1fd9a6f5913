//! The guard on `--grid`: a grid denser than the data is warned about on stderr, in the capture
//! summary and in `report.json` (see `fit::density` for the rule).

mod common;

use common::*;

fn capture(seq: &str, out: &str, extra: &[&str]) -> (std::process::Output, serde_json::Value) {
    let mut args = vec!["capture", seq, "-o", out];
    args.extend_from_slice(extra);
    let o = drape(&args);
    assert!(o.status.success(), "{}", text(&o));
    let report = std::fs::read_to_string(std::path::Path::new(out).join("report.json")).unwrap();
    (o, serde_json::from_str(&report).unwrap())
}

#[test]
fn a_grid_denser_than_the_data_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    synth_cli(&seq, 1);
    let seq = seq.to_str().unwrap();

    // Default stride 2 at 15x20: about 20 data points per inner vertex, no warning.
    let out = dir.path().join("coarse");
    let (o, report) = capture(seq, out.to_str().unwrap(), &[]);
    assert!(!text(&o).contains("warning"), "{}", text(&o));
    assert_eq!(report["warnings"].as_array().unwrap().len(), 0);
    assert!(report["data_density"]["median"].as_f64().unwrap() > 5.0);

    // A 96x128 grid on the default stride's 4,000-5,000 points: about 0.4 per inner vertex.
    let out = dir.path().join("dense");
    let (o, report) = capture(seq, out.to_str().unwrap(), &["--grid", "96x128"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stderr.contains("warning: the 96x128 grid is denser than the data"),
        "{stderr}"
    );
    // The advice is the measured one: every pixel, averaged (README, "A grid denser than the
    // data"), not every pixel alone.
    assert!(
        stderr.contains("--stride 1 --min-smoothing-radius 1"),
        "{stderr}"
    );
    assert!(
        stdout.contains("warning") && stdout.contains("denser than the data"),
        "{stdout}"
    );
    let warnings = report["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1);
    assert!(report["data_density"]["median"].as_f64().unwrap() < 1.0);

    // Quiet: no summary, the warning still goes to stderr.
    let out = dir.path().join("quiet");
    let (o, _) = capture(seq, out.to_str().unwrap(), &["--grid", "96x128", "-q"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("denser than the data"));
    assert!(o.stdout.is_empty());
}
