//! The capture summary's quality lines and warnings, from the report's `fit_quality` figures:
//! enough to tell a good capture from a wrong surface, wrong depth units or a wrong camera
//! without ground truth.

use drape::capture::CaptureReport;
use drape::fit::material::CLOTH_INEXTENSIBILITY_WEIGHT;
use drape::fit::quality::median;
use drape::fit::{FitQuality, FrameStatus};

/// Coverage under this share of the selected surface's points is warned about.
pub const COVERAGE_WARNING: f64 = 0.9;

/// A re-initialisation that changes the mesh's size by more than this share is warned about.
pub const SIZE_CHANGE_WARNING: f64 = 0.05;

/// Range images: a sheet whose median distance from the sensor is outside this range, metres,
/// is warned about. A sheet captured for its shape is within a few metres of a depth camera, so
/// a distance beyond it most likely comes from a wrong `--depth-scale` (TUM RGB-D's 5000 read as
/// millimetres puts a sheet at 1 m 5 m away).
pub const PLAUSIBLE_DISTANCE: [f64; 2] = [0.15, 4.0];

fn fitted(r: &CaptureReport) -> impl Iterator<Item = (usize, &FitQuality)> {
    r.frames
        .iter()
        .filter(|f| f.status == FrameStatus::Fitted)
        .filter_map(|f| f.fit_quality.as_ref().map(|q| (f.index, q)))
}

/// A length in the capture's units: millimetres for range images (metres), plain numbers for
/// clouds (the file's units).
pub fn length(r: &CaptureReport, v: f64, precision: usize) -> String {
    if r.layout == "range" {
        format!("{:.*} mm", precision, 1e3 * v)
    } else {
        format!("{v:.*} (cloud units)", precision + 3)
    }
}

/// The summary's lines on the sheet and the fit: the developed size, the distance and the
/// medians of the fit-quality figures over the fitted frames.
pub fn quality_lines(r: &CaptureReport) -> Vec<String> {
    let q: Vec<&FitQuality> = fitted(r).map(|(_, q)| q).collect();
    if q.is_empty() {
        return Vec::new();
    }
    let m = |f: &dyn Fn(&FitQuality) -> f64| median(&q.iter().map(|x| f(x)).collect::<Vec<_>>());
    let unit = if r.layout == "range" { " m" } else { "" };
    let size = match r.developed_size {
        Some([w, h]) => format!("{w:.3} x {h:.3}{unit} developed, "),
        None => String::new(),
    };
    vec![
        format!(
            "sheet        {size}{:.3}{unit} from the {} (median)",
            m(&|x| x.distance),
            if r.layout == "range" {
                "sensor"
            } else {
                "origin"
            }
        ),
        format!(
            "fit quality  data to mesh {} RMS, {} p95; coverage {:.1}%; |stretch| {:.2}% mean, \
             {:.2}% max (medians over {} fitted frames)",
            length(r, m(&|x| x.data_to_mesh_rms), 2),
            length(r, m(&|x| x.data_to_mesh_p95), 2),
            100.0 * m(&|x| x.data_coverage),
            100.0 * m(&|x| x.stretch_mean_abs),
            100.0 * m(&|x| x.stretch_max_abs),
            q.len()
        ),
    ]
}

/// Frames fitted without colour whose grid has both ends turned away from the sensor
/// (`fit_quality.ends_turned_away`): where the mesh lies along the surface between them is held
/// only by the temporal term there.
fn ends_turned_warning(r: &CaptureReport) -> Option<String> {
    let frames: Vec<usize> = r
        .frames
        .iter()
        .filter(|f| f.status == FrameStatus::Fitted && f.cost_after.appearance.is_none())
        .filter(|f| f.fit_quality.is_some_and(|q| q.ends_turned_away))
        .map(|f| f.index)
        .collect();
    let (first, last) = (frames.first()?, frames.last()?);
    Some(format!(
        "in {} fitted frames (the first {first}, the last {last}) both ends of the sheet are \
         turned more than {:.0} degrees from the sensor (a roll seen from its side): depth does \
         not show where the sheet lies along its surface between them, and the mesh may slide \
         along it (up to 15 mm on the generated roll); colour images (SEQ/color/) hold it",
        frames.len(),
        drape::fit::quality::ENDS_TURNED_DEGREES
    ))
}

