//! Whole-process speed, cost by stage and peak memory of `drape capture` from 15x20 to 128x128.
//!
//! Run with `cargo bench --bench dense` (a few minutes). Setup writes a generated `bend`
//! sequence of [`FRAMES`] frames at 640x480 (16-bit depth PNG + mask) into a temporary folder;
//! then, per grid size, it runs the `drape` binary as a user would
//! (`drape capture SEQ -o OUT --grid G -q`, PNG in, OBJ out) under `/usr/bin/time -v` when it
//! exists, and reports:
//! - frames per second of the whole process (frames / wall-clock seconds, start-up included);
//! - the report's mean milliseconds per tracked frame by stage (frames 1.., the first frame's
//!   two-stage initialisation left out), LM steps on the grid, on its coarse grids
//!   (coarse-to-fine, `drape::fit::coarse`), linear solves on the grid and their CG
//!   iterations (multigrid; 0 on the Cholesky path) per frame: counts of work that, unlike the
//!   times, do not depend on how fast the machine is that day;
//! - the CPU seconds (user + system) and the peak resident memory.
//!
//! It prints a Markdown table, the log-log slope of each stage against the vertex count (least
//! squares over the grid sizes) and draws `docs/cost-by-stage.png`: ms per frame against
//! vertices, one line per stage, both axes logarithmic. `DRAPE_BENCH_GRIDS=15x20,64x64` runs a
//! subset; `DRAPE_BENCH_SOLVER=cholesky` forces the reference solver. Either run's plot goes to
//! `target/cost-by-stage-subset.png`, leaving the committed one.

use drape::synth::{generate, write, SynthKind, SynthOptions};
use image::{Rgb, RgbImage};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Frames of the generated sequence.
const FRAMES: usize = 60;

/// Grid sizes measured by default.
const GRIDS: [(usize, usize); 5] = [(15, 20), (32, 32), (64, 64), (96, 96), (128, 128)];

/// Stages of the report, in table order, with their plot colours.
const STAGES: [(&str, &str, [u8; 3]); 8] = [
    ("read", "READ", [120, 120, 120]),
    ("boundary", "BOUNDARY", [160, 100, 40]),
    ("closest_points", "CLOSEST POINTS", [30, 120, 220]),
    ("assembly", "ASSEMBLY", [40, 170, 60]),
    ("factorization", "LINEAR SOLVE", [220, 50, 40]),
    ("write", "WRITE", [170, 60, 190]),
    ("quality", "QUALITY", [0, 160, 160]),
    ("total", "TOTAL", [0, 0, 0]),
];

/// One grid size's measurements.
struct Row {
    grid: (usize, usize),
    fps: f64,
    wall: f64,
    peak_mb: Option<f64>,
    cpu: Option<f64>,
    stage_ms: Vec<f64>,
    steps: f64,
    coarse_steps: f64,
    solves: f64,
    cg_iterations: f64,
}

