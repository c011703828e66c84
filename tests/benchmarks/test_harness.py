"""The issue-17 evaluation harness in benchmarks/, each piece on a tiny input."""

from __future__ import annotations

import doctest
import importlib
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hallsnap import HallwayMap
from hallsnap.io import read_map
from hallsnap.simulate import random_walk
from hallsnap.study import Level, trajectory

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import make_remarked  # noqa: E402 (benchmarks/ is put on the path above)
import options_matrix  # noqa: E402
import remarked  # noqa: E402
import sim2  # noqa: E402
import sim2_eval  # noqa: E402
from real_data import load_log  # noqa: E402

CORRIDOR = HallwayMap.from_records(
    [("A", 0, 0), ("B", 20, 0), ("C", 40, 0), ("D", 20, 15)],
    [("A", "B"), ("B", "C"), ("B", "D")],
    name="T",
)


@pytest.mark.parametrize("module", ["remarked", "sim2", "make_remarked", "sim2_eval"])
def test_the_benchmark_modules_examples_run(module: str) -> None:
    found = doctest.testmod(importlib.import_module(module))
    assert found.failed == 0


# -- re-marked maps -------------------------------------------------------------------------


def test_the_committed_aces_re_markings_are_made_again_and_pass_map_check() -> None:
    rows, failed = make_remarked.run(
        ["aces"], make_remarked.DATA, remarked.FOLDER, check_only=True
    )
    assert failed == 0
    assert len(rows) == 2 + len(remarked.MARKINGS)


def test_a_room_visit_cuts_the_hallway_at_its_doorway() -> None:
    # along A-B, into a room 4 m up at x = 8, back out at x = 9, on to C
    x = np.r_[np.linspace(0, 8, 9), np.full(4, 8.0), np.full(4, 9.0), np.linspace(9, 40, 32)]
    y = np.r_[np.zeros(9), [1, 2, 3, 4], [4, 3, 2, 1], np.zeros(32)]
    gt = np.column_stack([np.arange(x.size), x, y, np.zeros(x.size)])
    found = remarked.doorways(CORRIDOR, gt)
    assert [d.leaving for d in found] == [True, False]
    assert [d.offset_m for d in found] == pytest.approx([8.0, 9.0])
    cut = remarked.pieces(CORRIDOR, gt, np.random.default_rng(0))
    assert "A-B.d1" in cut.ids
    assert cut.xy_m[cut.index_of("A-B.d1")].tolist() == pytest.approx([8.5, 0.0])
    assert cut.hallway_lengths_m().min() >= remarked.MIN_PIECE_M
    assert cut.hallway_lengths_m().sum() == pytest.approx(CORRIDOR.hallway_lengths_m().sum())
    assert any(i.startswith("B-C.r") for i in cut.ids)  # no doorway there: random cuts


def test_a_shallow_detour_is_no_room_visit() -> None:
    x = np.linspace(0, 20, 21)
    y = np.where((x > 8) & (x < 11), 1.8, 0.0)  # off the corridor, never 2 m from it
    gt = np.column_stack([x, x, y, np.zeros(x.size)])
    assert remarked.doorways(CORRIDOR, gt) == []


def test_jitter_moves_every_node_a_quarter_metre_and_the_originals_alike() -> None:
    log = load_log("aces")
    jittered = remarked.remark(log.hmap, log.gt, "jittered")
    both = remarked.remark(log.hmap, log.gt, "doorways-jittered")
    pieces = remarked.remark(log.hmap, log.gt, "doorways")
    n = len(log.hmap)
    assert np.hypot(*(jittered.xy_m - log.hmap.xy_m).T) == pytest.approx(0.25, abs=2e-3)
    assert np.hypot(*(both.xy_m - pieces.xy_m).T) == pytest.approx(0.25, abs=2e-3)
    assert both.xy_m[:n].tolist() == jittered.xy_m.tolist()
    with pytest.raises(ValueError, match="marking: expected one of"):
        remarked.remark(log.hmap, log.gt, "sideways")


# -- options matrix -------------------------------------------------------------------------


