"""The best success rate any search can reach on the robustness study's walks.

The study's walks (``hallsnap.simulate.random_walk``: a uniformly random hallway at each
intersection, no U-turns except at dead ends) and noise (``hallsnap.study.noisy_segments``:
each segment's length stretched by ``1 + eta``, ``eta ~ U(-alpha, alpha)``, its rotation
shifted by ``eps ~ U(-beta, beta)``) define an exact probability model.  For an observed
trajectory, the posterior probability of every walk from the known start is

    P(walk | segments)  ∝  prior(walk) * prod_k [fits_k] / (2 alpha len_k)

(the rotation density ``1 / (2 beta)`` is the same for every walk; the first hallway is
the one along the given start heading).  The decoder that
returns the most probable walk (MAP) is right more often than any other decoder, and on
average it is right with probability ``max_w P(w | segments)``.  So

    ceiling = mean over trajectories of  max_w P(w | segments)

bounds the success rate of every method on this benchmark, from above, with its own
sampling error only.  Both the maximum and the sum over walks are computed exactly, by
dynamic programming over directed hallways (forward algorithm, in log space).

Run from the repository root, with the walks of ``search_accuracy.py`` (same seed)::

    python benchmarks/bayes_ceiling.py [--walks 300]
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp

from hallsnap import HallwayMap, Segment, snap, start_at_node
from hallsnap.geometry import wrap_angle
from hallsnap.io import read_map
from hallsnap.simulate import random_walk, walk_headings
from hallsnap.study import noisy_segments

FloatArray = NDArray[np.float64]


class WalkModel:
    """The study's walk prior on a map, over directed hallways ``(src, dst)``."""

    def __init__(self, hmap: HallwayMap) -> None:
        h = hmap.hallways
        self.src = np.r_[h[:, 0], h[:, 1]]
        self.dst = np.r_[h[:, 1], h[:, 0]]
        d = hmap.xy_m[self.dst] - hmap.xy_m[self.src]
        self.length_m = np.hypot(d[:, 0], d[:, 1])
        self.heading_rad = np.arctan2(d[:, 1], d[:, 0])
        degree = np.bincount(self.src, minlength=len(hmap))
        follows = self.src[None, :] == self.dst[:, None]  # e -> f
        back = self.dst[None, :] == self.src[:, None]
        dead_end = (degree[self.dst] == 1)[:, None]
        allowed = follows & (~back | dead_end)
        options = np.maximum(degree[self.dst] - 1, 1)[:, None]
        self.log_prior = np.where(allowed, -np.log(options), -np.inf)  # (e, f)
        self.turn_rad = wrap_angle(self.heading_rad[None, :] - self.heading_rad[:, None])
        self.degree = degree

    def log_likelihood(
        self, seg: Segment, alpha: float, beta: float, hr: FloatArray
    ) -> FloatArray:
        """log p(segment | hallway, turn) for every hallway (and turn, broadcast)."""
        fits_m = np.abs(seg.length_m / self.length_m - 1) <= alpha + 1e-12
        fits_r = np.abs(wrap_angle(seg.turn_rad - hr)) <= beta + 1e-12
        return np.where(fits_m & fits_r, -np.log(2 * alpha * self.length_m), -np.inf)


def posterior_of_best(
    model: WalkModel,
    segments: list[Segment],
    start: int,
    heading_rad: float,
    alpha: float,
    beta: float,
) -> tuple[float, list[int]]:
    """``max_w P(w | segments)`` and the walk that attains it (the MAP walk)."""
    # the start heading is given, and it is the first hallway's direction
    hr0 = wrap_angle(model.heading_rad - heading_rad)
    lp0 = np.where((model.src == start) & (np.abs(hr0) < 1e-9), 0.0, -np.inf)
    ll0 = model.log_likelihood(segments[0], alpha, beta, hr0)
    best = lp0 + ll0
    total = best.copy()
    back: list[NDArray[np.int64]] = []
    for seg in segments[1:]:
        ll = np.stack(
            [
                model.log_likelihood(seg, alpha, beta, model.turn_rad[e])
                for e in range(model.src.size)
            ]
        )  # (e, f)
        step = model.log_prior + ll
        with np.errstate(invalid="ignore"):
            cand = best[:, None] + step
            total = logsumexp(total[:, None] + step, axis=0)
        back.append(np.argmax(cand, axis=0))
        best = cand.max(axis=0)
    e = int(np.argmax(best))
    edges = [e]
    for pointer in reversed(back):
        e = int(pointer[e])
        edges.append(e)
    edges.reverse()
    walk = [start, *(int(model.dst[k]) for k in edges)]
    return float(np.exp(best.max() - logsumexp(total))), walk


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--walks", type=int, default=300)
    parser.add_argument("--alpha", type=float, default=0.25)
    parser.add_argument("--beta", type=float, default=0.8)
    args = parser.parse_args()
    print(f"motion +-{args.alpha:.0%}, rotation +-{args.beta} rad, {args.walks} walks of 20")
    print("| map | Bayes ceiling (mean max posterior) | MAP decoder | global, gaussian |")
    print("|---|---:|---:|---:|")
    for name in ("office", "grid8"):
        with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
            hmap = read_map(p)
        model = WalkModel(hmap)
        rng = np.random.default_rng(7)  # search_accuracy.py's walks, in the same order
        ceiling, map_hits, hits = 0.0, 0, 0
        for _ in range(args.walks):
            walk = random_walk(hmap, 20, rng=rng)
            heading = float(walk_headings(hmap, walk)[0])
            segs = noisy_segments(hmap, walk, args.alpha, args.beta, rng)
            noisy_segments(hmap, walk, 0.1, 0.3, rng)  # search_accuracy's --start auto draw
            p_best, best_walk = posterior_of_best(
                model, segs, walk[0], heading, args.alpha, args.beta
            )
            ceiling += p_best
            map_hits += best_walk == walk
            found = snap(
                hmap,
                segs,
                start_at_node(hmap, hmap.ids[walk[0]], heading),
                method="global",
                metric="gaussian",
            )
            hits += list(found.intersections) == walk
        n = args.walks
        print(
            f"| {name} | {100 * ceiling / n:.1f} % | {100 * map_hits / n:.1f} % "
            f"| {100 * hits / n:.1f} % |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
