//! Renders, overlays, contact sheets and GIFs of a capture, checked for content: the textured
//! sheet covers the pixels where the true sheet is and the background is elsewhere, the texture
//! appears with perspective-correct coordinates, the overlay has its colours where the grid and
//! the boundary are; and the command line on a tiny capture, with bad input giving errors.

mod common;

use drape::fit::CaptureOptions;
use drape::io::intrinsics::Intrinsics;
use drape::io::sequence::ReadOptions;
use drape::render::camera::Camera;
use drape::render::folder::CaptureFolder;
use drape::render::overlay::{BOUNDARY, WIREFRAME};
use drape::render::texture::Texture;
use drape::render::{render, RenderOptions};
use drape::synth::{self, SynthKind, SynthOptions};
use drape::Grid;
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const FRAMES: usize = 3;
const GREEN: [u8; 3] = [0, 255, 0];

/// A 3-frame bent-sheet sequence (640x480, sensor noise on) and its capture, made once.
struct Fixture {
    out: PathBuf,
    intrinsics: Intrinsics,
    silhouettes: Vec<Vec<u8>>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let root = fresh_fixture_dir();
        let (seq, out) = (root.join("seq"), root.join("out"));
        let opts = SynthOptions {
            frames: FRAMES,
            ..SynthOptions::default()
        };
        let s = synth::generate(SynthKind::Bend, &opts).unwrap();
        synth::write(&s, &seq).unwrap();
        common::capture_into(
            &seq,
            &out,
            ReadOptions::default(),
            CaptureOptions::default(),
        );
        Fixture {
            out,
            intrinsics: s.intrinsics,
            silhouettes: s.frames.into_iter().map(|f| f.silhouette).collect(),
        }
    })
}