def test_the_options_matrix_runs_the_command_on_aces(tmp_path: Path) -> None:
    log = load_log("aces")
    odometry = options_matrix.write_odometry(log, tmp_path)
    default = options_matrix.run_one(log, "jittered", "default", odometry, tmp_path, 1)
    plain = options_matrix.run_one(log, "jittered", "no-excursions", odometry, tmp_path, 1)
    for run in (default, plain):
        assert run.code == 0
        assert run.score is not None
        assert run.score.within_2m >= 0.9
        assert run.argv[1].endswith("aces-jittered.json")
    assert "auto:" in default.did
    assert "--no-excursions" in plain.argv
    table = options_matrix.pivot([default, plain], ["jittered"])
    assert table[2].startswith("| aces | `default` |")
    assert table[3].endswith(f"| {100 * (plain.score.within_2m - default.score.within_2m):+.1f} |")


def test_the_node_start_is_the_nearest_node_with_the_ground_truth_heading() -> None:
    log = load_log("aces")
    argv = options_matrix.start_node(log, log.hmap)
    assert argv[:2] == ["--start", "A2"]
    assert float(argv[2].split("=")[1]) == pytest.approx(np.degrees(log.gt[0, 3]))


def test_a_failing_command_is_a_row_not_a_crash(tmp_path: Path) -> None:
    log = load_log("aces")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,theta\n0,0,0\n")
    run = options_matrix.run_one(log, "original", "default", bad, tmp_path, 1)
    assert run.code == 2
    assert run.score is None
    assert options_matrix.cell(run) == "exit 2"


# -- the second simulator ---------------------------------------------------------------------


def test_without_errors_a_vehicle_log_retraces_the_truth_rooms_and_all() -> None:
    rng = np.random.default_rng(3)
    walk = [0, 1, 3, 1, 2]  # A B D B C: a U-turn at the dead end D
    rooms = sim2.plan_rooms(CORRIDOR, walk, rng, share=1.0)
    sim = sim2.simulate(
        CORRIDOR,
        walk,
        rng=rng,
        errors=sim2.NO_ERRORS,
        motion=replace(sim2.VEHICLE, wobble_rad=0.0),
        sensor=sim2.NO_SENSOR,
        rooms=rooms,
    )
    x, y, _ = sim.odometry.dead_reckon(0.0, 0.0, 0.0)
    assert np.max(np.hypot(x - sim.x, y - sim.y)) < 1e-6
    assert sim.visits == len(rooms) == 3
    assert sim.in_room.any()
    assert (sim.x[-1], sim.y[-1]) == pytest.approx((40.0, 0.0))


def test_without_errors_a_walker_logs_nominal_strides_along_the_path() -> None:
    rng = np.random.default_rng(3)
    walk = [0, 1, 3, 1, 2]
    rooms = sim2.plan_rooms(CORRIDOR, walk, rng, share=1.0)
    motion = replace(sim2.PEDESTRIAN, stride_spread=0.0)
    sim = sim2.simulate(
        CORRIDOR,
        walk,
        rng=rng,
        errors=sim2.NO_ERRORS,
        motion=motion,
        sensor=sim2.NO_SENSOR,
        rooms=rooms,
    )
    moved = sim.odometry.dm[1:] > 0
    assert sim.odometry.dm[1:][moved] == pytest.approx(sim2.STRIDE_M)
    assert np.sum(~moved) == 3  # turning round at D: three steps on the spot
    true = np.hypot(np.diff(sim.x), np.diff(sim.y))[moved]
    assert np.median(true) == pytest.approx(sim2.STRIDE_M, rel=0.05)  # arcs: a little less
    assert sim.in_room.any()
    assert (sim.x[-1], sim.y[-1]) == pytest.approx((40.0, 0.0))


def test_the_same_generator_state_gives_the_same_walk() -> None:
    runs = [
        sim2.simulate(CORRIDOR, [0, 1, 3], rng=np.random.default_rng(5), motion=sim2.PEDESTRIAN)
        for _ in range(2)
    ]
    assert np.array_equal(runs[0].odometry.dm, runs[1].odometry.dm)
    assert np.array_equal(runs[0].odometry.dr, runs[1].odometry.dr)
    assert np.array_equal(runs[0].x, runs[1].x)


def test_a_straight_run_through_collinear_hallways_has_one_motion_error() -> None:
    sim = sim2.simulate(
        CORRIDOR,
        [0, 1, 2],
        rng=np.random.default_rng(1),
        errors=sim2.Errors(0.25, 0.0),
        motion=replace(sim2.VEHICLE, wobble_rad=0.0, stop_probability=0.0),
        sensor=sim2.NO_SENSOR,
    )
    moving = np.hypot(np.diff(sim.x), np.diff(sim.y)) > 0
    ratio = sim.odometry.dm[1:][moving] / np.hypot(np.diff(sim.x), np.diff(sim.y))[moving]
    assert np.ptp(ratio) < 1e-9  # one scale through B
    assert abs(ratio[0] - 1) > 1e-3


