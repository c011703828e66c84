from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap.cli import main
from hallsnap.errors import HallsnapError, InputFileError
from hallsnap.view_run import RunView, point_xy, read_run


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("view") / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    return out


def test_a_run_folder_reads_back_with_its_summary_path_and_readings(demo_folder: Path) -> None:
    run = read_run(demo_folder)
    summary = json.loads((demo_folder / "summary.json").read_text())
    assert run.summary == summary
    assert run.hmap.name == "office"
    assert list(run.path) == ["t", "x", "y", "theta"]
    assert run.extra_columns() == []
    assert run.dead_reckoning is None
    assert run.readings is not None
    assert list(run.readings.columns) == ["t", "temperature_c", "humidity_pct"]
    assert np.isfinite(run.readings.x).all()
    assert run.path["x"].size == run.path["t"].size > 1000


def test_a_column_path_csv_gains_is_read_as_an_extra_column(
    demo_folder: Path, tmp_path: Path
) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "summary.json").write_text((demo_folder / "summary.json").read_text())
    lines = (demo_folder / "path.csv").read_text().splitlines()
    rows = [lines[0] + ",p_on_map,sigma_m"] + [f"{r},0.5,{k % 7}" for k, r in enumerate(lines[1:])]
    (folder / "path.csv").write_text("\n".join(rows) + "\n")
    run = read_run(folder)
    assert run.extra_columns() == ["p_on_map", "sigma_m"]
    assert run.path["sigma_m"][:8].tolist() == [0, 1, 2, 3, 4, 5, 6, 0]
    assert run.readings is None


def test_a_folder_without_a_summary_says_so(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"summary.json: summary file not found"):
        read_run(tmp_path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[1, 2]", "expected hallsnap's summary.json, with segments"),
        ("{not json", "expected hallsnap's summary.json: Expecting property name"),
        ('{"segments": []}', "expected a map_file naming the map"),
    ],
)
def test_a_summary_that_is_not_a_snaps_says_so(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "summary.json").write_text(text)
    with pytest.raises(HallsnapError, match=message):
        read_run(tmp_path)


def test_a_path_csv_with_text_in_it_names_the_file(demo_folder: Path, tmp_path: Path) -> None:
    (tmp_path / "summary.json").write_text((demo_folder / "summary.json").read_text())
    (tmp_path / "path.csv").write_text("t,x,y,theta\n0,1,2,3\n1,a,2,3\n")
    with pytest.raises(HallsnapError, match=r"path.csv: expected numbers under t,x,y,theta"):
        read_run(tmp_path)


def test_a_readings_csv_without_located_columns_is_refused(
    demo_folder: Path, tmp_path: Path
) -> None:
    for name in ("summary.json", "path.csv"):
        (tmp_path / name).write_text((demo_folder / name).read_text())
    (tmp_path / "readings.csv").write_text("t,temp\n0,1\n")
    with pytest.raises(InputFileError, match=r"readings.csv: expected hallsnap's readings.csv"):
        read_run(tmp_path)


def test_points_by_id_and_turnaround_points_by_their_hallway_and_offset() -> None:
    hmap = toy_map("grid")
    assert point_xy(hmap, "12") == (20.0, 10.0)
    assert point_xy(hmap, "01~11@2.5") == (10.0, 2.5)
    with pytest.raises(HallsnapError, match=r"point 'Q': not an intersection of map 'grid'"):
        point_xy(hmap, "Q")


def test_a_view_needs_positions_and_times() -> None:
    with pytest.raises(HallsnapError, match=r"path: expected columns t, x, y; missing y"):
        RunView(toy_map("grid"), {}, {"t": np.zeros(2), "x": np.zeros(2)})