/// `CARGO_TARGET_TMPDIR/render-fixture-PID`, after removing those of test runs that are over
/// (so that two runs at once do not share one).
fn fresh_fixture_dir() -> PathBuf {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR"));
    for entry in std::fs::read_dir(base).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix("render-fixture-") {
            let over = Path::new("/proc/self").exists() && !Path::new("/proc").join(pid).exists();
            if over {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
    let root = base.join(format!("render-fixture-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    root
}

/// A `w` x `h` texture, red on the top-left and bottom-right quadrants, blue elsewhere.
fn two_colour(w: u32, h: u32) -> Texture {
    Texture::from_image(RgbImage::from_fn(w, h, |x, y| {
        if (x < w / 2) == (y < h / 2) {
            Rgb([255, 0, 0])
        } else {
            Rgb([0, 0, 255])
        }
    }))
    .unwrap()
}

fn dilate(mask: &[u8], w: usize, h: usize, radius: isize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            if mask[(y as usize) * w + x as usize] == 0 {
                continue;
            }
            for dy in -radius..=radius {
                for dx in -radius..=radius {
                    let (u, v) = (x + dx, y + dy);
                    if u >= 0 && v >= 0 && u < w as isize && v < h as isize {
                        out[v as usize * w + u as usize] = true;
                    }
                }
            }
        }
    }
    out
}

#[test]
fn sensor_render_covers_the_true_silhouette_with_both_colours() {
    let f = fixture();
    let folder = CaptureFolder::open(&f.out).unwrap();
    let camera = Camera::sensor(&f.intrinsics);
    let options = RenderOptions {
        background: GREEN,
        ..RenderOptions::default()
    };
    let (w, h) = (f.intrinsics.width, f.intrinsics.height);
    for frame in folder.with_mesh() {
        let grid = folder.read_mesh(frame).unwrap();
        let start = std::time::Instant::now();
        let image = render(&grid, &camera, &two_colour(256, 256), &options);
        eprintln!(
            "frame {}: render {:.1} ms",
            frame.index,
            start.elapsed().as_secs_f64() * 1e3
        );
        let sil = &f.silhouettes[frame.index];
        let near = dilate(sil, w, h, 3);
        let (mut inside, mut inside_drawn, mut outside, mut outside_bg) = (0, 0, 0, 0);
        let (mut red, mut blue) = (0, 0);
        for (i, p) in image.pixels().enumerate() {
            let drawn = p.0 != GREEN;
            if sil[i] > 0 {
                inside += 1;
                inside_drawn += drawn as usize;
                let [r, _, b] = p.0.map(u32::from);
                red += (r > 2 * b + 20) as usize;
                blue += (b > 2 * r + 20) as usize;
            } else if !near[i] {
                outside += 1;
                outside_bg += !drawn as usize;
            }
        }
        let cover = inside_drawn as f64 / inside as f64;
        let clear = outside_bg as f64 / outside as f64;
        eprintln!(
            "frame {}: silhouette covered {cover:.4}, outside clear {clear:.5}",
            frame.index
        );
        assert!(inside > 5000, "the sheet is visible ({inside} px)");
        assert!(
            cover > 0.95,
            "frame {}: {cover} of the silhouette drawn",
            frame.index
        );
        assert!(
            clear > 0.95,
            "frame {}: {clear} of the outside is background",
            frame.index
        );
        assert!(
            red as f64 > 0.2 * inside as f64,
            "red on {red} of {inside} px"
        );
        assert!(
            blue as f64 > 0.2 * inside as f64,
            "blue on {blue} of {inside} px"
        );
    }
}

/// Where along `values` (a colour-difference profile) the sign changes, to sub-pixel precision.
fn crossing(values: &[f64]) -> f64 {
    let i = (0..values.len() - 1)
        .find(|&i| values[i] > 0.0 && values[i + 1] <= 0.0)
        .expect("a change of colour");
    i as f64 + values[i] / (values[i] - values[i + 1])
}

#[test]
fn texture_centre_lands_at_the_projected_centre() {
    // A flat sheet slanted in depth (z 0.6 m at its left edge, 1.6 m at its right), centred on
    // the row y = 0, seen by the 640x480 sensor.
    let k = SynthOptions::default().camera;
    let (left, right) = ([-0.3, 0.6], [0.5, 1.6]);
    let mut grid = Grid::zeros(5, 5);
    for r in 0..5 {
        for c in 0..5 {
            let s = c as f64 / 4.0;
            let (x, z) = (
                left[0] + s * (right[0] - left[0]),
                left[1] + s * (right[1] - left[1]),
            );
            let i = grid.index(r, c);
            grid.positions[i] = [x, -0.12 + 0.06 * r as f64, z];
        }
    }
    let options = RenderOptions {
        supersample: 1,
        ..RenderOptions::default()
    };
    let image = render(&grid, &Camera::sensor(&k), &two_colour(64, 64), &options);
    let centre = k.project([0.1, 0.0, 1.1]).unwrap();
    // Affine (screen-space) interpolation would put the centre halfway between the edges.
    let affine =
        0.5 * (k.project([-0.3, 0.0, 0.6]).unwrap()[0] + k.project([0.5, 0.0, 1.6]).unwrap()[0]);
    assert!((affine - centre[0]).abs() > 50.0);
    let red_minus_blue = |x: u32, y: u32| {
        let p = image.get_pixel(x, y).0;
        p[0] as f64 - p[2] as f64
    };
    // Above the centre the texture goes red -> blue from left to right; left of the centre it
    // goes red -> blue from top to bottom.
    let row = (centre[1] - 15.0).round() as u32;
    let profile: Vec<f64> = (100..500).map(|x| red_minus_blue(x, row)).collect();
    let u = 100.0 + crossing(&profile);
    let col = (centre[0] - 40.0).round() as u32;
    let profile: Vec<f64> = (150..330).map(|y| red_minus_blue(col, y)).collect();
    let v = 150.0 + crossing(&profile);
    eprintln!(
        "checker centre at ({u:.2}, {v:.2}), projected centre ({:.2}, {:.2})",
        centre[0], centre[1]
    );
    assert!((u - centre[0]).abs() < 1.0, "u {u} vs {}", centre[0]);
    assert!((v - centre[1]).abs() < 1.0, "v {v} vs {}", centre[1]);
}

/// Runs `drape` with the whitespace-separated words of `line` (test paths have no spaces).
fn drape(line: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drape"))
        .args(line.split_whitespace())
        .output()
        .expect("run drape")
}

fn text(o: &Output) -> String {
    let (out, err) = (&o.stdout, &o.stderr);
    format!(
        "{}{}",
        String::from_utf8_lossy(out),
        String::from_utf8_lossy(err)
    )
}

fn read_png(p: &Path) -> RgbImage {
    image::open(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_rgb8()
}

#[test]
fn overlay_draws_grid_and_boundary_where_they_are() {
    let f = fixture();
    let tmp = tempfile::tempdir().unwrap();
    let dir_path = tmp.path().join("overlay");
    let sheet_path = tmp.path().join("overlay-sheet.png");
    let (out, dir, sheet) = (f.out.display(), dir_path.display(), sheet_path.display());
    let o = drape(&format!("overlay {out} -o {dir} --contact-sheet {sheet}"));
    assert!(o.status.success(), "{}", text(&o));
    let folder = CaptureFolder::open(&f.out).unwrap();
    let seq = folder.open_range_sequence().unwrap();
    let camera = Camera::sensor(&f.intrinsics);
    for frame in &folder.frames {
        let image = read_png(&dir_path.join(format!("{:06}.png", frame.index)));
        assert_eq!(image.dimensions(), (640, 480));
        let boundary = seq.load(frame.index).unwrap().boundary_pixels;
        assert!(boundary.len() > 100);
        for &[u, v] in &boundary {
            assert_eq!(image.get_pixel(u, v).0, BOUNDARY, "boundary pixel {u},{v}");
        }
        let grid = folder.read_mesh(frame).unwrap();
        let (mut on, mut total) = (0, 0);
        for i in grid.inner_vertices() {
            let [x, y] = camera.project(grid.positions[i]).unwrap();
            total += 1;
            on += (image.get_pixel(x.round() as u32, y.round() as u32).0 == WIREFRAME) as usize;
        }
        assert!(
            on as f64 > 0.9 * total as f64,
            "{on} of {total} inner vertices on the wireframe"
        );
        // Far from the sheet, the depth image in grey.
        let p = image.get_pixel(20, 20).0;
        assert!(p[0] == p[1] && p[1] == p[2], "grey background, got {p:?}");
    }
    assert_eq!(read_png(&sheet_path).dimensions(), (3 * 324 + 4, 248));
}

#[test]
fn the_overlay_reads_the_frames_as_the_capture_did() {
    // A region of interest that cuts the sheet and a nearest depth: the capture's reading
    // options are in its report, and the overlay's frames are read with them, so its boundary
    // points are the capture's (before session 27 the report left both out, and the overlay
    // drew the boundary of the whole sheet).
    let tmp = tempfile::tempdir().unwrap();
    let (seq, out) = (tmp.path().join("seq"), tmp.path().join("out"));
    let opts = SynthOptions {
        frames: 2,
        ..SynthOptions::default()
    };
    synth::write(&synth::generate(SynthKind::Bend, &opts).unwrap(), &seq).unwrap();
    let read = ReadOptions {
        roi: Some([0, 0, 360, 480]),
        min_depth: Some(0.5),
        ..ReadOptions::default()
    };
    let report = common::capture_into(&seq, &out, read, CaptureOptions::default());
    let folder = CaptureFolder::open(&out).unwrap();
    assert_eq!(folder.read.roi, Some([0, 0, 360, 480]));
    assert_eq!(folder.read.min_depth, Some(0.5));
    let sequence = folder.open_range_sequence().unwrap();
    let whole = drape::io::sequence::Sequence::open(&seq, ReadOptions::default()).unwrap();
    for (k, summary) in report.frames.iter().enumerate() {
        let frame = sequence.load(k).unwrap();
        assert_eq!(
            [frame.frame.interior.len(), frame.frame.boundary.len()],
            summary.points,
            "frame {k}"
        );
        assert!(frame.boundary_pixels.iter().all(|&[u, _]| u < 360));
        // Without the region the sheet is whole: more points.
        assert!(whole.load(k).unwrap().frame.interior.len() > frame.frame.interior.len());
    }
}

#[test]
fn cli_renders_frames_contact_sheet_gif_and_video() {
    let f = fixture();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("render");
    let (sheet, gif) = (
        tmp.path().join("sheet.png"),
        tmp.path().join("a/render.gif"),
    );
    let (out, d, sh, g) = (
        f.out.display(),
        dir.display(),
        sheet.display(),
        gif.display(),
    );
    let o = drape(&format!(
        "render {out} --checker -o {d} --contact-sheet {sh} --sheet-frames 2 --gif {g} --fps 10"
    ));
    assert!(o.status.success(), "{}", text(&o));
    for k in 0..FRAMES {
        assert_eq!(
            read_png(&dir.join(format!("{k:06}.png"))).dimensions(),
            (640, 480)
        );
    }
    assert_eq!(read_png(&sheet).dimensions(), (2 * 324 + 4, 248));
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames();
    let frames = frames.collect_frames().unwrap();
    assert_eq!(frames.len(), FRAMES);
    assert_eq!(frames[0].buffer().dimensions(), (320, 240));
    assert_eq!(frames[0].delay().numer_denom_ms(), (100, 1));

    // A two-image "video" loops: red, blue, red; seen from an orbit at 200x150.
    let video = tmp.path().join("video");
    std::fs::create_dir_all(&video).unwrap();
    for (name, c) in [("v1.png", [255, 0, 0]), ("v2.png", [0, 0, 255])] {
        RgbImage::from_pixel(8, 8, Rgb(c))
            .save(video.join(name))
            .unwrap();
    }
    let pattern = format!("{}/v*.png", video.display());
    let vdir = tmp.path().join("video-render");
    let o = drape(&format!(
        "render {out} --video {pattern} -o {} --view orbit:20,10,0.6 --size 200x150 \
         --background 0,255,0",
        vdir.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    for (k, red_expected) in [(0, true), (1, false), (2, true)] {
        let image = read_png(&vdir.join(format!("{k:06}.png")));
        assert_eq!(image.dimensions(), (200, 150));
        let (mut red, mut blue) = (0, 0);
        for p in image.pixels() {
            red += (p.0[0] > 40 && p.0[1] == 0 && p.0[2] == 0) as usize;
            blue += (p.0[2] > 40 && p.0[0] == 0 && p.0[1] == 0) as usize;
        }
        assert!(
            red + blue > 2000,
            "frame {k}: sheet visible ({red} red, {blue} blue)"
        );
        assert_eq!(
            red > blue,
            red_expected,
            "frame {k}: {red} red, {blue} blue"
        );
    }
}

/// Copies the fixture's capture folder and applies `edit` to its report text.
fn edited_capture(tmp: &Path, edit: impl Fn(&str) -> String) -> PathBuf {
    let f = fixture();
    let out = tmp.join("edited");
    std::fs::create_dir_all(out.join("frames")).unwrap();
    for k in 0..FRAMES {
        let name = format!("frames/{k:06}.obj");
        std::fs::copy(f.out.join(&name), out.join(&name)).unwrap();
    }
    let report = std::fs::read_to_string(f.out.join("report.json")).unwrap();
    std::fs::write(out.join("report.json"), edit(&report)).unwrap();
    out
}

fn fails_with(line: &str, needle: &str) {
    let o = drape(line);
    let t = text(&o);
    assert!(!o.status.success(), "{line} should fail: {t}");
    assert!(!t.contains("panicked"), "{line} panicked: {t}");
    assert!(t.contains(needle), "{line}: expected '{needle}' in: {t}");
}

#[test]
fn skipped_frames_and_bad_input() {
    let f = fixture();
    let tmp = tempfile::tempdir().unwrap();
    let out = f.out.display();
    let d = tmp.path().join("r");
    let d = d.display();

    // Frame 1 skipped: not rendered, and said so.
    let fitted = "\"status\": \"fitted\"";
    let skipped = edited_capture(tmp.path(), |r| {
        let at = r.match_indices(fitted).nth(1).unwrap().0;
        let rest = &r[at + fitted.len()..];
        format!("{}\"status\": \"skipped\"{rest}", &r[..at])
    });
    std::fs::remove_file(skipped.join("frames/000001.obj")).unwrap();
    let rdir = tmp.path().join("skipped-render");
    let o = drape(&format!(
        "render {} --checker -o {}",
        skipped.display(),
        rdir.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("frame 1 (000001): skipped"),
        "{}",
        text(&o)
    );
    assert!(rdir.join("000000.png").is_file() && !rdir.join("000001.png").exists());

    let garbage = tmp.path().join("garbage.png");
    std::fs::write(&garbage, "not an image").unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let clouds = edited_capture(&tmp.path().join("c"), |r| {
        r.replace("\"layout\": \"range\"", "\"layout\": \"clouds\"")
    });
    let (garbage, empty, clouds) = (garbage.display(), empty.display(), clouds.display());
    for (line, needle) in [
        (
            format!("render {out} --texture /nonexistent/t.png -o {d}"),
            "t.png",
        ),
        (
            format!("render {out} --texture {garbage} -o {d}"),
            "not a readable image",
        ),
        (format!("render {out} -o {d}"), "--texture"),
        (
            format!("render {out} --checker --view orbit:1,2 -o {d}"),
            "needs 3",
        ),
        (
            format!("render {out} --checker --view side -o {d}"),
            "expected 'sensor'",
        ),
        (
            format!("render {out} --checker --size 10by20 -o {d}"),
            "WIDTHxHEIGHT",
        ),
        (
            format!("render {out} --checker --background 1,2 -o {d}"),
            "R,G,B",
        ),
        (format!("render {out} --checker --fov 40 -o {d}"), "fov"),
        (
            format!("render {out} --video /nonexistent/*.png -o {d}"),
            "does not exist",
        ),
        (format!("render {empty} --checker -o {d}"), "report.json"),
        (format!("overlay {empty} -o {d}"), "report.json"),
        (format!("overlay {clouds} -o {d}"), "needs range images"),
        (
            format!("overlay {out} -o {d} --sequence {empty}"),
            "no folder of range images",
        ),
    ] {
        fails_with(&line, needle);
    }
}