fn main() {
    let grids: Vec<(usize, usize)> = match std::env::var("DRAPE_BENCH_GRIDS") {
        Ok(list) => list
            .split(',')
            .map(|g| {
                let (r, c) = g.split_once('x').expect("grids as RxC,RxC");
                (r.parse().unwrap(), c.parse().unwrap())
            })
            .collect(),
        Err(_) => GRIDS.to_vec(),
    };
    let solver = std::env::var("DRAPE_BENCH_SOLVER").unwrap_or_else(|_| "auto".into());
    let dir = tempfile::tempdir().expect("temporary folder");
    let seq = dir.path().join("bend");
    let options = SynthOptions {
        frames: FRAMES,
        ..SynthOptions::default()
    };
    write(
        &generate(SynthKind::Bend, &options).expect("generate"),
        &seq,
    )
    .expect("write the sequence");
    let exe = env!("CARGO_BIN_EXE_drape");
    let time_v = Path::new("/usr/bin/time").exists();
    println!("machine: {} cores, load average {}", cores(), load());
    let mut rows = Vec::new();
    for &(r, c) in &grids {
        let out = dir.path().join(format!("out-{r}x{c}"));
        let mut cmd = if time_v {
            let mut cmd = Command::new("/usr/bin/time");
            cmd.arg("-v").arg(exe);
            cmd
        } else {
            Command::new(exe)
        };
        cmd.arg("capture")
            .arg(&seq)
            .arg("-o")
            .arg(&out)
            .arg("--grid")
            .arg(format!("{r}x{c}"))
            .arg("--solver")
            .arg(&solver)
            .arg("-q");
        let start = Instant::now();
        let output = cmd.output().expect("run drape capture");
        let wall = start.elapsed().as_secs_f64();
        assert!(output.status.success(), "drape capture failed: {output:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        let peak_mb = stderr
            .lines()
            .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes):"))
            .and_then(|v| v.trim().parse::<f64>().ok())
            .map(|kb| kb / 1024.0);
        let seconds = |key: &str| {
            stderr
                .lines()
                .find_map(|l| l.trim().strip_prefix(key))
                .and_then(|v| v.trim().parse::<f64>().ok())
        };
        let cpu = seconds("User time (seconds):")
            .zip(seconds("System time (seconds):"))
            .map(|(u, s)| u + s);
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("report.json")).expect("report.json"),
        )
        .expect("report.json is JSON");
        let frames: Vec<&serde_json::Value> = report["frames"]
            .as_array()
            .expect("frames")
            .iter()
            .filter(|f| f["status"] == "fitted")
            .skip(1)
            .collect();
        let mean = |f: &dyn Fn(&serde_json::Value) -> f64| {
            frames.iter().map(|v| f(v)).sum::<f64>() / frames.len() as f64
        };
        let stage_ms = STAGES
            .iter()
            .map(|(key, _, _)| mean(&|v| 1000.0 * v["times"][key].as_f64().unwrap_or(0.0)))
            .collect();
        rows.push(Row {
            grid: (r, c),
            fps: FRAMES as f64 / wall,
            wall,
            peak_mb,
            cpu,
            stage_ms,
            steps: mean(&|v| v["iterations"].as_f64().unwrap_or(0.0)),
            coarse_steps: mean(&|v| v["coarse_iterations"].as_f64().unwrap_or(0.0)),
            solves: mean(&|v| v["factorizations"].as_f64().unwrap_or(0.0)),
            cg_iterations: mean(&|v| v["cg_iterations"].as_f64().unwrap_or(0.0)),
        });
        std::fs::remove_dir_all(&out).ok();
        eprintln!("{r}x{c}: {wall:.1} s, load average {}", load());
    }
    print_table(&rows);
    let slopes: Vec<f64> = (0..STAGES.len()).map(|s| slope(&rows, s)).collect();
    print!("log-log slope against vertices:");
    for ((_, name, _), k) in STAGES.iter().zip(&slopes) {
        print!(" {} {k:.2};", name.to_lowercase());
    }
    println!();
    println!("machine after the run: load average {}", load());
    // The committed plot is of the full set of sizes with the default solver; any other run's
    // goes to target/.
    let full = grids == GRIDS && solver == "auto";
    if rows.len() >= 2 {
        let name = match full {
            true => "docs/cost-by-stage.png",
            false => "target/cost-by-stage-subset.png",
        };
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
        std::fs::create_dir_all(path.parent().unwrap()).expect("the plot's folder");
        plot(&rows, &slopes).save(&path).expect("write the plot");
        println!("plot: {}", path.display());
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn print_table(rows: &[Row]) {
    print!("| grid | vertices | frames/s (whole process) | CPU s | peak MB |");
    for (_, name, _) in STAGES {
        print!(" {} ms |", name.to_lowercase());
    }
    println!(" LM steps | coarse LM steps | solves | CG iterations |");
    println!("|{}", "---|".repeat(9 + STAGES.len()));
    for row in rows {
        let peak = row.peak_mb.map_or("-".into(), |m| format!("{m:.0}"));
        let cpu = row.cpu.map_or("-".into(), |s| format!("{s:.1}"));
        print!(
            "| {}x{} | {} | {:.1} ({:.1} s) | {cpu} | {peak} |",
            row.grid.0,
            row.grid.1,
            row.grid.0 * row.grid.1,
            row.fps,
            row.wall
        );
        for ms in &row.stage_ms {
            print!(" {ms:.1} |");
        }
        println!(
            " {:.1} | {:.1} | {:.1} | {:.1} |",
            row.steps, row.coarse_steps, row.solves, row.cg_iterations
        );
    }
}

/// Least-squares slope of log(ms) against log(vertices) for stage `s`.
fn slope(rows: &[Row], s: usize) -> f64 {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.stage_ms[s] > 0.0)
        .map(|r| (((r.grid.0 * r.grid.1) as f64).ln(), r.stage_ms[s].ln()))
        .collect();
    let n = pts.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

// ---- Drawing: axes, lines and a 3x5 pixel font, no other dependency than `image`. ----

const W: u32 = 900;
const H: u32 = 600;
const LEFT: f64 = 90.0;
const RIGHT: f64 = 620.0;
const TOP: f64 = 60.0;
const BOTTOM: f64 = 530.0;

fn plot(rows: &[Row], slopes: &[f64]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let vx: Vec<f64> = rows.iter().map(|r| (r.grid.0 * r.grid.1) as f64).collect();
    let (x0, x1) = (
        decade_below(vx[0].min(vx[vx.len() - 1])),
        decade_above(vx.iter().cloned().fold(0.0, f64::max)),
    );
    let all: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.stage_ms.iter().cloned())
        .filter(|&v| v > 0.0)
        .collect();
    let (y0, y1) = (
        decade_below(all.iter().cloned().fold(f64::INFINITY, f64::min)),
        decade_above(all.iter().cloned().fold(0.0, f64::max)),
    );
    let px = |v: f64| LEFT + (v.log10() - x0.log10()) / (x1.log10() - x0.log10()) * (RIGHT - LEFT);
    let py =
        |v: f64| BOTTOM - (v.log10() - y0.log10()) / (y1.log10() - y0.log10()) * (BOTTOM - TOP);
    let grey = Rgb([225, 225, 225]);
    let black = Rgb([0, 0, 0]);
    // Decade grid lines and labels.
    let mut d = x0;
    while d <= x1 * 1.0001 {
        line(&mut img, px(d), TOP, px(d), BOTTOM, grey, 1);
        text(
            &mut img,
            px(d) - 12.0,
            BOTTOM + 10.0,
            &format_decade(d),
            black,
            2,
        );
        d *= 10.0;
    }
    let mut d = y0;
    while d <= y1 * 1.0001 {
        line(&mut img, LEFT, py(d), RIGHT, py(d), grey, 1);
        text(&mut img, 20.0, py(d) - 5.0, &format_decade(d), black, 2);
        d *= 10.0;
    }
    // Slope-1 guide through the first total.
    let t0 = rows[0].stage_ms[STAGES.len() - 1];
    let guide = |v: f64| t0 * v / vx[0];
    dashed(
        &mut img,
        px(vx[0]),
        py(guide(vx[0])),
        px(x1),
        py(guide(x1)),
        Rgb([150, 150, 150]),
    );
    line(&mut img, LEFT, TOP, LEFT, BOTTOM, black, 1);
    line(&mut img, LEFT, BOTTOM, RIGHT, BOTTOM, black, 1);
    text(
        &mut img,
        LEFT,
        20.0,
        "MS PER FRAME BY STAGE  (DRAPE CAPTURE, 640X480, LOG-LOG)",
        black,
        2,
    );
    text(
        &mut img,
        (LEFT + RIGHT) / 2.0 - 40.0,
        BOTTOM + 35.0,
        "GRID VERTICES",
        black,
        2,
    );
    for (s, (_, name, colour)) in STAGES.iter().enumerate() {
        let colour = Rgb(*colour);
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .zip(&vx)
            .filter(|(r, _)| r.stage_ms[s] > 0.0)
            .map(|(r, &v)| (px(v), py(r.stage_ms[s])))
            .collect();
        for w in pts.windows(2) {
            line(&mut img, w[0].0, w[0].1, w[1].0, w[1].1, colour, 2);
        }
        for p in &pts {
            dot(&mut img, p.0, p.1, colour);
        }
        let ly = TOP + 20.0 + 28.0 * s as f64;
        line(
            &mut img,
            RIGHT + 20.0,
            ly + 4.0,
            RIGHT + 50.0,
            ly + 4.0,
            colour,
            2,
        );
        let label = format!("{name} {:.2}", slopes[s]);
        text(&mut img, RIGHT + 58.0, ly, &label, black, 2);
    }
    let ly = TOP + 20.0 + 28.0 * STAGES.len() as f64;
    dashed(
        &mut img,
        RIGHT + 20.0,
        ly + 4.0,
        RIGHT + 50.0,
        ly + 4.0,
        Rgb([150, 150, 150]),
    );
    text(&mut img, RIGHT + 58.0, ly, "SLOPE 1", black, 2);
    text(
        &mut img,
        RIGHT + 20.0,
        ly + 28.0,
        "NUMBERS: FITTED SLOPES",
        black,
        2,
    );
    img
}

