"""Python overhead per frame of drape.Tracker: wall time of `track` minus drape's own time.

    python python/bench_overhead.py [FRAMES]

Generates a sequence (640x480), reads its frames into numpy arrays first (as a camera SDK hands
them over), then times every `tracker.track(depth, mask)` call. drape's own time per frame is
the summary's `times.total` (conversion, boundary detection and fit, measured inside the
library); the rest of the call is the Python layer (argument checks, copies in and out, the
summary). Prints both and the overhead in percent.
"""

import pathlib
import sys
import tempfile
import time

import numpy as np

import drape

frames = int(sys.argv[1]) if len(sys.argv) > 1 else 60
with tempfile.TemporaryDirectory() as tmp:
    seq = pathlib.Path(tmp) / "seq"
    drape.synth("wave", seq, frames=frames)
    k = drape.Intrinsics.from_json(seq / "intrinsics.json")
    data = [
        (drape.read_depth(p), drape.read_mask(seq / "mask" / p.name))
        for p in sorted((seq / "depth").iterdir())
    ]
tracker = drape.Tracker(k)
wall, inside = [], []
for depth, mask in data:
    t = time.perf_counter()
    tracker.track(depth, mask)
    wall.append(time.perf_counter() - t)
    inside.append(tracker.summary["times"]["total"])
wall, inside = np.array(wall), np.array(inside)
overhead = wall - inside
print(f"{frames} frames of 640x480, grid 15x20")
print(f"  call through Python  {1e3 * wall.mean():.3f} ms per frame (median {1e3 * np.median(wall):.3f})")
print(f"  drape's own time     {1e3 * inside.mean():.3f} ms per frame")
print(f"  Python layer         {1e3 * overhead.mean():.3f} ms per frame = "
      f"{100 * overhead.sum() / inside.sum():.2f} % of drape's time")
