"""The Python package against the command line: same vertices, same errors.

The CLI binary is DRAPE_BIN, else target/release/drape of this repository (built by
`cargo build --release` or `cargo test --release`, as .ci/run does first).
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import drape

REPO = pathlib.Path(__file__).resolve().parents[2]
FRAMES = 60
TOL = 1e-6  # metres


def drape_bin():
    path = pathlib.Path(os.environ.get("DRAPE_BIN", REPO / "target" / "release" / "drape"))
    if not path.is_file():
        pytest.fail(f"{path} not found: run `cargo build --release` first (or set DRAPE_BIN)")
    return str(path)


def cli(*args):
    return subprocess.run([drape_bin(), *map(str, args)], capture_output=True, text=True)


def assert_meshes_equal(c, out):
    """Every frame of capture `c` that has a mesh equals the CLI's OBJ in `out`, within TOL."""
    for k, s in enumerate(c.status):
        if s != "skipped":
            cli_mesh = drape.read_obj(out / "frames" / f"{k:06}.obj")
            assert np.abs(c.vertices[k] - cli_mesh).max() < TOL, k


@pytest.fixture(scope="session")
def sequence(tmp_path_factory):
    """A generated 60-frame sequence and the CLI's capture of it."""
    root = tmp_path_factory.mktemp("drape")
    seq, out = root / "seq", root / "cli"
    drape.synth("wave", seq, frames=FRAMES)
    run = cli("capture", seq, "-o", out, "--quiet")
    assert run.returncode == 0, run.stderr
    status = drape.capture(seq).status  # only to know which frames have a mesh
    cli_vertices = np.full((FRAMES, 15, 20, 3), np.nan)
    for k, s in enumerate(status):
        if s != "skipped":
            cli_vertices[k] = drape.read_obj(out / "frames" / f"{k:06}.obj")
    return seq, out, cli_vertices


def test_capture_equals_cli(sequence, tmp_path):
    seq, _, cli_vertices = sequence
    c = drape.capture(seq)
    assert c.vertices.shape == (FRAMES, 15, 20, 3) and c.vertices.dtype == np.float64
    assert c.status == ["fitted"] * FRAMES
    assert np.nanmax(np.abs(c.vertices - cli_vertices)) < TOL
    assert c.report["totals"]["fitted"] == FRAMES
    assert len(c.report["frames"]) == FRAMES
    # With `out`, the same folder as `drape capture`.
    out = tmp_path / "py"
    c2 = drape.capture(seq, out)
    names = sorted(p.name for p in (out / "frames").iterdir())
    assert names == [f"{k:06}.obj" for k in range(FRAMES)]
    assert (out / "report.json").is_file()
    assert np.array_equal(c2.vertices, c.vertices)
    for k in (0, FRAMES - 1):
        assert np.abs(drape.read_obj(out / "frames" / f"{k:06}.obj") - cli_vertices[k]).max() == 0
    score = drape.evaluate(seq, out)
    assert score["summary"]["scored_frames"] == FRAMES
    assert score["summary"]["rms_mean"] < 0.005  # metres; the README reports the figures


def test_tracker_on_numpy_frames_equals_cli(sequence):
    seq, _, cli_vertices = sequence
    k = drape.Intrinsics.from_json(seq / "intrinsics.json")
    assert (k.width, k.height) == (640, 480)
    tracker = drape.Tracker(k)
    depth_files = sorted((seq / "depth").iterdir())
    assert len(depth_files) == FRAMES
    for i, path in enumerate(depth_files):
        depth = drape.read_depth(path)
        mask = drape.read_mask(seq / "mask" / path.name)
        assert depth.dtype == np.uint16 and mask.dtype == np.bool_
        mesh = tracker.track(depth, mask)
        assert mesh.shape == (15, 20, 3)
        assert np.abs(mesh - cli_vertices[i]).max() < TOL, f"frame {i}"
        assert tracker.summary["status"] == "fitted"
        # A bend faces the sensor: its ends are not turned away (README, `fit_quality`).
        assert tracker.summary["fit_quality"]["ends_turned_away"] is False
    assert tracker.frames == FRAMES
    assert tracker.faces.shape == (2 * 14 * 19, 3)
    # Fortran-ordered and strided arrays (a transpose, loadmat) are read in their logical order.
    for i, path in enumerate(depth_files[:3]):
        depth = drape.read_depth(path)
        mask = drape.read_mask(seq / "mask" / path.name).astype(np.uint8)
        c = drape.Tracker(k) if i == 0 else c
        f = drape.Tracker(k) if i == 0 else f
        a = c.track(depth, mask)
        b = f.track(np.asfortranarray(depth), np.asfortranarray(mask))
        assert np.array_equal(a, b), f"frame {i}"
        assert np.abs(a - cli_vertices[i]).max() < TOL