/// Frames whose mask lies inside the sheet's depth edge on opposite sides
/// (`region.inset_all_round`), when they are at least half the frames with a region: their
/// boundary points are left where the mask puts them.
fn mask_inset_warning(r: &CaptureReport) -> Option<String> {
    let regions: Vec<_> = r.frames.iter().filter_map(|f| f.region.as_ref()).collect();
    let insets: Vec<f64> = regions.iter().filter_map(|g| g.inset_all_round).collect();
    if insets.is_empty() || 2 * insets.len() < regions.len() {
        return None;
    }
    let inset = median(&insets);
    Some(format!(
        "in {} of {} frames the mask lies inside the sheet's depth edge on opposite sides (by \
         {inset:.1} pixels, median): an eroded mask, or a sensor that widens depth edges onto \
         the background; the border is left where the mask puts it, so with an eroded mask the \
         mesh stops that far short of the sheet's edge",
        insets.len(),
        regions.len()
    ))
}

/// Frames placed anew that the tracking-health rule still finds lost (`still_lost`): their
/// count, and the first with its reason.
fn still_lost_warning(r: &CaptureReport) -> Option<String> {
    let still_lost: Vec<_> = r
        .frames
        .iter()
        .filter_map(|f| Some((f, f.still_lost.as_ref()?)))
        .collect();
    let (first, why) = still_lost.first()?;
    Some(format!(
        "{} frames placed anew are still lost by the tracking-health rule (first: frame {} ({}), \
         {why}): their meshes may be off the sheet",
        still_lost.len(),
        first.index,
        first.name
    ))
}

/// Warnings about the fit: coverage under [`COVERAGE_WARNING`] in some frame, and a
/// re-initialisation that changed the mesh's size by more than [`SIZE_CHANGE_WARNING`] from the
/// previous fitted frame's.
pub fn warnings(r: &CaptureReport) -> Vec<String> {
    let mut out = Vec::new();
    let all: Vec<(usize, &FitQuality)> = fitted(r).collect();
    let low: Vec<&(usize, &FitQuality)> = all
        .iter()
        .filter(|(_, q)| q.data_coverage < COVERAGE_WARNING)
        .collect();
    if let Some((k, q)) = low
        .iter()
        .min_by(|a, b| a.1.data_coverage.total_cmp(&b.1.data_coverage))
    {
        // A stiff mesh cannot follow a sheet that stretches (measured: the generated `wave`,
        // stretching by up to 10 %, leaves 9 of 30 frames under 90 % with `paper` and none with
        // `cloth`).
        let stiff = r.options.weights.inextensibility > CLOTH_INEXTENSIBILITY_WEIGHT;
        out.push(format!(
            "data coverage under {:.0}% in {} of {} fitted frames (lowest {:.1}% at frame {k}): \
             the mesh leaves part of the selected surface uncovered; check the surface, \
             --depth-scale and intrinsics.json{}",
            100.0 * COVERAGE_WARNING,
            low.len(),
            all.len(),
            100.0 * q.data_coverage,
            if stiff {
                format!(
                    "; a sheet that stretches (cloth) needs --material cloth (lambda_x \
                     {CLOTH_INEXTENSIBILITY_WEIGHT}, here {})",
                    r.options.weights.inextensibility
                )
            } else {
                String::new()
            }
        ));
    }
    let first = r
        .frames
        .iter()
        .find(|f| f.status == FrameStatus::Fitted && f.region.is_some());
    if let Some(f) = first.filter(|f| f.region.as_ref().is_some_and(|g| g.border > 0.0)) {
        out.push(format!(
            "the sheet runs along the image's border in frame {} ({}), where the grid was \
             placed: a sheet that goes on beyond the view is captured to the view's edge only",
            f.index, f.name
        ));
    }
    let distance = median(&all.iter().map(|(_, q)| q.distance).collect::<Vec<_>>());
    let [near, far] = PLAUSIBLE_DISTANCE;
    if r.layout == "range" && !all.is_empty() && !(near..=far).contains(&distance) {
        out.push(format!(
            "the sheet is {distance:.2} m from the sensor (median), outside the {near}-{far} m a \
             sheet is usually captured at: check --depth-scale ({} depth units per metre)",
            r.read.depth_scale
        ));
    }
    out.extend(residual_warning(r));
    out.extend(ends_turned_warning(r));
    out.extend(still_lost_warning(r));
    out.extend(mask_inset_warning(r));
    let mut previous: Option<[f64; 2]> = None;
    for f in r.frames.iter().filter(|f| f.status == FrameStatus::Fitted) {
        let Some(q) = &f.fit_quality else { continue };
        if let (Some(why), Some(p)) = (&f.reinitialised, previous) {
            let change = (0..2)
                .map(|i| q.mesh_size[i] / p[i] - 1.0)
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(0.0);
            if change.abs() > SIZE_CHANGE_WARNING {
                out.push(format!(
                    "frame {} ({}) was re-initialised ({why}) and the sheet's size changed by \
                     {:+.1}% ({:.3} x {:.3} to {:.3} x {:.3})",
                    f.index,
                    f.name,
                    100.0 * change,
                    p[0],
                    p[1],
                    q.mesh_size[0],
                    q.mesh_size[1]
                ));
            }
        }
        previous = Some(q.mesh_size);
    }
    out
}