def test_turns_are_arcs_and_pedestrians_log_strides_at_about_two_hertz() -> None:
    rng = np.random.default_rng(2)
    car = sim2.simulate(CORRIDOR, [0, 1, 3], rng=rng, errors=sim2.NO_ERRORS)
    corner = np.hypot(car.x - 20.0, car.y)
    assert corner.min() > 0.05  # it never reaches the corner point: it cuts it
    assert np.sum(np.abs(car.odometry.dr) > 0.01) > 5  # the turn is spread over samples
    walker = sim2.simulate(CORRIDOR, [0, 1, 3], rng=rng, motion=sim2.PEDESTRIAN)
    steps = walker.odometry.dm[1:]
    assert np.median(steps) == pytest.approx(sim2.STRIDE_M, rel=0.15)
    assert np.median(np.diff(walker.odometry.t)) == pytest.approx(0.5, rel=0.1)


def test_the_projects_generator_gives_the_studys_log_without_rooms() -> None:
    hmap = sim2_eval.bundled("office")
    for seed in range(3):
        rng = np.random.default_rng(seed)
        walk = random_walk(hmap, 8, rng=rng)
        study = trajectory(hmap, walk, 0.25, 0.8, rng, level=Level.RAW)
        rng = np.random.default_rng(seed)
        walk = random_walk(hmap, 8, rng=rng)
        ours = sim2_eval.segments(
            hmap, sim2.hallsnap_walk(hmap, walk, rng=rng, alpha=0.25, beta=0.8).odometry
        )
        assert ours == study


def test_the_projects_generator_visits_rooms_on_a_map_of_the_tour() -> None:
    rng = np.random.default_rng(4)
    rooms = sim2.plan_rooms(CORRIDOR, [0, 1, 2], rng, share=1.0)
    sim = sim2.hallsnap_walk(CORRIDOR, [0, 1, 2], rng=rng, alpha=0.0, beta=0.0, rooms=rooms)
    assert sim.visits == 2
    assert sim.in_room.mean() > 0.05
    assert (sim.x[-1], sim.y[-1]) == pytest.approx((40.0, 0.0), abs=1e-6)


# -- the simulated table ----------------------------------------------------------------------


def test_sim2_eval_makes_its_table(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--walks", "2", "--hallways", "4", "--maps", "office", "--noise", "mild"]
    argv += ["--generators", "hallsnap,pedestrian", "--fit-walks", "4"]
    assert sim2_eval.main(argv) == 0
    rows = [r.split("|") for r in capsys.readouterr().out.splitlines() if r.startswith("| ")]
    assert [r[1].strip() for r in rows[1:]] == ["hallsnap"] * 2 + ["pedestrian"] * 2
    for r in rows[1:]:
        rooms = not r[4].strip().startswith("0.0 ")
        assert (r[-2].strip() == "—") == rooms  # the MAP decoder has no rooms
        assert r[5].strip() == "2"


def test_the_map_decoder_finds_a_noise_free_sim2_walk() -> None:
    hmap = sim2_eval.bundled("grid8")
    args = sim2_eval.parse(["--fit-walks", "4", "--hallways", "6"])
    cell = sim2_eval.Cell("vehicle", "grid8", "mild", "no")
    rng = np.random.default_rng(9)
    walk = random_walk(hmap, 6, rng=rng)
    sim = sim2.simulate(hmap, walk, rng=rng, errors=sim2.NO_ERRORS, sensor=sim2.NO_SENSOR)
    assert sim2_eval.map_decoder_exact(cell, walk, sim2_eval.segments(hmap, sim.odometry), args)


# -- tables in the README ---------------------------------------------------------------------


def test_the_benchmarks_readme_holds_every_harness_table() -> None:
    text = options_matrix.README.read_text(encoding="utf-8")
    for section in (options_matrix.SECTION, sim2_eval.SECTION):
        assert text.count(f"<!-- begin {section} -->") == 1
        assert text.count(f"<!-- end {section} -->") == 1
    folder = remarked.FOLDER / "README.md"
    assert folder.read_text(encoding="utf-8").count("<!-- begin remarked -->") == 1
    assert read_map(remarked.path_of("fr079", "doorways")).name == "fr079-doorways"
