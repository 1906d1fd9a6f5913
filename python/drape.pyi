"""drape: capture the time-varying 3D shape of a deforming sheet from range images or point clouds.

Keyword options are the long options of ``drape capture`` with underscores
(``temporal_weight=0.01``, ``stride=1``, ``no_mask=True``, ``layout="clouds"``). A bad option
raises ValueError and a file problem OSError (FileExistsError for a folder that already holds
a sequence or a capture), with the command line's messages. The GIL is
released while drape works.
"""

from os import PathLike
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike]

class Intrinsics:
    """A pinhole camera: image size and focal lengths / principal point, in pixels."""

    def __init__(
        self, width: int, height: int, fx: float, fy: float, cx: float, cy: float
    ) -> None: ...
    @staticmethod
    def from_json(path: _Path) -> "Intrinsics":
        """Reads an Open3D PinholeCameraIntrinsic JSON file (a sequence's intrinsics.json)."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...

class Capture:
    """The result of :func:`capture`."""

    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """Every frame's mesh, shape (frames, rows, cols, 3), metres for range images; NaN for a
        skipped frame."""
    @property
    def status(self) -> list[str]:
        """Per frame: "fitted", "carried" or "skipped"."""
    @property
    def report(self) -> dict[str, Any]:
        """The report (the content of report.json)."""
    @property
    def faces(self) -> npt.NDArray[np.int64]:
        """Triangles, shape (F, 3), indices into ``vertices[k].reshape(-1, 3)``."""
    def __len__(self) -> int: ...

def capture(
    seq: _Path,
    out: Optional[_Path] = None,
    *,
    grid: Tuple[int, int] = (15, 20),
    **options: Any,
) -> Capture:
    """Captures the sequence folder ``seq`` (intrinsics.json + depth/*.png [+ mask/*.png], or
    clouds/*.ply). With ``out``, writes the folder ``drape capture SEQ -o OUT`` writes
    (frames/NNNNNN.obj, report.json, the checkpoint); a folder that already holds a capture is
    refused (FileExistsError) unless ``force=True`` (replace it) or ``resume=True``. Options
    also include ``strict``."""

class Tracker:
    """A live tracker: frames handed over one at a time, as a camera SDK delivers them. It uses
    the folder reader's conversion and fitting, so it gives the meshes of :func:`capture`."""

    def __init__(
        self,
        intrinsics: Optional[Intrinsics] = None,
        *,
        grid: Tuple[int, int] = (15, 20),
        depth_scale: float = 1000.0,
        **options: Any,
    ) -> None: ...
    def track(
        self,
        depth: npt.NDArray[Union[np.uint16, np.float32, np.float64]],
        mask: Optional[npt.NDArray[Union[np.bool_, np.uint8]]] = None,
        color: Optional[npt.NDArray[np.uint8]] = None,
    ) -> npt.NDArray[np.float64]:
        """Fits the next frame. ``depth``: (height, width) uint16 in depth units
        (``depth_scale`` per metre, 0 = none) or float32/float64 in metres (NaN or <= 0 = none);
        ``mask``: (height, width) bool or uint8, non-zero = the sheet; ``color``: the colour
        image registered to the depth, (height, width, 3) uint8 RGB or (height, width) grey,
        for the appearance term (as a sequence's color/ folder). Returns the mesh,
        (rows, cols, 3) float64; NaN before the first fitted frame. A frame that cannot be
        fitted carries the previous mesh (see :attr:`summary`). C-ordered arrays are read in
        place while the GIL is released: do not change them from another thread until
        ``track`` returns."""
    def track_points(
        self,
        points: npt.NDArray[np.float64],
        boundary: Optional[Union[npt.NDArray[np.bool_], Sequence[bool]]] = None,
    ) -> npt.NDArray[np.float64]:
        """Fits the next frame from an (N, 3) cloud; ``boundary``: N flags of the outer contour
        (found from the points when not given). Points with a NaN or infinite coordinate are
        dropped and counted in the summary's ``non_finite_points``."""
    @property
    def summary(self) -> Optional[dict[str, Any]]:
        """The last frame's summary, as an entry of ``report["frames"]``."""
    @property
    def frames(self) -> int:
        """Frames handed over so far."""
    @property
    def faces(self) -> npt.NDArray[np.int64]:
        """Triangles, shape (F, 3), indices into ``mesh.reshape(-1, 3)``."""

def faces(rows: int, cols: int) -> npt.NDArray[np.int64]:
    """Triangles of a rows x cols grid, (F, 3) indices into the row-major vertices."""

def read_obj(path: _Path) -> npt.NDArray[np.float64]:
    """Reads a grid mesh OBJ written by drape: (rows, cols, 3) float64."""

def read_depth(path: _Path) -> npt.NDArray[np.uint16]:
    """Reads a 16-bit depth PNG (a sequence's depth/*.png): (height, width), raw units."""

def read_mask(path: _Path) -> npt.NDArray[np.bool_]:
    """Reads a mask PNG (a sequence's mask/*.png): (height, width), True = the sheet."""

def read_color(path: _Path) -> npt.NDArray[np.uint8]:
    """Reads a colour PNG (a sequence's color/*.png): (height, width, 3) RGB."""

def synth(
    kind: str, seq: _Path, frames: int = 30, force: bool = False, **options: Any
) -> None:
    """Writes a generated sequence (kind "flat", "bend", "wave", "curl", "isowave", "blanket"
    or "roll") with exact ground truth, as ``drape synth``. A folder holding a sequence is
    refused unless ``force``. Options are ``drape synth``'s long options with underscores:
    seed, clean, noise_mm, depth_step_mm (disparity levels' spacing at 1 m, millimetres),
    edge_widening (pixels of foreground widening at depth edges),
    sensor ("standard", "stereo", "light", "structured"), color, color_noise,
    color_blur, no_background, hand, box_mask, mask_offset ("3,-2" or (3, -2) pixels), mask_inset,
    near_box, scene_clouds, sparse_cloud, camera
    ("320x240" or (320, 240): the image size, the focal length scaled with it), focal
    (pixels), sheet ("0.16x0.12" or (0.16, 0.12) metres), distance (metres), turn (degrees);
    and the generator's other fields by
    name: width, height, fx, fy, cx, cy (the camera), sheet_width, sheet_height (metres),
    truth_rows, truth_cols."""

def evaluate(seq: _Path, out: _Path) -> dict[str, Any]:
    """Scores the capture in ``out`` against the ground truth of ``seq``, as ``drape eval``."""
