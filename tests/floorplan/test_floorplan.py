from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from hallsnap import HallwayMap
from hallsnap.errors import InputFileError
from hallsnap.floorplan import (
    FloorPlanError,
    MarkedPoint,
    OccupancyGrid,
    PointInWallError,
    Walls,
    build_map,
    check_map,
    propose_points,
    read_occupancy,
    read_points,
    write_occupancy,
)
from hallsnap.io import read_map
from hallsnap.map_cli import add_map_commands, run_map

ROOT = Path(__file__).resolve().parents[2]
YAML = (
    "image: m.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: {neg}\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def corridor_walls() -> Walls:
    return Walls(np.array([[[-1.0, 1.0], [21.0, 1.0]], [[-1.0, -1.0], [21.0, -1.0]]]), ())


def pairs(hmap: HallwayMap) -> list[tuple[str, str]]:
    return sorted(tuple(sorted((hmap.ids[a], hmap.ids[b]))) for a, b in hmap.hallways.tolist())  # type: ignore[misc]


def write_grid(tmp_path: Path, pixels: np.ndarray, *, neg: int = 0, extra: str = "") -> Path:
    Image.fromarray(pixels.astype(np.uint8), mode="L").save(tmp_path / "m.pgm")
    path = tmp_path / "m.yaml"
    path.write_text(YAML.format(neg=neg) + extra)
    return path


def test_collinear_chain_is_reduced_to_adjacent_pairs() -> None:
    pts = [MarkedPoint(k, x, 0.0) for k, x in (("A", 0), ("B", 5), ("C", 12), ("D", 20))]
    assert pairs(build_map(pts, corridor_walls())) == [("A", "B"), ("B", "C"), ("C", "D")]


def test_walls_block_sight() -> None:
    walls = Walls(np.array([[[5.0, -5.0], [5.0, 5.0]]]), ())
    pts = [MarkedPoint("A", 0, 0), MarkedPoint("B", 10, 0), MarkedPoint("C", 0, 8)]
    assert pairs(build_map(pts, walls)) == [("A", "C")]


@pytest.mark.parametrize(("clearance", "expected"), [(0.3, [("A", "B")]), (1.2, [])])
def test_clearance_from_walls(clearance: float, expected: list[tuple[str, str]]) -> None:
    walls = Walls(np.array([[[0.0, 1.0], [10.0, 1.0]]]), ())
    pts = [MarkedPoint("A", -3, 0), MarkedPoint("B", 13, 0), MarkedPoint("C", -3, -30)]
    if expected:
        assert ("A", "B") in pairs(build_map(pts, walls, clearance_m=clearance))
    else:
        assert ("A", "B") not in pairs(build_map(pts, walls, clearance_m=clearance))


def test_grid_sight_and_clearance() -> None:
    free = np.zeros((5, 40), bool)
    free[1:4, :] = True  # a corridor 1.5 m wide
    grid = OccupancyGrid(~free, free, 0.5, (0.0, 0.0, 0.0))
    pts = [MarkedPoint("A", 1.0, 1.25), MarkedPoint("B", 19.0, 1.25)]
    assert pairs(build_map(pts, grid, clearance_m=0.5)) == [("A", "B")]
    with pytest.raises(FloorPlanError, match="no two of the 2 points see each other"):
        build_map(pts, grid, clearance_m=1.0)


def test_point_inside_a_wall() -> None:
    square = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]], float)
    walls = Walls(np.stack([square[:-1], square[1:]], 1), ((square,),))
    with pytest.raises(PointInWallError, match=r"point 'X' at \(2.00, 2.00\) is inside a wall"):
        build_map([MarkedPoint("X", 2, 2), MarkedPoint("Y", 9, 9)], walls)


def test_point_in_occupied_cell(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.ones((4, 4), bool), np.zeros((4, 4), bool), 1.0, (0, 0, 0))
    with pytest.raises(PointInWallError, match="inside an occupied or unknown cell"):
        build_map([MarkedPoint("X", 1, 1), MarkedPoint("Y", 2, 2)], grid)


@pytest.mark.parametrize("neg", [0, 1])
def test_yaml_negate_thresholds_and_origin(tmp_path: Path, neg: int) -> None:
    pixels = np.array([[0, 254, 205]])  # black, white, grey
    grid = read_occupancy(write_grid(tmp_path, pixels, neg=neg))
    # p = (255 - v) / 255, or v / 255 with negate: grey 205 is p = 0.20 (unknown) or 0.80
    occupied, free = ([True, False, False], [False, True, False])
    if neg:
        occupied, free = [False, True, True], [True, False, False]
    assert grid.occupied[0].tolist() == occupied
    assert grid.free[0].tolist() == free
    assert grid.pixel_to_world(np.array([0]), np.array([2])).tolist() == [[2.25, 2.25]]


def test_thresholds_move_the_classes(tmp_path: Path) -> None:
    text = (
        YAML.format(neg=0)
        .replace("occupied_thresh: 0.65", "occupied_thresh: 0.15")
        .replace("0.196", "0.1")
    )
    pixels = np.array([[205]])
    path = write_grid(tmp_path, pixels)
    path.write_text(text)
    assert read_occupancy(path).occupied.tolist() == [[True]]