def test_tracker_dtypes_and_points(sequence):
    seq, _, cli_vertices = sequence
    k = drape.Intrinsics.from_json(seq / "intrinsics.json")
    depth = drape.read_depth(seq / "depth" / "000000.png")
    mask = drape.read_mask(seq / "mask" / "000000.png")
    by_u8 = drape.Tracker(k).track(depth, mask.astype(np.uint8) * 255)
    assert np.abs(by_u8 - cli_vertices[0]).max() < TOL
    # Metres (quantised to 16 bits at 65535 / max depth per metre, a finer step than the file's
    # millimetres): the same surface to 0.1 mm RMS. The finer depths can move a few contour
    # pixels between the edge, occlusion and grazing classes, which moves single border
    # vertices by up to about 1 mm (the sensor noise), hence the looser bound on the worst one.
    for dtype in (np.float32, np.float64):
        metres = drape.Tracker(k).track(depth.astype(dtype) / 1000.0, mask)
        d = np.linalg.norm(metres - cli_vertices[0], axis=-1)
        assert np.sqrt(np.mean(d**2)) < 1e-4
        assert d.max() < 2e-3
    # A cloud with boundary flags.
    t = drape.Tracker(grid=(9, 12))
    xs, ys = np.meshgrid(np.linspace(-0.2, 0.2, 41), np.linspace(-0.15, 0.15, 31))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.0)], axis=1)
    border = (np.abs(np.abs(pts[:, 0]) - 0.2) < 1e-9) | (np.abs(np.abs(pts[:, 1]) - 0.15) < 1e-9)
    mesh = t.track_points(pts, border)
    assert mesh.shape == (9, 12, 3)
    assert np.abs(mesh[..., 2] - 1.0).max() < 1e-3
    assert np.abs(mesh[..., 0]).max() == pytest.approx(0.2, abs=0.01)


def test_errors_match_the_cli(sequence, tmp_path):
    seq, _, _ = sequence
    # A bad value: ValueError with the CLI's message.
    run = cli("capture", seq, "-o", tmp_path / "x", "--stride", "0")
    assert run.returncode != 0
    with pytest.raises(ValueError) as e:
        drape.capture(seq, stride=0)
    assert str(e.value) == "invalid option stride: must be at least 1"
    assert str(e.value) in run.stderr
    with pytest.raises(ValueError, match="temporal-weight"):
        drape.Tracker(temporal_weight=-1.0)
    with pytest.raises(ValueError, match="unknown option"):
        drape.capture(seq, temporal_wieght=0.1)
    with pytest.raises(ValueError, match="stride"):
        drape.capture(seq, stride="two")
    with pytest.raises(ValueError, match="finite"):
        drape.capture(seq, temporal_weight=float("nan"))
    # File problems: OSError with the CLI's message.
    missing = tmp_path / "missing"
    run = cli("capture", missing, "-o", tmp_path / "y")
    with pytest.raises(OSError) as e:
        drape.capture(missing)
    assert str(e.value) in run.stderr and "does not exist" in str(e.value)
    with pytest.raises(OSError, match="intrinsics"):
        drape.Intrinsics.from_json(tmp_path / "intrinsics.json")
    with pytest.raises(OSError):
        drape.read_obj(tmp_path / "none.obj")
    # Frames that do not match the camera.
    k = drape.Intrinsics.from_json(seq / "intrinsics.json")
    t = drape.Tracker(k)
    with pytest.raises(ValueError, match="shape"):
        t.track(np.zeros((10, 10), np.uint16))
    with pytest.raises(ValueError, match="uint16"):
        t.track(np.zeros((480, 640), np.int32))
    with pytest.raises(ValueError, match="mask"):
        t.track(np.zeros((480, 640), np.uint16), np.zeros((480, 640), np.float32))
    with pytest.raises(ValueError, match="intrinsics"):
        drape.Tracker().track(np.zeros((480, 640), np.uint16))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        drape.Tracker().track_points(np.zeros((5, 2)))
    # An empty frame is an outcome, not an error.
    mesh = t.track(np.zeros((480, 640), np.uint16))
    assert np.isnan(mesh).all() and t.summary["status"] == "skipped"


def test_presets_and_solver_by_name_equal_the_cli(sequence, tmp_path):
    seq, _, _ = sequence
    out = tmp_path / "cloth"
    flags = ["--material", "cloth", "--inextensibility-weight", "2", "--solver", "cholesky"]
    run = cli("capture", seq, "-o", out, "--quiet", *flags)
    assert run.returncode == 0, run.stderr
    # The explicit weight overrides the preset even when given before it, as on the CLI.
    c = drape.capture(seq, inextensibility_weight=2.0, material="cloth", solver="cholesky")
    options = json.loads((out / "report.json").read_text())["options"]
    assert c.report["options"] == options
    assert options["weights"]["inextensibility"] == 2.0
    assert options["lm"]["linear_solver"] == "cholesky"
    assert_meshes_equal(c, out)
    with pytest.raises(ValueError, match="cloth"):
        drape.capture(seq, material="rubber")


