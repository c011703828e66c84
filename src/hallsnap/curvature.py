"""Heading drift per metre driven, read off the map's hallway directions.

Wheel odometry whose wheels differ a little in radius turns a little with every metre it
drives: its heading drifts by a steady rate per metre (the intel log: 3.3 degrees to the
right per metre).  Runs along hallways hide that drift, since every run takes the hallway's
direction, but an excursion into a room carries it through (its heading is the dead
reckoning's), and comes out of the room turned.

:func:`curvature_bias` estimates the rate from the log and the map alone: the log is cut
into chords (:func:`hallsnap.segment_chords`), and of every rate on a grid, the one that
turns the most chord length onto the map's hallway directions wins.  Each chord of at least
``min_chord_m`` counts, by its length, how close its direction (from the start heading, its
turns, less the rate times the distance driven to its middle) is to the direction of each
hallway (either way along it), by a von Mises kernel on the doubled angle, weighted by the
hallways' total length in that direction.  That assumes that most of the log's long chords
run along hallways, as they do on the real logs (intel and fr079: within 0.02 degrees per
metre of a fit to the ground truth).  A chord's direction counts modulo a half turn, so on
a regular map a rate that turns every chord by whole half turns fits as well as the true
one: of near-tied peaks of the fit the smallest rate wins, and a rate must fit clearly
better than none.
:func:`without_curvature` takes it out.

Examples
--------
A device drives round a 20 x 10 m loop twice, its odometry turning 3 degrees left per metre:

>>> import numpy as np
>>> from hallsnap import HallwayMap, walk_odometry
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 10), ("D", 0, 10)],
...     [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")])
>>> odo = walk_odometry(hmap, list("ABCDABCDA"), rng=np.random.default_rng(0))
>>> drifting = Odometry(odo.t, odo.dm, odo.dr + np.radians(3.0) * odo.dm)
>>> round(float(np.degrees(curvature_bias(hmap, drifting, 0.0))), 1)
3.0
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.signal import find_peaks  # type: ignore[import-untyped]

from hallsnap.chords import segment_chords
from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry

__all__ = ["curvature_bias", "describe_rate", "without_curvature"]

FloatArray = NDArray[np.float64]

MAX_RATE_RAD_PER_M = np.radians(6.0)  # the rates tried: up to this either way ...
RATE_STEP_RAD_PER_M = np.radians(0.01)  # ... in these steps
KERNEL_RAD = np.radians(10.0)  # how near a hallway's direction a chord counts
MIN_CHORD_M = 1.0  # shorter chords (turning, wobbling) do not count
DIRECTION_STEP_RAD = np.radians(1.0)  # hallway directions closer than this are one
FLAT = 0.5  # a map whose hallways serve every direction this evenly cannot tell a rate
TIE = 0.02  # peaks of the fit within this fraction of the best tie: the smallest wins ...
MIN_GAIN = 0.2  # ... and must score this fraction better than no drift at all
CHUNK_CHORDS = 1024  # chords scored at once (memory: rates x this)


def curvature_bias(
    hmap: HallwayMap,
    odometry: Odometry,
    heading_rad: float,
    *,
    max_rate_rad_per_m: float = MAX_RATE_RAD_PER_M,
    kernel_rad: float = KERNEL_RAD,
    min_chord_m: float = MIN_CHORD_M,
) -> float:
    """The odometry's heading drift per metre driven (rad/m, positive: to the left).

    Parameters
    ----------
    hmap : HallwayMap
    odometry : Odometry
    heading_rad : float
        The device's heading at the start, in the map frame.
    max_rate_rad_per_m, kernel_rad, min_chord_m : float, keyword-only
        The rates tried (up to this either way, in steps of 0.01 degrees per metre), the
        width of the direction kernel, and the shortest chord that counts.

    Returns
    -------
    float
        The drift: what the odometry turns per metre on its own (to take out with
        :func:`without_curvature`).  0 if no chord is long enough to count, if the map's
        hallways point every way (at the kernel's scale), or if no rate fits the map
        ``MIN_GAIN`` (20 %) better than none; of the peaks of the fit within ``TIE`` (2 %)
        of the best, the smallest rate.

    Raises
    ------
    SnapError
        If a tuning value is not positive and finite, or the heading not finite.
    """
    for name, value in (
        ("max_rate_rad_per_m", max_rate_rad_per_m),
        ("kernel_rad", kernel_rad),
        ("min_chord_m", min_chord_m),
    ):
        if not (np.isfinite(value) and value > 0):
            raise SnapError(f"{name}: expected a positive finite value, got {value}")
    if not np.isfinite(heading_rad):
        raise SnapError(f"heading_rad: expected a finite heading, got {heading_rad}")
    length, course, driven = _chords(odometry, min_chord_m)
    direction, weight = _directions(hmap)
    concentration = 1.0 / (2.0 * kernel_rad) ** 2
    if not length.size or _spread_out(direction, weight, concentration):
        return 0.0
    n = int(np.floor(max_rate_rad_per_m / RATE_STEP_RAD_PER_M + 1e-9))
    rates = RATE_STEP_RAD_PER_M * np.arange(-n, n + 1)  # 0 exactly among them
    score = np.zeros(rates.size)
    for a in range(0, length.size, CHUNK_CHORDS):
        part = slice(a, a + CHUNK_CHORDS)
        theta = heading_rad + course[None, part] - rates[:, None] * driven[None, part]
        for h, w in zip(direction.tolist(), weight.tolist(), strict=True):
            near = np.exp(concentration * (np.cos(2.0 * (theta - h)) - 1.0))
            score += w * (near @ length[part])
    return _chosen(rates, score)


def _chosen(rates: FloatArray, score: FloatArray) -> float:
    """The best peak of the fit: of near-ties, the smallest rate; 0 unless it beats 0 clearly.

    A chord's direction counts modulo a half turn, so on a regular map a noise-free log
    fits as well at a rate that turns each chord by whole half turns as at 0.
    """
    if not np.isfinite(score).all():
        return 0.0
    peaks, _ = find_peaks(np.r_[-np.inf, score, -np.inf])
    peaks = peaks - 1  # the rates where the score has a local maximum (plateaus: the middle)
    good = peaks[score[peaks] >= (1.0 - TIE) * score.max()]
    best = int(good[np.argmin(np.abs(rates[good]))])
    at_zero = float(score[int(np.argmin(np.abs(rates)))])
    return float(rates[best]) if score[best] > (1.0 + MIN_GAIN) * at_zero else 0.0


def without_curvature(odometry: Odometry, rate_rad_per_m: float) -> Odometry:
    """``odometry`` with a heading drift of ``rate_rad_per_m`` per metre driven taken out.

    Examples
    --------
    >>> odo = Odometry(np.arange(3.0), np.array([0.0, 1.0, 1.0]), np.array([0.0, 0.1, 0.1]))
    >>> without_curvature(odo, 0.1).dr.tolist()
    [0.0, 0.0, 0.0]
    """
    return Odometry(odometry.t, odometry.dm, odometry.dr - rate_rad_per_m * odometry.dm)


def describe_rate(rate_rad_per_m: float) -> str:
    """A drift per metre in words.

    Examples
    --------
    >>> describe_rate(np.radians(-3.14))
    '3.14 deg/m to the right'
    """
    side = "left" if rate_rad_per_m > 0 else "right"
    return f"{abs(np.degrees(rate_rad_per_m)):.2f} deg/m to the {side}"


def _chords(odometry: Odometry, min_chord_m: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each long chord's length, course from heading 0, and the distance driven to its middle.

    The distance is signed (backing up drives it back), as the drift follows the wheels.
    """
    segments = segment_chords(odometry)
    length = np.array([s.length_m for s in segments])
    course = np.cumsum([s.turn_rad for s in segments])
    driven = np.r_[0.0, np.cumsum(odometry.dm)]
    middle = np.array([0.5 * (driven[s.i_start] + driven[s.i_end]) for s in segments])
    keep = length >= min_chord_m
    return length[keep], course[keep], middle[keep]


def _spread_out(direction: FloatArray, weight: FloatArray, concentration: float) -> bool:
    """Whether the map's hallways point every way, at the kernel's scale.

    Then every chord is near some hallway whatever the rate, and the fit cannot tell one:
    the hallway length near the least-served direction is over ``FLAT`` of that near the
    best-served one.
    """
    phi = np.radians(np.arange(0.0, 180.0, 1.0))
    density = np.exp(concentration * (np.cos(2.0 * (phi[:, None] - direction[None, :])) - 1.0))
    served = density @ weight
    return bool(served.min() > FLAT * served.max())


def _directions(hmap: HallwayMap) -> tuple[FloatArray, FloatArray]:
    """The map's hallway directions (modulo a half turn) and their total length."""
    d = hmap.xy_m[hmap.hallways[:, 1]] - hmap.xy_m[hmap.hallways[:, 0]]
    angle = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    key = np.round(angle / DIRECTION_STEP_RAD).astype(np.int64) % round(np.pi / DIRECTION_STEP_RAD)
    unique, where = np.unique(key, return_inverse=True)
    weight = np.bincount(where, weights=np.hypot(d[:, 0], d[:, 1]))
    return np.asarray(unique * DIRECTION_STEP_RAD, dtype=np.float64), np.asarray(
        weight, dtype=np.float64
    )
