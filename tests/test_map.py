from __future__ import annotations

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import HallwayMap, MapError
from hallsnap.geometry import wrap_angle
from hallsnap.map import RunNodes


def names(hmap: HallwayMap, idx: np.ndarray) -> list[str]:
    return sorted(hmap.ids[i] for i in idx)


def test_integer_ids_become_strings() -> None:
    hmap = HallwayMap.from_records([(1, 0, 0), (2, 3, 4)], [(1, 2)])
    assert hmap.ids == ("1", "2")
    assert hmap.hallway_lengths_m().tolist() == [5.0]
    assert hmap.index_of(2) == 1


def test_arrays_are_read_only() -> None:
    hmap = toy_map("L")
    with pytest.raises(ValueError, match="read-only"):
        hmap.xy_m[0, 0] = 5.0


def test_straight_through_runs_reach_every_collinear_intersection() -> None:
    hmap = toy_map("fig3")
    moves = hmap.moves()
    from_s = moves.starting_at(hmap.index_of("S"))
    assert names(hmap, moves.end[from_s]) == ["M", "T"]
    run = next(m for m in from_s if hmap.ids[moves.end[m]] == "T")
    assert moves.length_m[run] == pytest.approx(10.0)
    assert [hmap.ids[i] for i in moves.nodes[run]] == ["S", "M", "T"]


def test_a_bend_beyond_the_tolerance_is_not_straight() -> None:
    # A -> B -> C bends by atan(1/10) = 5.7 degrees
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 20, 1)], [("A", "B"), ("B", "C")]
    )

    def ends(tol: float) -> list[str]:
        moves = hmap.moves(straight_tolerance_deg=tol)
        return names(hmap, moves.end[moves.starting_at(0)])

    assert ends(10.0) == ["B", "C"]
    assert ends(5.0) == ["B"]


def test_grid_moves_from_a_corner() -> None:
    hmap = toy_map("grid")
    moves = hmap.moves()
    idx = moves.starting_at(hmap.index_of("00"))
    assert names(hmap, moves.end[idx]) == ["01", "02", "10", "20"]


def test_runs_never_revisit_an_intersection_on_a_loop() -> None:
    square = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 10, 10), ("D", 0, 10)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")],
    )
    moves = square.moves(straight_tolerance_deg=89.0)
    assert all(len(set(c)) == len(c) for c in moves.nodes)


def test_locate_pose_orders_the_hallway_along_the_heading() -> None:
    hmap = toy_map("L")
    on = hmap.locate_pose(20.3, 6.0, np.radians(-85))
    assert (hmap.ids[on.behind], hmap.ids[on.ahead]) == ("C", "B")
    assert on.offset_m == pytest.approx(9.0)
    assert on.distance_m == pytest.approx(0.3)


def test_locate_pose_needs_an_aligned_hallway() -> None:
    hmap = toy_map("corridor")
    with pytest.raises(MapError, match="no hallway runs within 45 degrees"):
        hmap.locate_pose(5, 0, np.radians(90))


@pytest.mark.parametrize(
    ("points", "halls", "message"),
    [
        ([], [], "expected at least one intersection"),
        ([("A", 0, 0), ("B", 1, 0)], [], "expected at least one hallway"),
        ([("A", 0, 0), ("A", 1, 0)], [("A", "A")], "duplicate id 'A'"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "C")], "unknown intersection id 'C'"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "A")], "self-loop 'A'-'A'"),
        ([("A", 0, 0), ("B", 0, 0)], [("A", "B")], "expected a length of at least"),
        ([("A", 0, 0), ("B", float("nan"), 0)], [("A", "B")], "intersection 'B': expected finite"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "B"), ("B", "A")], "duplicate hallway 'A'-'B'"),
    ],
)
def test_bad_maps_are_refused(points: list, halls: list, message: str) -> None:
    with pytest.raises(MapError, match=message):
        HallwayMap.from_records(points, halls)


