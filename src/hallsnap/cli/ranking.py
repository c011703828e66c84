"""What ``hallsnap snap`` says of the paths it weighed: the start it found, the alternatives.

With ``--start auto`` the printout names the start found and its confidence: the share
of the best distinct paths that start there (as ``--alternatives`` weighs them, over the
``--alternatives N`` listed, or over :data:`START_PATHS` when none are asked for).  With
``--alternatives N`` it lists them, each with its confidence and where it leaves the
best path.  Both need the plain snap: a snap with excursions off the map is one path.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from hallsnap.outputs import alternative_dict
from hallsnap.pipeline import PathMatch, route_alternatives, route_ids
from hallsnap.search import Ranked, Start

__all__ = [
    "START_PATHS",
    "describe_alternatives",
    "describe_start",
    "ranked_paths",
    "start_confidence",
]

# paths weighed for the confidence of a start found with --start auto and no
# --alternatives: README's own example (--alternatives 5); at the paper's noise the true
# walk was among the top 5 in 300 of 300 office and grid walks (benchmarks/README.md)
START_PATHS = 5


def ranked_paths(
    match: PathMatch, starts: Sequence[Start] | None, args: argparse.Namespace
) -> list[Ranked]:
    """The best distinct paths to list or to weigh the start by; none if not asked for.

    ``starts`` None is ``--start auto``.  A snap that took excursions has none to weigh.
    """
    n = args.alternatives or (START_PATHS if starts is None else 0)
    check = match.excursion_check
    if not n or args.excursions == "on" or (check is not None and check.taken):
        return []
    return route_alternatives(
        match,
        starts,
        n,
        straight_tolerance_deg=args.straight_tolerance,
        open_end=args.open_end,
        beam_width=max(20, 4 * n, args.beam_width),
    )


def start_confidence(match: PathMatch, ranked: Sequence[Ranked]) -> float | None:
    """The share of ``ranked`` that starts where ``match`` does (None without any)."""
    if not ranked:
        return None
    start = match.result.start
    return float(sum(r.confidence for r in ranked if _same(r.start, start)))


def _same(a: Start, b: Start) -> bool:
    turn = np.angle(np.exp(1j * (a.heading_rad - b.heading_rad)))
    return a.node == b.node and abs(turn) < 1e-6 and bool(np.allclose(a.xy_m, b.xy_m))


def describe_start(match: PathMatch, ranked: Sequence[Ranked]) -> str:
    """``start found: ...`` with its confidence, for ``--start auto``."""
    start = match.result.start
    name = match.hmap.ids[start.node]
    x, y = (float(v) for v in start.xy_m)
    text = (
        f"start found: {name}, heading {np.degrees(start.heading_rad):.0f} deg, "
        f"at ({x:.2f}, {y:.2f}) m"
    )
    confidence = start_confidence(match, ranked)
    if confidence is None:
        return text + "; no confidence: the snap with excursions is one path"
    return text + f"; confidence {confidence:.2f} (its share of the {len(ranked)} best paths)"


def describe_alternatives(match: PathMatch, ranked: Sequence[Ranked]) -> str:
    """The alternatives listed, each with its confidence and where it leaves the best."""
    found = route_ids(match)
    lines = [f"alternatives ({len(ranked)}; confidence among those listed):"]
    for k, r in enumerate(ranked, start=1):
        route = _waypoint_ids(match, r)
        lines.append(
            f"  {k}. confidence {r.confidence:.3f}, score {r.score:.3f}: "
            f"{_difference(found, route)}"
        )
    return "\n".join(lines)


def _waypoint_ids(match: PathMatch, ranked: Ranked) -> list[str]:
    """The intersections of an alternative, as ``summary.json`` lists them."""
    listed = alternative_dict(match.hmap, ranked)["intersections"]
    return [str(i) for i in listed] if isinstance(listed, list) else []


def _difference(best: Sequence[str], route: Sequence[str]) -> str:
    """Where ``route`` leaves ``best``: its intersections from there (a few of them)."""
    if route == best:
        return f"the path found ({len(route)} intersections)"
    same = [a == b for a, b in zip(best, route, strict=False)]
    k = same.index(False) if False in same else len(same)
    if k == len(route):
        return f"the path found, stopping at {route[-1]} (intersection {k})"
    shown = " > ".join([*route[k : k + 6], "..."] if len(route) > k + 6 else route[k:])
    return f"after {route[k - 1]} (intersection {k}): {shown}" if k else f"from the start: {shown}"