def test_placement_by_name_equals_the_cli(sequence, tmp_path):
    seq, _, _ = sequence
    # `plane`, the non-default placement, so that the name is seen to be applied.
    out = tmp_path / "plane"
    run = cli("capture", seq, "-o", out, "--quiet", "--placement", "plane")
    assert run.returncode == 0, run.stderr
    c = drape.capture(seq, placement="plane")
    report = json.loads((out / "report.json").read_text())
    assert c.report["options"] == report["options"]
    assert report["options"]["placement"] == "plane"
    assert c.report["placement"] == report["placement"]
    assert report["placement"]["mode"] == "plane" and report["placement"]["fits"] == 1
    assert drape.capture(seq).report["placement"]["mode"] == "grown"
    assert_meshes_equal(c, out)
    with pytest.raises(ValueError, match="placement"):
        drape.capture(seq, placement="sideways")


def test_faces_index_the_vertices():
    f = drape.faces(3, 4)
    assert f.shape == (12, 3) and f.dtype == np.int64
    assert f.min() == 0 and f.max() == 11


def test_tracker_with_colour_equals_cli(tmp_path):
    """Depth, mask and the registered colour image from numpy give the CLI's meshes of the
    same folder with color/; without the colour the meshes differ (the appearance term ran)."""
    seq, out = tmp_path / "seq", tmp_path / "cli"
    run = cli("synth", "blanket", seq, "--frames", 6, "--color")
    assert run.returncode == 0, run.stderr
    run = cli("capture", seq, "-o", out, "--quiet", "--inextensibility-weight", 0.3)
    assert run.returncode == 0, run.stderr
    k = drape.Intrinsics.from_json(seq / "intrinsics.json")
    tracker = drape.Tracker(k, inextensibility_weight=0.3)
    blind = drape.Tracker(k, inextensibility_weight=0.3)
    differs = False
    for i, path in enumerate(sorted((seq / "depth").iterdir())):
        depth = drape.read_depth(path)
        mask = drape.read_mask(seq / "mask" / path.name)
        color = drape.read_color(seq / "color" / path.name)
        assert color.shape == (480, 640, 3) and color.dtype == np.uint8
        mesh = tracker.track(depth, mask, color=color)
        assert np.abs(mesh - drape.read_obj(out / "frames" / path.name.replace(".png", ".obj"))).max() < TOL, f"frame {i}"
        differs |= np.abs(mesh - blind.track(depth, mask)).max() > TOL
    assert differs
    with pytest.raises(ValueError, match="colour image"):
        tracker.track(depth, mask, color=color[:, :-1])


def test_synth_camera_and_sheet_as_on_the_command_line(tmp_path):
    run = cli("synth", "flat", tmp_path / "cli", "--frames", 2, "--camera", "320x240",
              "--focal", 300, "--sheet", "0.2x0.15")
    assert run.returncode == 0, run.stderr
    drape.synth("flat", tmp_path / "py", frames=2, camera=(320, 240), focal=300.0,
                sheet="0.2x0.15")
    for name in ["intrinsics.json", "truth.json", "depth/000001.png", "mask/000001.png"]:
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "py" / name).read_bytes()
    with pytest.raises(ValueError, match="camera"):
        drape.synth("flat", tmp_path / "bad", frames=2, camera="320")


def test_synth_takes_the_cli_options_and_writes_the_same_files(tmp_path):
    flags = ["--sensor", "stereo", "--color", "--color-noise", "1.5", "--hand", "--box-mask",
             "30", "--seed", "4", "--depth-step-mm", "2.9", "--mask-offset", "3,-2",
             "--mask-inset", "1"]
    run = cli("synth", "bend", tmp_path / "cli", "--frames", 3, *flags)
    assert run.returncode == 0, run.stderr
    drape.synth("bend", tmp_path / "py", frames=3, sensor="stereo", color=True,
                color_noise=1.5, hand=True, box_mask=30, seed=4, depth_step_mm=2.9,
                mask_offset=(3, -2), mask_inset=1)
    for sub in ["depth", "mask", "color", "truth"]:
        names = sorted(p.name for p in (tmp_path / "cli" / sub).iterdir())
        assert names == sorted(p.name for p in (tmp_path / "py" / sub).iterdir())
        for n in names:
            a = (tmp_path / "cli" / sub / n).read_bytes()
            assert a == (tmp_path / "py" / sub / n).read_bytes(), f"{sub}/{n}"
    # A folder holding a sequence is refused, as by the CLI, unless force is set.
    with pytest.raises(FileExistsError, match="force"):
        drape.synth("bend", tmp_path / "py", frames=3)
    drape.synth("flat", tmp_path / "py", frames=2, force=True)
    assert len(list((tmp_path / "py" / "depth").iterdir())) == 2
    # So is an output folder holding a capture.
    drape.capture(tmp_path / "py", tmp_path / "out")
    with pytest.raises(FileExistsError, match="force"):
        drape.capture(tmp_path / "py", tmp_path / "out")
    # A colour option without colour images is an error on both paths.
    with pytest.raises(ValueError, match="set color too"):
        drape.synth("bend", tmp_path / "z", frames=2, color_blur=1.0)
    run = cli("synth", "bend", tmp_path / "z", "--frames", 2, "--color-blur", 1.0)
    assert run.returncode != 0 and "set color too" in run.stderr