def test_index_out_of_range_is_refused() -> None:
    with pytest.raises(MapError, match="index out of range"):
        HallwayMap(("A", "B"), np.array([[0.0, 0], [1, 0]]), np.array([[0, 2]]))


def test_unknown_node_lists_known_ones() -> None:
    with pytest.raises(MapError, match=r"unknown intersection 'Z'; the map has: A, B"):
        toy_map("corridor").index_of("Z")


def test_bad_tolerance_is_refused() -> None:
    with pytest.raises(MapError, match=r"expected a value in \[0, 90\)"):
        toy_map("L").moves(straight_tolerance_deg=95)


# --- the vectorised enumeration against the loop it replaced ------------------------------
#
# ``reference_moves`` and ``reference_smallest_turn_rad`` are the pure-Python implementations
# ``HallwayMap.moves`` and ``HallwayMap.smallest_turn_rad`` had before they were vectorised,
# kept here verbatim (bar names) as the specification: same runs, same order, same bits.


def reference_moves(hmap: HallwayMap, tol_rad: float, max_length_m: float) -> dict:
    n = len(hmap)
    adjacency: list[list[int]] = [[] for _ in range(n)]
    for i, j in hmap.hallways.tolist():
        adjacency[i].append(j)
        adjacency[j].append(i)
    xy = hmap.xy_m
    straight_on = reference_straight_continuations(adjacency, xy, tol_rad)
    chains: list[tuple[int, ...]] = []
    lengths: list[float] = []
    for s in range(n):
        for first in adjacency[s]:
            reference_runs_from(s, first, straight_on, xy, chains, lengths, max_length_m)
    order = sorted(range(len(chains)), key=lambda k: chains[k][0])
    chains, lengths = [chains[k] for k in order], [lengths[k] for k in order]
    start = np.array([c[0] for c in chains], dtype=np.int64)
    end = np.array([c[-1] for c in chains], dtype=np.int64)
    second = np.array([c[1] for c in chains], dtype=np.int64)
    before_end = np.array([c[-2] for c in chains], dtype=np.int64)
    d_out = xy[second] - xy[start]
    d_in = xy[end] - xy[before_end]
    return {
        "start": start,
        "end": end,
        "second": second,
        "heading_out_rad": np.arctan2(d_out[:, 1], d_out[:, 0]),
        "heading_in_rad": np.arctan2(d_in[:, 1], d_in[:, 0]),
        "length_m": np.array(lengths, dtype=np.float64),
        "nodes": tuple(chains),
        "offsets": np.searchsorted(start, np.arange(n + 1)).astype(np.int64),
    }


def reference_straight_continuations(
    adjacency: list[list[int]], xy: np.ndarray, tol_rad: float
) -> dict[tuple[int, int], list[int]]:
    out: dict[tuple[int, int], list[int]] = {}
    for j, around in enumerate(adjacency):
        for i in around:
            arriving = reference_direction(xy, i, j)
            out[i, j] = [
                k
                for k in around
                if k != i
                and abs(float(wrap_angle(reference_direction(xy, j, k) - arriving))) <= tol_rad
            ]
    return out


def reference_runs_from(
    start: int,
    first: int,
    straight_on: dict[tuple[int, int], list[int]],
    xy: np.ndarray,
    chains: list[tuple[int, ...]],
    lengths: list[float],
    max_length_m: float,
) -> None:
    stack = [((start, first), reference_distance(xy, start, first))]
    while stack:
        chain, length = stack.pop()
        chains.append(chain)
        lengths.append(length)
        last = chain[-1]
        longer = [
            ((*chain, nxt), length + reference_distance(xy, last, nxt))
            for nxt in reversed(straight_on[chain[-2], last])
            if nxt not in chain
        ]
        stack.extend(c for c in longer if c[1] <= max_length_m)


