"""Speed of ``map check`` and ``map build`` on the inputs that took minutes (issue 18).

    python benchmarks/bench_map_tools.py                    # this checkout
    python benchmarks/bench_map_tools.py --src OTHER/src    # another checkout's code
    python benchmarks/bench_map_tools.py --write            # and update benchmarks/README.md

``check_map`` on a 71 x 71 grid of 10 m hallways (5,041 points, 9,940 hallways) and on
3,600 points scattered over 600 m x 600 m joined to their next (3,599 hallways, many
crossing); ``build_map`` with 300 points on one corridor (walls; and a 0.1 m grid), the
most it takes.  Best of 3, with the peak memory of the process.
"""

from __future__ import annotations

import argparse
import platform
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TITLE = "Speed: map check and map build on large inputs (issue 18)"


def grid_map(n: int):  # type: ignore[no-untyped-def]
    from hallsnap import HallwayMap

    pts = [(f"{r}_{c}", 10.0 * c, 10.0 * r) for r in range(n) for c in range(n)]
    rows = [(f"{r}_{c}", f"{r}_{c + 1}") for r in range(n) for c in range(n - 1)]
    cols = [(f"{r}_{c}", f"{r + 1}_{c}") for r in range(n - 1) for c in range(n)]
    return HallwayMap.from_records(pts, rows + cols)


def scattered_map(n: int):  # type: ignore[no-untyped-def]
    import numpy as np

    from hallsnap import HallwayMap

    xy = np.random.default_rng(18).uniform(0, 600, (n, 2))
    pts = [(f"P{k}", float(x), float(y)) for k, (x, y) in enumerate(xy)]
    return HallwayMap.from_records(pts, [(f"P{k}", f"P{k + 1}") for k in range(n - 1)])


def corridor(n: int, obstacle: str):  # type: ignore[no-untyped-def]
    import numpy as np

    from hallsnap.floorplan.occupancy import OccupancyGrid
    from hallsnap.floorplan.points import MarkedPoint
    from hallsnap.floorplan.walls import Walls

    pts = [MarkedPoint(f"P{i}", 1.0 + i * 0.5, 0.0) for i in range(n)]
    length = 2 + n * 0.5
    if obstacle == "walls":
        return pts, Walls(
            np.array([[[0.0, 1.0], [length, 1.0]], [[0.0, -1.0], [length, -1.0]]]), ()
        )
    free = np.zeros((30, int(length / 0.1) + 10), bool)
    free[5:25, :] = True
    return pts, OccupancyGrid(~free, free, 0.1, (0.0, -1.5, 0.0))


def best(f, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--src", help="the src folder of the code to time (default: this one)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--write", action="store_true")
    args = p.parse_args()
    if args.src:
        sys.path.insert(0, args.src)
    from hallsnap.floorplan import build_map, check_map

    rows = []
    for name, hmap in (
        ("71 x 71 grid", grid_map(71)),
        ("3,600 scattered points", scattered_map(3600)),
    ):
        took = best(lambda h=hmap: check_map(h), args.repeat)
        rows.append((f"`check_map`, {name}", took))
    for obstacle in ("walls", "grid"):
        pts, plan = corridor(300, obstacle)
        took = best(lambda p=pts, o=plan: build_map(p, o), args.repeat)
        rows.append((f"`build_map`, 300 points on a corridor ({obstacle})", took))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lines = ["| what | best |", "|---|---:|", *(f"| {w} | {t:.3f} s |" for w, t in rows)]
    lines.append(f"| peak memory of the process | {peak:.0f} MB |")
    print("\n".join(lines))
    if args.write:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from readme_table import replace_section

        body = [
            "```bash",
            "python benchmarks/bench_map_tools.py --write",
            "```",
            "",
            f"Best of {args.repeat}; Python {platform.python_version()}, "
            f"{time.strftime('%Y-%m-%d')}. "
            "Before (issue 18's report): the grid took 14 s, the 3,600 points 8.4 s and 418 MB "
            "(a Python loop over hallways with numpy on every other one, and a 3,600 x 3,600 "
            "distance matrix for near-duplicates), 1,000 collinear points in `map build` over "
            "60 s (a Python loop over every pair, with numpy on every wall). Now crossings are "
            "candidate pairs from shapely's STRtree, near-duplicates a k-d tree's pairs, and the "
            "build tests every pair's line of sight in batches (an STRtree of the walls; on a "
            "grid, the cells along each line at once) and takes at most 300 points "
            "(`MAX_POINTS`: 1,000 is refused at once).",
            "",
            *lines,
        ]
        replace_section(
            ROOT / "benchmarks" / "README.md",
            "bench_map_tools",
            "\n".join([f"## {TITLE}", "", *body]),
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
