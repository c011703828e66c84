"""The search space shared by beam and global search: arrival states and transitions.

Where a device can be after a segment is an intersection *and* the hallway it arrived by,
because the next segment's rotation ``hR`` is measured from that hallway's direction.  So
a state is a directed hallway ``a -> b`` (the device is at ``b``, heading along it), and a
transition is a straight run (a :class:`~hallsnap.map.Moves` entry) leaving ``b``, which
arrives in the state of its last hallway.  All of it is flat integer arrays, so that a
search step is a few vectorised passes.

Where the search starts is a set of first moves: from each :class:`Start`, the runs it may
take (for a start on a hallway, only along it, and shortened by what is behind the
device), each with its ``hR`` from the start heading; with an unknown heading (global
localisation) every run of the map, whose first rotation is then free.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.arrays import concat_ranges
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.start import Start

__all__ = [
    "FirstMoves",
    "StateSpace",
    "end_costs",
    "final_costs",
    "first_moves",
    "state_headings",
    "state_nodes",
]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class StateSpace:
    """States (directed hallways) and transitions (runs leaving a state's intersection).

    Attributes
    ----------
    arrive : ndarray of int, shape (moves,)
        The state each move arrives in.
    src, move, dest : ndarray of int, shape (t,)
        Each transition: from state, by move, to state; sorted by ``dest``.
    hm_m, hr_rad : ndarray, shape (t,)
        The run's length and its rotation from the state's heading.
    dest_starts : ndarray of int
        Where each run of equal ``dest`` begins in the sorted transitions.
    dest_of_group : ndarray of int
        The ``dest`` of each such run.
    group : ndarray of int, shape (t,)
        Which run of equal ``dest`` each transition is in.
    into : ndarray of int, shape (n_states, d)
        The transitions into each state, padded with ``t`` (a transition from a dummy
        state ``n_states`` that never has a finite score) to the largest in-degree ``d``.
    src_order, src_offsets : ndarray of int
        The transitions grouped by ``src``: ``src_order[src_offsets[s]:src_offsets[s+1]]``.
    n_states : int
    kind : ndarray of int, shape (t,)
        Each transition's kind: transitions of one kind have the same ``hm_m`` and
        ``hr_rad`` (bit for bit), so they cost the same for any segment.
    kind_hm_m, kind_hr_rad : ndarray, shape (kinds,)
        The length and rotation of each kind.
    """

    arrive: IntArray
    src: IntArray
    move: IntArray
    dest: IntArray
    hm_m: FloatArray
    hr_rad: FloatArray
    dest_starts: IntArray
    dest_of_group: IntArray
    group: IntArray
    into: IntArray
    src_order: IntArray
    src_offsets: IntArray
    n_states: int
    kind: IntArray
    kind_hm_m: FloatArray
    kind_hr_rad: FloatArray

    @classmethod
    def of(cls, hmap: HallwayMap, moves: Moves) -> StateSpace:
        """Build the state space of ``hmap`` with its straight runs ``moves``."""
        edges = hmap.hallways
        n_states = 2 * edges.shape[0]
        arrive = _arrival_states(hmap, moves)
        head = state_nodes(hmap)
        heading = state_headings(hmap)
        counts = moves.offsets[head + 1] - moves.offsets[head]
        src = np.repeat(np.arange(n_states, dtype=np.int64), counts)
        move = concat_ranges(moves.offsets[head], counts)
        order = np.argsort(arrive[move], kind="stable")
        src, move = src[order], move[order]
        dest = arrive[move]
        hr = wrap_angle(moves.heading_out_rad[move] - heading[src])
        starts = np.flatnonzero(np.r_[True, dest[1:] != dest[:-1]])
        src_order = np.empty_like(order)  # by state, then in the order of the moves
        src_order[order] = np.arange(order.size)
        src_offsets = np.searchsorted(src[src_order], np.arange(n_states + 1))
        group = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, dest.size]))
        hm = moves.length_m[move]
        kind, first_of_kind = _kinds(hm, hr)
        return cls(
            arrive,
            src,
            move,
            dest,
            hm,
            hr,
            starts,
            dest[starts],
            group,
            _padded_groups(dest, starts, n_states),
            src_order,
            src_offsets.astype(np.int64),
            n_states,
            kind,
            hm[first_of_kind],
            hr[first_of_kind],
        )


STOP_COST = 1.0  # -log of the prior odds of a log ending at a given turnaround point


def end_costs(hmap: HallwayMap, nodes: IntArray, *, open_end: bool) -> FloatArray:
    """The cost of a path ending at each of ``nodes``: a prior on where logs stop.

    Nothing at an intersection, nor anywhere with ``open_end`` (the log is said to stop
    in the middle of a hallway).  At a turnaround point (a place to turn back in the
    middle of a hallway, :meth:`HallwayMap.with_turnaround_points`) otherwise
    ``STOP_COST``: a log is more likely to end at an intersection than at any one such
    point, so that noise in the last segment's length does not make the path stop short.
    """
    if open_end:
        return np.zeros(np.shape(nodes))
    return np.where(hmap.turnaround[nodes], STOP_COST, 0.0)


def final_costs(hmap: HallwayMap, *, open_end: bool) -> FloatArray:
    """:func:`end_costs` for every state.

    State ``2 h`` heads along hallway ``h``, ``2 h + 1`` against it; its intersection is
    the one it heads for.
    """
    return end_costs(hmap, state_nodes(hmap), open_end=open_end)


def state_nodes(hmap: HallwayMap) -> IntArray:
    """The intersection every arrival state is at: the one its hallway heads for.

    State ``2 h`` heads along hallway ``h`` (to its second end), ``2 h + 1`` against it.
    """
    ends = np.column_stack([hmap.hallways[:, 1], hmap.hallways[:, 0]])
    return np.asarray(ends.ravel(), dtype=np.int64)


def _arrival_states(hmap: HallwayMap, moves: Moves) -> IntArray:
    """The state each move arrives in: ``2 h`` along hallway ``h``, ``2 h + 1`` against it."""
    n, edges = len(hmap), hmap.hallways.astype(np.int64)
    key = np.r_[edges[:, 0] * n + edges[:, 1], edges[:, 1] * n + edges[:, 0]]
    state = np.r_[2 * np.arange(edges.shape[0]), 2 * np.arange(edges.shape[0]) + 1]
    order = np.argsort(key)
    at = np.searchsorted(key[order], moves.before_end * n + moves.end)
    return np.asarray(state[order][at], dtype=np.int64)


def _kinds(hm: FloatArray, hr: FloatArray) -> tuple[IntArray, IntArray]:
    """Each transition's kind (equal bits of ``hm`` and ``hr``), and one transition of each."""
    a, b = hm.view(np.int64), hr.view(np.int64)
    order = np.lexsort((b, a))
    new = np.r_[True, (a[order][1:] != a[order][:-1]) | (b[order][1:] != b[order][:-1])]
    kind = np.empty(hm.size, dtype=np.int64)
    kind[order] = np.cumsum(new) - 1
    return kind, order[new].astype(np.int64)


def _padded_groups(dest: IntArray, starts: IntArray, n_states: int) -> IntArray:
    """Row ``s``: the transitions into state ``s`` (sorted by dest), padded with ``t``."""
    sizes = np.diff(np.r_[starts, dest.size])
    width = int(sizes.max()) if sizes.size else 1
    into = np.full((n_states, width), dest.size, dtype=np.int64)
    column = np.arange(dest.size) - np.repeat(starts, sizes)
    into[dest, column] = np.arange(dest.size)
    return into


def state_headings(hmap: HallwayMap) -> FloatArray:
    """The heading of every arrival state: ``2 h`` along hallway ``h``, ``2 h + 1`` against."""
    n_states = 2 * hmap.hallways.shape[0]
    a = hmap.xy_m[hmap.hallways[:, 0]]
    b = hmap.xy_m[hmap.hallways[:, 1]]
    forward = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
    out = np.empty(n_states)
    out[0::2], out[1::2] = forward, wrap_angle(forward + np.pi)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class FirstMoves:
    """The first move's options: run, its ``hM`` and ``hR``, and which start it is from.

    ``hr_rad`` is NaN where the start heading is unknown: the first rotation is free.
    """

    move: IntArray
    hm_m: FloatArray
    hr_rad: FloatArray
    start: IntArray


def first_moves(moves: Moves, starts: Sequence[Start | None]) -> FirstMoves:
    """The first moves of the given starts; ``None`` is anywhere, with any heading."""
    parts = []
    for k, start in enumerate(starts):
        if start is None:
            idx = np.arange(len(moves), dtype=np.int64)
            hm, hr = moves.length_m.copy(), np.full(idx.size, np.nan)
        else:
            idx = moves.starting_at(start.node)
            if start.first_hop is not None:
                idx = idx[moves.second[idx] == start.first_hop]
            hm = moves.length_m[idx] - start.offset_m
            keep = hm > 1e-6
            idx, hm = idx[keep], hm[keep]
            hr = wrap_angle(moves.heading_out_rad[idx] - start.heading_rad)
        parts.append((idx, hm, hr, np.full(idx.size, k, dtype=np.int64)))
    move, hm_m, hr_rad, which = (np.concatenate([p[i] for p in parts]) for i in range(4))
    return FirstMoves(
        move.astype(np.int64),
        hm_m.astype(np.float64),
        hr_rad.astype(np.float64),
        which.astype(np.int64),
    )
