"""Accuracy of the searches at the paper's noise, for the figures in benchmarks/README.md.

At segment level (the paper's model), on the bundled office and 8 x 8 grid maps:
success of each method and metric at motion +-25 %, rotation +-0.8 rad; how often the
true walk is among the top 5 alternatives; and how often an unknown start (global
localisation) finds the walk at +-10 %, +-0.3 rad.  Seeded; run from the repository root::

    python benchmarks/search_accuracy.py [--walks 300]
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources

import numpy as np

from hallsnap import snap, start_at_node
from hallsnap.io import read_map
from hallsnap.search import alternatives
from hallsnap.simulate import random_walk, walk_headings
from hallsnap.study import noisy_segments

CASES = [
    ("greedy", "relative"),
    ("beam", "relative"),
    ("global", "relative"),
    ("beam", "gaussian"),
    ("global", "gaussian"),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--walks", type=int, default=300)
    args = parser.parse_args()
    for name in ("office", "grid8"):
        with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
            hmap = read_map(p)
        rng = np.random.default_rng(7)
        hits = dict.fromkeys(CASES, 0)
        top5 = 0
        found_auto = 0
        for _ in range(args.walks):
            walk = random_walk(hmap, 20, rng=rng)
            starts = start_at_node(hmap, hmap.ids[walk[0]], float(walk_headings(hmap, walk)[0]))
            segs = noisy_segments(hmap, walk, 0.25, 0.8, rng)
            for method, metric in CASES:
                hits[method, metric] += (
                    list(snap(hmap, segs, starts, method=method, metric=metric).intersections)
                    == walk
                )
            ranked = alternatives(hmap, segs, starts, 5, metric="gaussian")
            top5 += any(
                [r.start.node, *(n for s in r.segments for n in s.nodes[1:])] == walk
                for r in ranked
            )
            easy = noisy_segments(hmap, walk, 0.1, 0.3, rng)
            found_auto += list(snap(hmap, easy, None, method="global").intersections) == walk
        n = args.walks
        print(f"\n{name}: {n} walks of 20 hallways, motion +-25 %, rotation +-0.8 rad")
        for (method, metric), h in hits.items():
            print(f"  {method:6s} {metric:8s} {100 * h / n:5.1f} %")
        print(f"  true walk among the top 5 alternatives (gaussian): {100 * top5 / n:.1f} %")
        print(f"  --start auto, motion +-10 %, rotation +-0.3 rad: {100 * found_auto / n:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
