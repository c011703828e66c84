"""Speed of the searches beyond greedy (issue targets in brackets).

- global search on a 7 x 7 grid (49 intersections) [>= 100,000 segments/s];
- global search, 1,000 segments on a 100 x 100 grid (10,000 intersections) [< 1 s];
- global search from an unknown start (``--start auto``) on the office map, a 20-segment
  walk [< 1 s];
- beam search (K = 5) and greedy on the first, for comparison.

Segments follow the paper's simulation (one per hallway, motion +-10 %, rotation
+-0.3 rad, seeded).  Run from the repository root: ``python benchmarks/bench_search.py``.
Each global figure is the whole ``snap`` call, first in the process (numba loaded from its
disk cache) and again (warm); the search alone (``viterbi``) is shown with the compiled
step and with the numpy one.  ``--cold`` compiles numba afresh into an empty cache, to
time the very first call in a new environment.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hallsnap import HallwayMap, Segment, Start, snap, start_at_node
from hallsnap.io import read_map
from hallsnap.search import default_metric, longest_run_m
from hallsnap.search.kernels import compiled_available
from hallsnap.search.metrics import resolve_metric
from hallsnap.search.states import StateSpace
from hallsnap.search.viterbi import viterbi
from hallsnap.simulate import random_walk, walk_headings


def grid(n: int, spacing: float = 10.0) -> HallwayMap:
    points = [(f"{r}_{c}", spacing * c, spacing * r) for r in range(n) for c in range(n)]
    halls = [(f"{r}_{c}", f"{r}_{c + 1}") for r in range(n) for c in range(n - 1)]
    halls += [(f"{r}_{c}", f"{r + 1}_{c}") for r in range(n - 1) for c in range(n)]
    return HallwayMap.from_records(points, halls, name=f"grid {n}x{n}")


def segments(hmap: HallwayMap, walk: list[int], rng: np.random.Generator) -> list[Segment]:
    lengths = np.hypot(*np.diff(hmap.xy_m[walk], axis=0).T)
    turns = np.r_[0.0, np.angle(np.exp(1j * np.diff(walk_headings(hmap, walk))))]
    dm = lengths * (1 + rng.uniform(-0.1, 0.1, lengths.size))
    dr = turns + rng.uniform(-0.3, 0.3, lengths.size)
    return [
        Segment(k, float(m), float(r), k, k + 1, float(k), float(k + 1))
        for k, (m, r) in enumerate(zip(dm, dr, strict=True))
    ]


def timed(label: str, run, count: int | None = None) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    result = run()
    s = time.perf_counter() - t0
    rate = f", {count / s:,.0f} segments/s" if count else ""
    score = f"; score {result.score:.2f}" if hasattr(result, "score") else ""
    print(f"{label}: {s:.3f} s{rate}{score}")
    return s


def parts(hmap: HallwayMap, segs: list[Segment], starts: tuple[Start, ...] | None) -> None:
    """Where the time of one global ``snap`` goes, and the search on numba and on numpy."""
    t0 = time.perf_counter()
    moves = hmap.moves(max_length_m=longest_run_m(segs))
    t1 = time.perf_counter()
    space = StateSpace.of(hmap, moves)
    t2 = time.perf_counter()
    print(f"  map.moves {t1 - t0:.3f} s, StateSpace.of {t2 - t1:.3f} s")
    metric = resolve_metric(default_metric("global", None))[1]
    where = [None] if starts is None else list(starts)

    def search(compiled: bool) -> Callable[[], object]:
        return lambda: viterbi(
            hmap, moves, segs, where, metric, open_end=False, space=space, compiled=compiled
        )

    for compiled in [True, False] if compiled_available() else [False]:
        name = "numba" if compiled else "numpy"
        timed(f"  the search alone ({name})", search(compiled), len(segs))


def main() -> int:
    if "--cold" in sys.argv:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="hallsnap-numba-")
    t0 = time.perf_counter()
    have = compiled_available()
    took = time.perf_counter() - t0
    print(f"numba: {'yes' if have else 'no (numpy step)'}, {took:.3f} s to import")
    rng = np.random.default_rng(1)
    small = grid(7)
    walk = random_walk(small, 100_000, rng=rng, start="0_0")
    segs = segments(small, walk, rng)
    starts = start_at_node(small, "0_0", float(walk_headings(small, walk)[0]))
    for when in ("first call", "warm"):
        timed(
            f"global, 7x7 grid, 100,000 segments ({when})",
            lambda: snap(small, segs, starts, method="global"),
            len(segs),
        )
    parts(small, segs, starts)
    timed("beam K=5, same", lambda: snap(small, segs, starts, method="beam"), len(segs))
    timed("greedy, same", lambda: snap(small, segs, starts, method="greedy"), len(segs))

    big = grid(100)
    walk = random_walk(big, 1000, rng=rng, start="50_50")
    segs = segments(big, walk, rng)
    starts = start_at_node(big, "50_50", float(walk_headings(big, walk)[0]))
    timed(
        "global, 100x100 grid (10,000 intersections), 1,000 segments",
        lambda: snap(big, segs, starts, method="global"),
        len(segs),
    )
    parts(big, segs, starts)

    office = read_map(Path(__file__).resolve().parents[1] / "src/hallsnap/data/office.json")
    walk = random_walk(office, 20, rng=rng)
    segs = segments(office, walk, rng)
    timed(
        "global from an unknown start, office map, 20 segments",
        lambda: snap(office, segs, None, method="global"),
    )
    parts(office, segs, None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