def test_round_trip(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.eye(3, dtype=bool), np.fliplr(np.eye(3, dtype=bool)), 0.2, (1, 2, 0))
    write_occupancy(tmp_path / "g.yaml", grid)
    back = read_occupancy(tmp_path / "g.yaml")
    assert back.occupied.tolist() == grid.occupied.tolist()
    assert back.origin == (1.0, 2.0, 0.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("image m.pgm\n", r"m.yaml: expected map_server YAML fields \(key: value\), got a str"),
        ("image: [m.pgm\n", r"m.yaml line 2: expected map_server YAML, expected ',' or ']'"),
        ("# nothing\n", r"m.yaml: expected map_server YAML fields, got an empty file"),
        ("image: m.pgm\n", r"m.yaml: resolution: missing"),
        (YAML.format(neg=0).replace("0.5", "-1"), r"resolution: expected a positive number"),
        (
            YAML.format(neg=0).replace("[1.0, 2.0, 0.0]", "[1.0]"),
            r"origin: expected \[x, y, yaw\]",
        ),
        (YAML.format(neg=0) + "mode: fancy\n", r"mode: expected one of trinary, scale, raw"),
    ],
)
def test_bad_yaml(tmp_path: Path, text: str, message: str) -> None:
    write_grid(tmp_path, np.zeros((2, 2)))
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(FloorPlanError, match=message):
        read_occupancy(tmp_path / "m.yaml")


def test_missing_image(tmp_path: Path) -> None:
    (tmp_path / "m.yaml").write_text(YAML.format(neg=0))
    with pytest.raises(InputFileError, match=r"m.yaml: image: .*m.pgm not found"):
        read_occupancy(tmp_path / "m.yaml")


def test_check_map_finds_each_problem() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 5, -5), ("D", 5, 5), ("E", 30, 0), ("F", 30, 0.3)],
        [("A", "B"), ("C", "D"), ("E", "F")],
    )
    lines = check_map(hmap)
    assert any(line.startswith("disconnected:") for line in lines)
    assert "hallways 'A'-'B' and 'C'-'D' cross at (5.00, 0.00) without an intersection" in lines
    assert "hallway 'E'-'F' is 0.30 m long (shorter than 1 m)" in lines
    assert any("points 'E' and 'F' are 0.30 m apart" in line for line in lines)


def test_propose_finds_a_cross() -> None:
    free = np.zeros((40, 60), bool)
    free[18:23, 5:55] = True
    free[5:35, 28:33] = True
    grid = OccupancyGrid(~free, free, 0.25, (0.0, 0.0, 0.0))
    kinds = sorted(p.kind for p in propose_points(grid, min_stub_m=1.0))
    assert kinds == ["dead end"] * 4 + ["junction"]


def test_points_csv_errors(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("id,x\nA,1\n")
    with pytest.raises(FloorPlanError, match="line 1: expected a header with id, x, y; missing y"):
        read_points(tmp_path / "p.csv")


def test_cli_build_check_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    free = np.zeros((5, 40), bool)
    free[1:4, :] = True
    write_occupancy(tmp_path / "g.yaml", OccupancyGrid(~free, free, 0.5, (0.0, 0.0, 0.0)))
    (tmp_path / "p.csv").write_text("id,x,y\nA,1,1.25\nB,10,1.25\nC,19,1.25\n")
    import argparse

    parser = argparse.ArgumentParser()
    add_map_commands(
        parser.add_subparsers(dest="command"), argparse.ArgumentParser(add_help=False)
    )
    out = tmp_path / "m.json"
    args = parser.parse_args(
        [
            "map",
            "build",
            "--grid",
            str(tmp_path / "g.yaml"),
            "--points",
            str(tmp_path / "p.csv"),
            "-o",
            str(out),
        ]
    )
    assert run_map(args) == 0
    assert pairs(read_map(out)) == [("A", "B"), ("B", "C")]
    assert run_map(parser.parse_args(["map", "check", str(out)])) == 0
    png = tmp_path / "m.png"
    args = parser.parse_args(
        ["map", "show", str(out), "--grid", str(tmp_path / "g.yaml"), "-o", str(png)]
    )
    assert run_map(args) == 0
    assert png.stat().st_size > 1000


def test_aces_grid_is_small_and_readable() -> None:
    grid = read_occupancy(ROOT / "examples" / "aces" / "aces_map.yaml")
    assert (ROOT / "examples" / "aces" / "aces_map.pgm").stat().st_size < 400_000
    assert grid.free.sum() > 50_000


def test_yaml_written_by_pyyaml_with_block_lists_is_read(tmp_path: Path) -> None:
    yaml = pytest.importorskip("yaml")
    write_grid(tmp_path, np.array([[0, 254, 205]]))
    fields = {
        "image": "m.pgm",
        "resolution": 0.5,
        "origin": [1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    text = yaml.safe_dump(fields, default_flow_style=False)
    assert "- 1.0\n" in text  # a block-style list, one item per line
    (tmp_path / "m.yaml").write_text("# written by PyYAML\n" + text)
    grid = read_occupancy(tmp_path / "m.yaml")
    assert grid.origin == (1.0, 2.0, 0.0)
    assert grid.free[0].tolist() == [False, True, False]


def test_yaml_tags_that_would_run_code_are_refused(tmp_path: Path) -> None:
    write_grid(tmp_path, np.zeros((2, 2)))
    (tmp_path / "m.yaml").write_text("image: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(FloorPlanError, match=r"m.yaml line 1: expected map_server YAML"):
        read_occupancy(tmp_path / "m.yaml")
