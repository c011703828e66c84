"""How much ``--excursions`` depends on its costs: each changed by half, on the real logs.

Run from the repository root::

    python benchmarks/excursion_sweep.py              # aces, intel, fr079

For each setting of :func:`hallsnap.search.excursions.snap_excursions` (as is; the cost of
an excursion, its cost per metre, its landing spread and its bonus for coming back where
it left at half and 1.5 times, and no such bonus; at most 4 or 12 chords per excursion),
``snap_odometry(..., excursions=True, open_end=True)`` from the first ground-truth pose,
and the share of ground-truth keyframes within 2 m (all / on corridors), as in
``benchmarks/real_logs.py``.  A markdown table goes to stdout.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Any

import numpy as np

import hallsnap
import hallsnap.pipeline as pipeline
from hallsnap.search import excursions

sys.path.insert(0, str(Path(__file__).resolve().parent))
from real_data import DATA, LOGS, load_log  # next to this script
from real_logs import score  # next to this script

SETTINGS: list[tuple[str, dict[str, Any]]] = [
    ("as is", {}),
    ("cost x0.5", {"cost": 1.0}),
    ("cost x1.5", {"cost": 3.0}),
    ("per metre x0.5", {"cost_per_m": 0.3}),
    ("per metre x1.5", {"cost_per_m": 0.9}),
    ("landing sigma x0.5", {"landing_sigma_m": 0.375}),
    ("landing sigma x1.5", {"landing_sigma_m": 1.125}),
    ("at most 4 chords", {"max_segments": 4}),
    ("at most 12 chords", {"max_segments": 12}),
    ("same-door bonus x0.5", {"same_door_bonus": 0.5}),
    ("same-door bonus x1.5", {"same_door_bonus": 1.5}),
    ("no same-door bonus", {"same_door_bonus": 0.0}),
]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", default=",".join(LOGS), help="comma-separated, of " + ",".join(LOGS))
    ap.add_argument("--data", type=Path, default=DATA)
    args = ap.parse_args(argv)
    logs = [load_log(name, args.data) for name in args.logs.split(",")]
    search = excursions.snap_excursions
    print("| setting | " + " | ".join(log.name for log in logs) + " |")
    print("|---|" + "---:|" * len(logs))
    rows = []
    for label, knobs in SETTINGS:
        setattr(pipeline, "snap_excursions", functools.partial(search, **knobs))  # noqa: B010
        cells = []
        for log in logs:
            starts = hallsnap.start_at_pose(log.hmap, *log.gt[0, 1:4])
            match = hallsnap.snap_odometry(
                log.hmap, log.odometry, starts, excursions=True, open_end=True
            )
            s = score(log, match.path.t, match.path.x, match.path.y, 0.0)
            cells.append((100 * s.within_2m, 100 * s.within_2m_corridor))
        rows.append(cells)
        print(f"| {label} | " + " | ".join(f"{a:.0f} / {c:.0f} %" for a, c in cells) + " |")
    mean = np.mean(np.array(rows), axis=0)
    print("| mean | " + " | ".join(f"{a:.1f} / {c:.1f} %" for a, c in mean) + " |")
    setattr(pipeline, "snap_excursions", search)  # noqa: B010


if __name__ == "__main__":
    main()