fn decade_below(v: f64) -> f64 {
    10f64.powf(v.log10().floor())
}

fn decade_above(v: f64) -> f64 {
    10f64.powf(v.log10().ceil())
}

fn format_decade(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb<u8>, width: i64) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        for dx in 0..width {
            for dy in 0..width {
                put(img, x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

fn dashed(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb<u8>) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
    for k in (0..=n).filter(|k| (k / 6) % 2 == 0) {
        let t = k as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        if y >= TOP {
            put(img, x.round() as i64, y.round() as i64, c);
        }
    }
}

fn dot(img: &mut RgbImage, x: f64, y: f64, c: Rgb<u8>) {
    for dx in -3..=3i64 {
        for dy in -3..=3i64 {
            if dx * dx + dy * dy <= 9 {
                put(img, x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

/// 3x5 glyphs, one row of three bits per entry (bit 2 = left).
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        ':' => [0, 2, 0, 2, 0],
        '-' => [0, 0, 7, 0, 0],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        _ => [0; 5],
    }
}

fn text(img: &mut RgbImage, x: f64, y: f64, s: &str, c: Rgb<u8>, scale: i64) {
    let (x, y) = (x.round() as i64, y.round() as i64);
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch.to_ascii_uppercase());
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dx in 0..scale {
                        for dy in 0..scale {
                            put(
                                img,
                                x + (k as i64 * 4 + col) * scale + dx,
                                y + row as i64 * scale + dy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}