/// The data lie farther from the mesh than the sensor's noise explains: the rule of
/// [`drape::fit::folds::unexplained`] on the medians, over the fitted frames, of the data's
/// distance and of the noise as delivered (`Region::delivered_noise`); frames without a
/// measured noise (clouds with `boundary` flags) are left out.
fn residual_warning(r: &CaptureReport) -> Option<String> {
    let (d, sigma, frames) = residual_medians(r)?;
    if !drape::fit::folds::unexplained(d, sigma) {
        return None;
    }
    Some(format!(
        "the data lie {} RMS from the mesh, {:.1}x the depth noise ({}; medians over {} fitted \
         frames): the mesh does not follow the sheet's shape. Folds much smaller than the sheet \
         need a lower --bending-weight (its smoothing grows with the sheet's size; README, \
         \"Sheet size and the bending weight\"), a sheet that stretches --material cloth, and \
         folds a few grid spacings long a denser --grid",
        length(r, d, 2),
        d / sigma,
        length(r, sigma, 2),
        frames
    ))
}

/// The medians, over the fitted frames with a measured noise, of the data's distance from the
/// mesh and of the delivered noise, and the number of those frames; `None` without any.
fn residual_medians(r: &CaptureReport) -> Option<(f64, f64, usize)> {
    let (residuals, noise): (Vec<f64>, Vec<f64>) = r
        .frames
        .iter()
        .filter(|f| f.status == FrameStatus::Fitted)
        .filter_map(|f| {
            let q = f.fit_quality.as_ref()?;
            Some((q.data_to_mesh_rms, f.region.as_ref()?.delivered_noise()?))
        })
        .unzip();
    (!residuals.is_empty()).then(|| (median(&residuals), median(&noise), residuals.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape::capture::{self, ObjWriter};
    use drape::fit::CaptureOptions;
    use drape::io::sequence::{ReadOptions, Sequence};
    use drape::synth::{self, SynthKind, SynthOptions};

    /// The median data-to-mesh RMS over the depth noise, and the report, of a 3-frame capture
    /// of an isometric wave (wavelength 0.25 m) on a sheet of `sheet` metres, with the bending
    /// weight kept as given.
    fn wave_capture(sheet: &str) -> (f64, CaptureReport) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("seq");
        let pairs = [
            ("frames", serde_json::json!(3)),
            ("sheet", serde_json::json!(sheet)),
        ];
        let opts = synth::named::from_pairs(pairs).unwrap();
        synth::write(&synth::generate(SynthKind::IsoWave, &opts).unwrap(), &dir).unwrap();
        let seq = Sequence::open(&dir, ReadOptions::default()).unwrap();
        let mut objs = ObjWriter::new(&tmp.path().join("out")).unwrap();
        // The sheet's own bending (the first frame's rule of `fit::folds` would lower it).
        let options = CaptureOptions {
            fold_bending: false,
            ..CaptureOptions::default()
        };
        let r = capture::run(&seq, options, &mut [&mut objs], &mut |_| {}).unwrap();
        let (d, noise, frames) = residual_medians(&r).unwrap();
        assert_eq!(frames, 3);
        (d / noise, r)
    }

    #[test]
    fn data_the_mesh_does_not_follow_is_warned_about() {
        // The default 0.32 x 0.24 m sheet: the fit follows the wave (measured ratio 1.21).
        let (ratio, r) = wave_capture("0.32x0.24");
        assert!(ratio < 1.35, "ratio {ratio}");
        assert!(warnings(&r).is_empty(), "{:?}", warnings(&r));
        // 0.6 x 0.45 m: the bending, relative to the sheet's size, is 12 times stiffer against
        // the same wave, and the mesh flattens it (measured ratio 3.2).
        let (ratio, r) = wave_capture("0.6x0.45");
        assert!(ratio > 2.5, "ratio {ratio}");
        let w = warnings(&r);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("depth noise (1.0") && w[0].contains("--bending-weight"),
            "{w:?}"
        );
        // Three times the noise explains the distances; averaged over 3x3 pixels it does not.
        let mut noisy = r.clone();
        let regions = noisy.frames.iter_mut().filter_map(|f| f.region.as_mut());
        regions.for_each(|g| g.depth_noise = g.depth_noise.map(|s| 3.0 * s));
        assert!(warnings(&noisy).is_empty(), "{:?}", warnings(&noisy));
        let regions = noisy.frames.iter_mut().filter_map(|f| f.region.as_mut());
        regions.for_each(|g| g.smoothing_radius = 1);
        assert_eq!(warnings(&noisy).len(), 1);
    }

    /// A 5x6 capture of `frames` frames of the generated `flat` at quarter resolution, with
    /// the folder it was written to.
    fn flat_capture(frames: usize) -> (tempfile::TempDir, CaptureReport) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("seq");
        let seq =
            synth::generate(SynthKind::Flat, &SynthOptions::quarter_resolution(frames)).unwrap();
        synth::write(&seq, &dir).unwrap();
        let seq = Sequence::open(&dir, ReadOptions::default()).unwrap();
        let options = CaptureOptions {
            rows: 5,
            cols: 6,
            ..CaptureOptions::default()
        };
        let mut objs = ObjWriter::new(&tmp.path().join("out")).unwrap();
        let r = capture::run(&seq, options, &mut [&mut objs], &mut |_| {}).unwrap();
        (tmp, r)
    }

    #[test]
    fn ends_turned_away_without_colour_are_warned_about() {
        let (_tmp, mut r) = flat_capture(4);
        assert!(ends_turned_warning(&r).is_none());
        for k in [1, 3] {
            r.frames[k].fit_quality.as_mut().unwrap().ends_turned_away = true;
        }
        let w = ends_turned_warning(&r).expect("two frames turned away");
        assert!(
            w.starts_with("in 2 fitted frames (the first 1, the last 3) both ends")
                && w.contains("70 degrees")
                && w.contains("SEQ/color/"),
            "{w}"
        );
        assert!(warnings(&r).contains(&w));
        // Frames fitted with the appearance term are held by it.
        for k in [1, 3] {
            r.frames[k].cost_after.appearance = Some(0.0);
        }
        assert!(ends_turned_warning(&r).is_none());
    }

    #[test]
    fn low_coverage_and_a_size_change_at_a_reinitialisation_are_warned() {
        let (_tmp, mut r) = flat_capture(3);
        assert!(warnings(&r).is_empty(), "{:?}", warnings(&r));
        let lines = quality_lines(&r);
        assert!(lines[0].contains("developed") && lines[1].contains("coverage"));
        let q = r.frames[1].fit_quality.as_mut().unwrap();
        q.data_coverage = 0.5;
        let q = r.frames[2].fit_quality.as_mut().unwrap();
        q.mesh_size[0] *= 1.08;
        r.frames[2].reinitialised = Some("tracking lost".into());
        let w = warnings(&r);
        assert_eq!(w.len(), 2, "{w:?}");
        // A sheet 5 m away (depth in units of 0.2 mm read as millimetres).
        let mut far = r.clone();
        for f in &mut far.frames {
            if let Some(q) = f.fit_quality.as_mut() {
                q.distance *= 5.0;
            }
        }
        // A first frame whose sheet touches the image's border.
        let mut cut = r.clone();
        let g = cut.frames[0].region.get_or_insert_with(|| {
            serde_json::from_str(
                "{\"size\":1,\"distance\":1.0,\"share\":0.1,\"candidates\":1,\"foreground\":true}",
            )
            .unwrap()
        });
        g.border = 0.02;
        let wc = warnings(&cut);
        assert!(
            wc.len() == 3 && wc[1].contains("border in frame 0"),
            "{wc:?}"
        );
        let wf = warnings(&far);
        assert!(
            wf.len() == 3 && wf[1].contains("check --depth-scale (1000 depth units"),
            "{wf:?}"
        );
        assert!(
            w[0].contains("under 90% in 1 of 3") && w[0].contains("frame 1"),
            "{w:?}"
        );
        // The default `paper` mesh is stiff: the warning names the cloth preset; a capture
        // with the cloth's weight does not.
        assert!(
            w[0].contains("--material cloth (lambda_x 0.3, here 10)"),
            "{w:?}"
        );
        let mut cloth = r.clone();
        cloth.options.weights.inextensibility = CLOTH_INEXTENSIBILITY_WEIGHT;
        let wl = warnings(&cloth);
        assert!(
            wl[0].contains("under 90%") && !wl[0].contains("cloth"),
            "{wl:?}"
        );
        assert!(
            w[1].contains("frame 2") && w[1].contains("size changed by +8."),
            "{w:?}"
        );
    }

    #[test]
    fn a_frame_still_lost_after_its_placement_is_warned() {
        let (_tmp, mut r) = flat_capture(3);
        assert!(warnings(&r).is_empty(), "{:?}", warnings(&r));
        assert!(r.frames.iter().all(|f| f.still_lost.is_none()));
        r.frames[2].reinitialised = Some("tracking lost".into());
        r.frames[2].still_lost = Some("58% of border vertices matched".into());
        let w = warnings(&r);
        assert!(
            w.len() == 1
                && w[0].starts_with("1 frames placed anew are still lost")
                && w[0].contains("frame 2 (000002), 58% of border"),
            "{w:?}"
        );
    }
}