def reference_direction(xy: np.ndarray, i: int, j: int) -> float:
    return float(np.arctan2(xy[j, 1] - xy[i, 1], xy[j, 0] - xy[i, 0]))


def reference_distance(xy: np.ndarray, i: int, j: int) -> float:
    return float(np.hypot(xy[j, 0] - xy[i, 0], xy[j, 1] - xy[i, 1]))


def reference_smallest_turn_rad(hmap: HallwayMap, straight_tolerance_deg: float) -> float:
    tol = np.radians(straight_tolerance_deg)
    smallest = np.pi
    for node in range(len(hmap)):
        out = hmap.headings_from(node)
        if out.size < 2:
            continue
        turn = np.abs(wrap_angle(out[None, :] - (out[:, None] + np.pi)))
        turn[np.eye(out.size, dtype=bool)] = np.inf
        turn[turn <= tol] = np.inf
        smallest = min(smallest, float(turn.min()))
    return smallest


def scattered_map(rng: np.random.Generator, tol_rad: float) -> tuple[np.ndarray, list]:
    """Random points joined by random hallways (so any junction of any degree)."""
    n = int(rng.integers(2, 30))
    xy = rng.uniform(0, 50, (n, 2))
    pairs = rng.integers(0, n, (int(rng.integers(1, 3 * n)), 2))
    return xy, [tuple(p) for p in pairs.tolist()]


def chained_map(rng: np.random.Generator, tol_rad: float) -> tuple[np.ndarray, list]:
    """Polylines branching off each other, each bend straight, near the tolerance or a turn."""
    xy, halls = [np.zeros(2)], []
    for _ in range(int(rng.integers(1, 6))):
        at = int(rng.integers(0, len(xy)))
        heading = rng.uniform(-np.pi, np.pi)
        for _ in range(int(rng.integers(1, 12))):
            near = tol_rad + rng.choice([-1, 1]) * 10 ** rng.uniform(-12, -5)
            bend = rng.choice([0.0, near, -near, rng.uniform(-tol_rad, tol_rad), np.pi / 2])
            heading += bend
            step = rng.choice([10.0, rng.uniform(0.5, 15)])
            xy.append(xy[at] + step * np.array([np.cos(heading), np.sin(heading)]))
            halls.append((at, len(xy) - 1))
            at = len(xy) - 1
    return np.array(xy), halls


def lattice_map(rng: np.random.Generator, tol_rad: float) -> tuple[np.ndarray, list]:
    """A jittered grid with holes and a few diagonals: long collinear runs that cross."""
    rows, cols = (int(k) for k in rng.integers(2, 8, 2))
    r, c = np.divmod(np.arange(rows * cols), cols)
    xy = np.c_[c, r] * 10.0 + rng.normal(0, rng.choice([0.0, 0.05, 0.5]), (rows * cols, 2))
    right = [(k, k + 1) for k in range(rows * cols) if c[k] < cols - 1]
    up = [(k, k + cols) for k in range(rows * cols) if r[k] < rows - 1]
    diagonal = [
        (k, k + cols + 1) for k in range(rows * cols) if c[k] < cols - 1 and r[k] < rows - 1
    ]
    halls = [h for h in right + up if rng.random() < 0.85]
    halls += [h for h in diagonal if rng.random() < 0.2]
    return xy, halls


