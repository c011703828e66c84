"""The development maps marked differently: pieces at doorways, nodes jittered, or both.

Issue 17 asks that a snap not change materially with how the same corridors are marked.
This module makes the re-markings, seeded, from a log's own map and ground truth;
``make_remarked.py`` writes them to ``benchmarks/data/remarked/`` (and checks them), and
:func:`load_remarked` reads them back, so that every benchmark uses the same files.

- **doorways**: every hallway cut into collinear pieces, with a node at each doorway. A
  doorway is where the ground-truth track crosses the corridor's edge (``ON_CORRIDOR_M``
  from the nearest hallway) on its way into a room and on its way back, for every stretch
  off the corridor that goes at least ``ROOM_DEPTH_M`` from it (a room visit, not a wide
  corner); that crossing is projected onto its nearest hallway. Doorways closer than
  ``MIN_PIECE_M`` merge into one node at their mean, and none is put within
  ``MIN_PIECE_M`` of a hallway's end (so every piece is at least that long). A hallway
  with no doorway is cut at seeded random points ``CUT_SPACING_M`` apart, so that every
  map is re-marked (ACES has no room visit).
- **jittered**: every node moved ``JITTER_M`` in a seeded random direction.
- **doorways-jittered**: the doorway pieces, then every node (original and new) jittered;
  the original nodes move exactly as in ``jittered``.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0)], [("A", "B")])
>>> cut = with_cuts(hmap, {0: [5.0, 12.5]}, kinds={0: "d"})
>>> cut.ids, cut.hallway_lengths_m().tolist()
(('A', 'B', 'A-B.d1', 'A-B.d2'), [5.0, 7.5, 7.5])
>>> moved = jittered(hmap, np.random.default_rng(0))
>>> np.round(np.hypot(*(moved.xy_m - hmap.xy_m).T), 6).tolist()
[0.25, 0.25]
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hallsnap import HallwayMap
from hallsnap.io import read_map

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

HERE = Path(__file__).resolve().parent
FOLDER = HERE / "data" / "remarked"
MARKINGS = ("original", "doorways", "jittered", "doorways-jittered")
SEED = 17  # the number; every re-marking's random numbers derive from it
ON_CORRIDOR_M = 1.5  # as benchmarks/real_data.py: a keyframe this close to a hallway is on it
ROOM_DEPTH_M = 2.0  # a stretch off the corridor that goes this far from it is a room visit
MIN_PIECE_M = 2.0  # doorways closer than this merge; no cut this close to a hallway's end
CUT_SPACING_M = (3.0, 6.0)  # random cuts on a hallway without doorways, this far apart
JITTER_M = 0.25  # how far each node moves when jittered
DIGITS = 3  # coordinates written to the millimetre


@dataclass(frozen=True, slots=True)
class Doorway:
    """Where a ground-truth track crosses the corridor's edge, projected onto a hallway.

    Attributes
    ----------
    t_s : float
        When (interpolated between keyframes).
    hallway : int
        The nearest hallway (a row of ``hmap.hallways``).
    offset_m : float
        Metres along it from its first end.
    leaving : bool
        Whether the track goes into the room here (else it comes back).
    """

    t_s: float
    hallway: int
    offset_m: float
    leaving: bool


def project(hmap: HallwayMap, xy: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
    """For each point of ``xy`` (shape (k, 2)): its nearest hallway, offset along it, distance."""
    a = hmap.xy_m[hmap.hallways[:, 0]]
    d = hmap.xy_m[hmap.hallways[:, 1]] - a
    length = np.hypot(d[:, 0], d[:, 1])
    p = xy[:, None, :] - a[None]
    s = np.clip(np.sum(p * d, axis=2) / length**2, 0.0, 1.0)
    gap = np.hypot(*np.moveaxis(p - s[..., None] * d, 2, 0))
    k = np.argmin(gap, axis=1)
    rows = np.arange(len(xy))
    return k, s[rows, k] * length[k], gap[rows, k]


def doorways(hmap: HallwayMap, gt: FloatArray) -> list[Doorway]:
    """The doorways of the room visits in the ground truth ``gt`` (rows ``t, x, y, ...``).

    A room visit is a maximal run of keyframes farther than ``ON_CORRIDOR_M`` from every
    hallway that reaches ``ROOM_DEPTH_M``; its doorways are where the track crosses
    ``ON_CORRIDOR_M`` going out and coming back (one only if the log starts or ends in
    the room).
    """
    gap = project(hmap, gt[:, 1:3])[2]
    off = np.r_[False, gap > ON_CORRIDOR_M, False]
    edges = np.flatnonzero(np.diff(off.astype(np.int8)))
    out = []
    for first, end in zip(edges[::2], edges[1::2], strict=True):  # off: first .. end - 1
        if gap[first:end].max() < ROOM_DEPTH_M:
            continue
        if first > 0:
            out.append(_crossing(hmap, gt, gap, first - 1, first, leaving=True))
        if end < len(gt):
            out.append(_crossing(hmap, gt, gap, end - 1, end, leaving=False))
    return out


def _crossing(
    hmap: HallwayMap, gt: FloatArray, gap: FloatArray, i: int, j: int, *, leaving: bool
) -> Doorway:
    """Where the track between keyframes ``i`` and ``j`` is ``ON_CORRIDOR_M`` off the map."""
    f = (ON_CORRIDOR_M - gap[i]) / (gap[j] - gap[i])
    t, x, y = gt[i, :3] + f * (gt[j, :3] - gt[i, :3])
    k, offset, _ = project(hmap, np.array([[x, y]]))
    return Doorway(float(t), int(k[0]), float(offset[0]), leaving)


def doorway_cuts(hmap: HallwayMap, found: Sequence[Doorway]) -> dict[int, list[float]]:
    """Per hallway, where to cut it: its doorways merged and kept off its ends."""
    lengths = hmap.hallway_lengths_m()
    cuts: dict[int, list[float]] = {}
    for k in sorted({d.hallway for d in found}):
        means = merged([d.offset_m for d in found if d.hallway == k], MIN_PIECE_M)
        kept = [m for m in means if MIN_PIECE_M <= m <= lengths[k] - MIN_PIECE_M]
        if kept:
            cuts[k] = kept
    return cuts


def merged(offsets_m: Sequence[float], gap_m: float) -> list[float]:
    """``offsets_m`` with the closest two merged (at their mean) until all are ``gap_m`` apart.

    Examples
    --------
    >>> merged([0.0, 1.0, 1.5, 3.0, 6.0], 2.0)
    [0.8333333333333334, 3.0, 6.0]
    """
    groups = [[float(v)] for v in sorted(offsets_m)]
    while len(groups) > 1:
        means = np.array([np.mean(g) for g in groups])
        k = int(np.argmin(np.diff(means)))
        if means[k + 1] - means[k] >= gap_m:
            break
        groups[k : k + 2] = [groups[k] + groups[k + 1]]
    return [float(np.mean(g)) for g in groups]


def random_cuts(length_m: float, rng: np.random.Generator) -> list[float]:
    """Cuts ``CUT_SPACING_M`` apart along a hallway, none within ``MIN_PIECE_M`` of its end."""
    out: list[float] = []
    at = float(rng.uniform(*CUT_SPACING_M))
    while at <= length_m - MIN_PIECE_M:
        out.append(at)
        at += float(rng.uniform(*CUT_SPACING_M))
    return out


def with_cuts(
    hmap: HallwayMap, cuts: Mapping[int, Sequence[float]], *, kinds: Mapping[int, str]
) -> HallwayMap:
    """``hmap`` with hallway ``k`` cut at ``cuts[k]`` (metres from its first end).

    A new node is named ``<first>-<second>.<kind><n>``, ``kinds[k]`` its kind, numbered
    from the first end.
    """
    xy = hmap.xy_m.tolist()
    rows = [(i, float(x), float(y)) for i, (x, y) in zip(hmap.ids, xy, strict=True)]
    halls = []
    for k, (a, b) in enumerate(hmap.hallways.tolist()):
        ids, p, q = (hmap.ids[a], hmap.ids[b]), hmap.xy_m[a], hmap.xy_m[b]
        chain = [ids[0]]
        length = float(np.hypot(*(q - p)))
        for n, at in enumerate(sorted(cuts.get(k, ())), start=1):
            x, y = p + (q - p) * (at / length)
            chain.append(f"{ids[0]}-{ids[1]}.{kinds[k]}{n}")
            rows.append((chain[-1], float(x), float(y)))
        chain.append(ids[1])
        halls += list(itertools.pairwise(chain))
    return HallwayMap.from_records(rows, halls, name=hmap.name)


def jittered(hmap: HallwayMap, rng: np.random.Generator) -> HallwayMap:
    """Every node of ``hmap`` moved ``JITTER_M`` in a random direction drawn from ``rng``."""
    return _moved(hmap, _directions(rng, len(hmap)))


def _directions(rng: np.random.Generator, n: int) -> FloatArray:
    phi = rng.uniform(0.0, 2 * np.pi, n)
    return np.asarray(JITTER_M * np.column_stack([np.cos(phi), np.sin(phi)]), dtype=np.float64)


def _moved(hmap: HallwayMap, by: FloatArray) -> HallwayMap:
    xy = hmap.xy_m + by
    return HallwayMap(hmap.ids, xy, hmap.hallways, name=hmap.name)


def remark(
    hmap: HallwayMap, gt: FloatArray, marking: str, *, seed: int = SEED, index: int = 0
) -> HallwayMap:
    """One re-marking of ``hmap`` (a name in :data:`MARKINGS`), rounded to ``DIGITS``.

    ``index`` tells the maps apart in the seed (its position in ``real_data.LOGS``).
    """
    if marking not in MARKINGS:
        raise ValueError(f"marking: expected one of {', '.join(MARKINGS)}, got {marking!r}")
    out = hmap
    n = len(hmap)
    if marking.startswith("doorways"):
        out = pieces(hmap, gt, np.random.default_rng([seed, index, 0]))
    if marking.endswith("jittered"):
        old = _directions(np.random.default_rng([seed, index, 1]), n)
        new = _directions(np.random.default_rng([seed, index, 2]), len(out) - n)
        out = _moved(out, np.vstack([old, new]))
    xy = np.round(out.xy_m, DIGITS)
    return HallwayMap(out.ids, xy, out.hallways, name=f"{hmap.name}-{marking}")


def pieces(hmap: HallwayMap, gt: FloatArray, rng: np.random.Generator) -> HallwayMap:
    """``hmap`` cut at the doorways of ``gt``, and hallways without any at random points."""
    door = doorway_cuts(hmap, doorways(hmap, gt))
    lengths = hmap.hallway_lengths_m()
    spare = {k: random_cuts(float(lengths[k]), rng) for k in range(len(lengths)) if k not in door}
    kinds = {k: "d" if k in door else "r" for k in range(len(lengths))}
    return with_cuts(hmap, {**door, **spare}, kinds=kinds)


def path_of(log: str, marking: str, folder: Path = FOLDER) -> Path:
    """The file of one re-marking (``original``: the example map itself)."""
    if marking == "original":
        return HERE.parent / "examples" / log / "map.json"
    return folder / f"{log}-{marking}.json"


def load_remarked(log: str, marking: str, folder: Path = FOLDER) -> HallwayMap:
    """The map of ``log`` as re-marked by ``marking``, read from the committed file."""
    return read_map(path_of(log, marking, folder))


def bends_deg(hmap: HallwayMap, original: HallwayMap) -> FloatArray:
    """At every node a re-marking added, how far its two pieces bend off straight (deg)."""
    added = [i for i, name in enumerate(hmap.ids) if name not in set(original.ids)]
    out = []
    for i in added:
        ends = hmap.hallways[(hmap.hallways == i).any(axis=1)]
        a, b = (int(e[0] if e[1] == i else e[1]) for e in ends)
        u, v = hmap.xy_m[i] - hmap.xy_m[a], hmap.xy_m[b] - hmap.xy_m[i]
        cos = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
        out.append(float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    return np.array(out)
