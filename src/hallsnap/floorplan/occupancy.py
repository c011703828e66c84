"""Occupancy grids in the ROS ``map_server`` format: a YAML file beside a PGM or PNG image.

The YAML holds ``image`` (relative to the YAML file), ``resolution`` (metres per cell),
``origin`` (``[x, y, yaw]``: the pose of the lower-left pixel in the map frame),
``negate``, ``occupied_thresh``, ``free_thresh`` and optionally ``mode`` (``trinary``,
the default; ``scale``; ``raw``).  As ROS documents it, a pixel value ``v`` (0-255, the
mean of the channels) becomes ``p = (255 - v) / 255`` (``v / 255`` if ``negate``); a cell
is occupied when ``p > occupied_thresh``, free when ``p < free_thresh`` and unknown
otherwise.  In ``raw`` mode the value is the occupancy in percent (0-100; 255 and other
values are unknown) and is thresholded the same way.  ``scale`` differs from ``trinary``
only in the values ROS publishes between the thresholds, which hallsnap does not use.

The file is read with PyYAML's safe loader (plain data only: no tags that run code), so
any YAML that holds these fields will do: one-line ``[a, b, c]`` lists as ``map_server``
writes them, block-style lists as PyYAML's own ``dump`` writes them, comments, quotes.

Examples
--------
>>> import numpy as np
>>> grid = OccupancyGrid(np.zeros((2, 3), bool), np.ones((2, 3), bool), 0.5, (1.0, 2.0, 0.0))
>>> grid.pixel_to_world(np.array([1]), np.array([0])).tolist()
[[1.25, 2.25]]
>>> [a.tolist() for a in grid.world_to_pixel(np.array([[1.25, 2.25]]))]
[[1], [0]]
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

from hallsnap.errors import InputFileError, MissingExtraError, excerpt
from hallsnap.floorplan.errors import FloorPlanError
from hallsnap.io.atomic import check_readable, open_atomic, write_atomic
from hallsnap.io.text import finite_number

__all__ = ["OccupancyGrid", "read_occupancy", "write_occupancy"]

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MODES = ("trinary", "scale", "raw")
MAX_YAML_BYTES = 1 << 20  # map_server's YAML is a few lines
MAX_RESOLUTION_M = 100.0  # a cell larger than this is no floor plan's
MAX_CELLS = 25_000_000
"""Largest grid read: 5,000 x 5,000 cells, a 500 m square at 10 cm (the ACES floor is
586 x 587 cells).  Building maps from it needs several arrays of this size; a PNG of a
few kB can claim far more (a 9,400 x 9,400 one took 3 GB)."""

REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyGrid:
    """A grid of occupied, free and unknown cells with its place in the map frame.

    Row 0 is the top row of the image (the largest y), as in the PGM; column 0 is the
    left (the smallest x).

    Parameters
    ----------
    occupied, free : ndarray of bool, shape (rows, cols)
        Occupied and free cells; cells that are neither are unknown.
    resolution_m : float
        Side of a cell in metres.
    origin : tuple of float
        ``(x_m, y_m, yaw_rad)``: the pose of the lower-left corner of the lower-left cell.
    """

    occupied: BoolArray
    free: BoolArray
    resolution_m: float
    origin: tuple[float, float, float]

    def __post_init__(self) -> None:
        occ = np.array(self.occupied, dtype=bool)
        free = np.array(self.free, dtype=bool) & ~occ
        if occ.ndim != 2 or occ.shape != free.shape or occ.size == 0:
            raise FloorPlanError(
                f"occupancy grid: expected two equal, non-empty 2-D masks, "
                f"got shapes {occ.shape} and {free.shape}"
            )
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise FloorPlanError(
                f"resolution: expected a positive number, got {self.resolution_m}"
            )
        occ.setflags(write=False)
        free.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        object.__setattr__(self, "free", free)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    @property
    def blocked(self) -> BoolArray:
        """Cells a line of sight may not cross: occupied or unknown."""
        return ~self.free

    def pixel_to_world(
        self, rows: IntArray | FloatArray, cols: IntArray | FloatArray
    ) -> FloatArray:
        """Centres of cells ``(rows[k], cols[k])`` in the map frame, shape (k, 2).

        Fractional rows and columns give points between cell centres.
        """
        u = (np.asarray(cols, dtype=np.float64) + 0.5) * self.resolution_m
        v = (self.shape[0] - np.asarray(rows, dtype=np.float64) - 0.5) * self.resolution_m
        x0, y0, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        return np.stack([x0 + c * u - s * v, y0 + s * u + c * v], axis=-1)

    def world_to_pixel(self, xy_m: FloatArray) -> tuple[IntArray, IntArray]:
        """The ``(rows, cols)`` of the cells holding points ``xy_m``, shape (k, 2).

        Points off the grid get indices out of range; see :meth:`contains`.
        """
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        x0, y0, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = xy[:, 0] - x0, xy[:, 1] - y0
        u, v = c * dx + s * dy, -s * dx + c * dy
        cols = np.floor(u / self.resolution_m).astype(np.int64)
        rows = self.shape[0] - 1 - np.floor(v / self.resolution_m).astype(np.int64)
        return rows, cols

    def contains(self, rows: IntArray, cols: IntArray) -> BoolArray:
        """Whether cells ``(rows, cols)`` lie on the grid."""
        return (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])

    def with_small_holes_filled(self, max_m2: float) -> OccupancyGrid:
        """A copy in which small islands of blocked cells inside free space are free.

        An island is a connected (4-neighbour) group of occupied or unknown cells that does
        not touch the grid's border; one of at most ``max_m2`` square metres is clutter
        (people and furniture seen in the scans, sensor noise, unobserved specks), not a
        wall.

        Examples
        --------
        >>> free = np.ones((5, 5), bool); free[2, 2] = False
        >>> grid = OccupancyGrid(~free, free, 0.1, (0.0, 0.0, 0.0))
        >>> bool(grid.with_small_holes_filled(0.01).free[2, 2])
        True
        >>> bool(grid.with_small_holes_filled(0.001).free[2, 2])
        False
        """
        holes, count = ndimage.label(~self.free)
        sizes = np.bincount(holes.ravel(), minlength=count + 1) * self.resolution_m**2
        small = sizes <= max_m2 + 1e-12
        small[0] = False
        border = np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]])
        small[np.unique(border)] = False
        fill = small[holes]
        return OccupancyGrid(
            self.occupied & ~fill, self.free | fill, self.resolution_m, self.origin
        )


def read_occupancy(path: str | os.PathLike[str]) -> OccupancyGrid:
    """Read a ROS ``map_server`` map: its YAML file and the image it names.

    Raises
    ------
    InputFileError
        The YAML or its image is missing or unreadable.
    FloorPlanError
        Not YAML, YAML that is not a mapping of fields, a missing field, a bad value;
        the message names the file and the line or field.
    MissingExtraError
        Pillow or PyYAML (the ``floorplan`` extra) is not installed.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> grid = OccupancyGrid(np.eye(3, dtype=bool), ~np.eye(3, dtype=bool), 0.1, (0, 0, 0))
    >>> write_occupancy(folder / "m.yaml", grid)
    >>> read_occupancy(folder / "m.yaml").occupied.tolist()[0]
    [True, False, False]
    """
    p = check_readable(path, "map YAML", max_bytes=MAX_YAML_BYTES)
    fields = _parse_yaml(p)
    for key in REQUIRED:
        if key not in fields:
            raise FloorPlanError(
                f"{p}: {key}: missing; map_server maps need {', '.join(REQUIRED)}"
            )
    resolution = _positive(fields["resolution"], p, "resolution")
    if resolution > MAX_RESOLUTION_M:
        raise FloorPlanError(
            f"{p}: resolution: expected at most {MAX_RESOLUTION_M:g} m per cell, got "
            f"{excerpt(fields['resolution'])}"
        )
    origin = _origin(fields["origin"], p)
    negate = _negate(fields["negate"], p)
    occ_t = _fraction(fields["occupied_thresh"], p, "occupied_thresh")
    free_t = _fraction(fields["free_thresh"], p, "free_thresh")
    if free_t > occ_t:
        raise FloorPlanError(
            f"{p}: free_thresh: expected at most occupied_thresh ({occ_t}), got {free_t}"
        )
    mode = str(fields.get("mode", "trinary"))
    if mode not in MODES:
        raise FloorPlanError(f"{p}: mode: expected one of {', '.join(MODES)}, got {excerpt(mode)}")
    image = _image_path(fields["image"], p)
    values = _read_image(image, p)
    occupied, free = _classify(values, mode=mode, negate=negate, occ_t=occ_t, free_t=free_t)
    return OccupancyGrid(occupied, free, resolution, origin)


def write_occupancy(
    path: str | os.PathLike[str], grid: OccupancyGrid, *, image_name: str | None = None
) -> None:
    """Write ``grid`` as a ``map_server`` YAML and a PGM beside it.

    Free cells are 254, occupied 0 and unknown 205, as ``map_saver`` writes them.
    """
    target = Path(path)
    name = image_name or target.with_suffix(".pgm").name
    pixels = np.full(grid.shape, 205, dtype=np.uint8)
    pixels[grid.free] = 254
    pixels[grid.occupied] = 0
    header = f"P5\n{grid.shape[1]} {grid.shape[0]}\n255\n".encode()
    with open_atomic(target.parent / name) as f:
        f.write(header + pixels.tobytes())
    x, y, yaw = grid.origin
    text = (
        f"image: {name}\nresolution: {grid.resolution_m:g}\n"
        f"origin: [{x:.6g}, {y:.6g}, {yaw:.6g}]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
    write_atomic(target, text.encode())


def _parse_yaml(p: Path) -> dict[str, Any]:
    try:
        import yaml
    except ImportError as err:
        raise MissingExtraError(
            "reading map_server YAML needs PyYAML: pip install 'hallsnap[floorplan]'"
        ) from err
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputFileError(f"{p}: expected a UTF-8 YAML map file, got binary data") from err
    try:
        fields = yaml.safe_load(text)
    except RecursionError as err:
        raise FloorPlanError(f"{p}: expected map_server YAML, found nesting too deep") from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise FloorPlanError(f"{p}{where}: expected map_server YAML, {problem}") from err
    if fields is None:
        raise FloorPlanError(f"{p}: expected map_server YAML fields, got an empty file")
    if not isinstance(fields, dict):
        raise FloorPlanError(
            f"{p}: expected map_server YAML fields (key: value), got a {type(fields).__name__}"
        )
    return {str(k): v for k, v in fields.items()}


def _number(value: Any, p: Path, key: str) -> float:
    return finite_number(value, f"{p}: {key}", FloorPlanError)


def _positive(value: Any, p: Path, key: str) -> float:
    x = _number(value, p, key)
    if x <= 0:
        raise FloorPlanError(f"{p}: {key}: expected a positive number, got {excerpt(value)}")
    return x


def _fraction(value: Any, p: Path, key: str) -> float:
    x = _number(value, p, key)
    if not 0.0 <= x <= 1.0:
        raise FloorPlanError(f"{p}: {key}: expected a number in [0, 1], got {excerpt(value)}")
    return x


def _origin(value: Any, p: Path) -> tuple[float, float, float]:
    if not (isinstance(value, list) and len(value) == 3):
        raise FloorPlanError(f"{p}: origin: expected [x, y, yaw], got {excerpt(value)}")
    x, y, yaw = (_number(v, p, "origin") for v in value)
    return (x, y, yaw)


def _negate(value: Any, p: Path) -> bool:
    if value in (0, 1) and not isinstance(value, float):
        return bool(value)
    if isinstance(value, str) and value.lower() in ("true", "false"):
        return value.lower() == "true"
    raise FloorPlanError(f"{p}: negate: expected 0 or 1, got {excerpt(value)}")


def _image_path(value: Any, p: Path) -> Path:
    if not isinstance(value, str) or not value:
        raise FloorPlanError(f"{p}: image: expected a file name, got {excerpt(value)}")
    image = Path(value) if Path(value).is_absolute() else p.parent / value
    try:
        return check_readable(image, "grid image")
    except InputFileError as err:
        missing = not os.path.lexists(image)
        raise InputFileError(f"{p}: image: {image} not found" if missing else str(err)) from err


def _read_image(image: Path, p: Path) -> NDArray[np.float64]:
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError as err:
        raise MissingExtraError(
            "reading occupancy grids needs Pillow: pip install 'hallsnap[floorplan]'"
        ) from err
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # capped below
            im = Image.open(image)
        with im:
            cells = im.size[0] * im.size[1]
            if cells > MAX_CELLS:
                raise FloorPlanError(
                    f"{p}: image: {image} is {im.size[0]} x {im.size[1]} cells; expected at "
                    f"most {MAX_CELLS:,} (crop it, or use a coarser resolution)"
                )
            return _values(im)
    except FloorPlanError:
        raise
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, EOFError) as err:
        # what Pillow raises for an image it cannot decode (a PGM with a bad header
        # raises ValueError or SyntaxError)
        raise FloorPlanError(
            f"{p}: image: {image} is not a readable PGM/PNG image ({type(err).__name__})"
        ) from err
    except Image.DecompressionBombError as err:
        raise FloorPlanError(f"{p}: image: {image}: {err}") from err


def _values(im: Any) -> NDArray[np.float64]:
    """The pixel values 0-255 (for colour, the mean of the channels) as one 2-D array.

    Converted a channel at a time, in bytes: no float copy of every channel.
    """
    mode = im.mode
    rgb = im.convert("RGBA" if "A" in mode else "RGB")
    if mode in ("L", "P", "1", "I", "I;16"):
        return np.asarray(rgb.getchannel(0), dtype=np.float64)
    total = np.zeros((im.size[1], im.size[0]), dtype=np.uint16)
    for band in range(3):
        total += np.asarray(rgb.getchannel(band), dtype=np.uint16)
    return total / 3.0


def _classify(
    values: NDArray[np.float64], *, mode: str, negate: bool, occ_t: float, free_t: float
) -> tuple[BoolArray, BoolArray]:
    if mode == "raw":
        known = values <= 100
        p = np.where(known, values / 100.0, np.nan)
    else:
        p = values / 255.0 if negate else (255.0 - values) / 255.0
    with np.errstate(invalid="ignore"):
        return p > occ_t, p < free_t