def ring_map(rng: np.random.Generator, tol_rad: float) -> tuple[np.ndarray, list]:
    """A many-sided polygon, straight through at every corner: runs must stop going round."""
    k = int(rng.integers(8, 60))
    even = np.linspace(0, 2 * np.pi, k, endpoint=False)
    angle = even if rng.random() < 0.5 else np.sort(rng.uniform(0, 2 * np.pi, k))
    xy = 30.0 * np.c_[np.cos(angle), np.sin(angle)]
    halls = [(i, (i + 1) % k) for i in range(k)] + [(0, k // 2)]
    return xy, halls


MAP_KINDS = [scattered_map, chained_map, lattice_map, ring_map]


def random_map(seed: int) -> tuple[HallwayMap, float, float]:
    """A valid random map of kind ``seed % 4``, a tolerance (deg) and a length limit."""
    rng = np.random.default_rng(seed)
    tol_deg = float(rng.choice([10.0, 5.0, 20.0, 45.0, 0.0], p=[0.4, 0.15, 0.15, 0.15, 0.15]))
    xy, halls = MAP_KINDS[seed % len(MAP_KINDS)](rng, np.radians(max(tol_deg, 1.0)))
    kept: dict[tuple[int, int], tuple[int, int]] = {}
    for i, j in halls:
        if i != j and np.hypot(*(xy[i] - xy[j])) > 0.01:
            kept.setdefault((min(i, j), max(i, j)), (int(i), int(j)))
    hmap = HallwayMap.from_records(
        [(k, float(x), float(y)) for k, (x, y) in enumerate(xy)], [*kept.values()] or [(0, 1)]
    )
    limits = [np.inf, rng.uniform(5, 40), rng.uniform(40, 200), 0.0]
    max_length_m = float(rng.choice(limits, p=[0.35, 0.3, 0.3, 0.05]))
    return hmap, tol_deg, max_length_m


@pytest.mark.parametrize("seed", range(120))
def test_moves_equal_the_reference_enumeration(seed: int) -> None:
    hmap, tol_deg, max_length_m = random_map(seed)
    moves = hmap.moves(straight_tolerance_deg=tol_deg, max_length_m=max_length_m)
    expected = reference_moves(hmap, float(np.radians(tol_deg)), max_length_m)
    for name, want in expected.items():
        got = getattr(moves, name)
        if name == "nodes":
            assert isinstance(got, RunNodes)
            assert all(type(c) is tuple and all(type(i) is int for i in c) for c in got)
            assert tuple(got) == want
            assert moves.before_end.tolist() == [c[-2] for c in want]
        else:
            assert got.dtype == want.dtype, name
            assert np.array_equal(got, want), name


@pytest.mark.parametrize("seed", range(40))
def test_smallest_turn_equals_the_reference(seed: int) -> None:
    hmap, tol_deg, _ = random_map(seed)
    got = hmap.smallest_turn_rad(straight_tolerance_deg=tol_deg)
    assert got == reference_smallest_turn_rad(hmap, tol_deg)


def test_smallest_turn_is_pi_without_turns() -> None:
    assert toy_map("corridor").smallest_turn_rad() == np.pi
    assert toy_map("L").smallest_turn_rad() == pytest.approx(np.pi / 2)


def test_moves_of_the_toy_maps_equal_the_reference() -> None:
    for name in ("corridor", "L", "T", "cross", "grid", "fig3"):
        hmap = toy_map(name)
        moves = hmap.moves(max_length_m=25.0)
        expected = reference_moves(hmap, float(np.radians(10.0)), 25.0)
        assert tuple(moves.nodes) == expected["nodes"], name
        assert np.array_equal(moves.length_m, expected["length_m"]), name


@pytest.mark.parametrize("spacing_m", [0.5, 1.0, 2.0, 3.7])
def test_the_count_of_points_with_turnaround_points_is_exact(spacing_m: float) -> None:
    """Without building the map: hallways under two spacings are not cut."""
    points = [("A", 0, 0), ("B", 40, 0), ("C", 40, 1.5), ("D", 40, 25.3), ("E", 3.9, 0)]
    hmap = HallwayMap.from_records(points, [("A", "E"), ("E", "B"), ("B", "C"), ("C", "D")])
    fine = hmap.with_turnaround_points(spacing_m=spacing_m)
    assert hmap.count_with_turnaround_points(spacing_m=spacing_m) == len(fine)
    assert fine.count_with_turnaround_points(spacing_m=spacing_m) == len(
        fine.with_turnaround_points(spacing_m=spacing_m)
    )
