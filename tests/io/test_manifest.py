from __future__ import annotations

from pathlib import Path

import pytest

from hallsnap.errors import BatchError, InputFileError
from hallsnap.io.manifest import gather_logs, is_manifest, log_name, read_manifest


def _manifest(folder: Path, text: str) -> Path:
    path = folder / "runs.csv"
    path.write_text(text)
    return path


def test_a_manifest_gives_every_column(tmp_path: Path) -> None:
    path = _manifest(
        tmp_path,
        "Odometry,Start,heading_deg,start_pose,map,readings,groundtruth,notes\n"
        "day1/robot.clf.bz2,A,90,,m.json,r.csv,gt.csv,first\n"
        "\n"
        'day2/odometry.csv,,,"1.5, -2, 180",,,,\n',
    )
    first, second = read_manifest(path)
    assert first.name == "day1/robot"
    assert first.odometry == tmp_path / "day1/robot.clf.bz2"
    assert (first.start, first.heading_deg, first.start_pose) == ("A", 90.0, None)
    assert (first.map, first.readings, first.groundtruth) == (
        tmp_path / "m.json",
        tmp_path / "r.csv",
        tmp_path / "gt.csv",
    )
    assert second.name == "day2/odometry"
    assert (second.start, second.start_pose, second.map) == (None, (1.5, -2.0, 180.0), None)


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (",A,0,", "line 2: column odometry: expected a path, got nothing"),
        ("a.csv,A,east,", "line 2: column heading_deg: expected degrees, got 'east'"),
        ("a.csv,A,nan,", "line 2: column heading_deg: expected degrees, got 'nan'"),
        ('a.csv,,,"1,2"', "line 2: column start_pose: expected X,Y,DEG, got '1,2'"),
        ('a.csv,,,"1,2,x"', "line 2: column start_pose: expected degrees, got 'x'"),
        ('a.csv,A,,"1,2,3"', "line 2: expected start or start_pose, got both"),
    ],
)
def test_manifest_errors_name_the_line_and_column(tmp_path: Path, row: str, message: str) -> None:
    path = _manifest(tmp_path, "odometry,start,heading_deg,start_pose\n" + row + "\n")
    with pytest.raises(BatchError, match=message):
        read_manifest(path)


def test_a_manifest_without_an_odometry_column_is_no_manifest(tmp_path: Path) -> None:
    path = _manifest(tmp_path, "t,dm,dr\n0,0,0\n")
    assert not is_manifest(path)
    with pytest.raises(BatchError, match="line 1: expected a column odometry, got t,dm,dr"):
        read_manifest(path)


def test_logs_outside_the_manifests_folder_are_named_from_the_folder_they_share(
    tmp_path: Path,
) -> None:
    (tmp_path / "lists").mkdir()
    path = tmp_path / "lists" / "runs.csv"
    path.write_text("odometry,start\n../data/a/odo.csv,A\n../data/b/odo.csv,A\n")
    assert [log.name for log in read_manifest(path)] == ["a/odo", "b/odo"]


def test_gather_logs_expands_globs_and_reads_manifests(tmp_path: Path) -> None:
    for name in ("x/odometry.csv", "y/odometry.csv", "z/deep/odometry.tum"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("t,dm,dr\n")
    _manifest(tmp_path, "odometry,start\nm1.csv,A\n")
    logs = gather_logs([str(tmp_path / "*" / "odometry.csv"), str(tmp_path / "runs.csv")])
    assert [log.name for log in logs] == ["m1", "x/odometry", "y/odometry"]
    deep = gather_logs([str(tmp_path / "**" / "*.tum")])
    assert [log.name for log in deep] == ["odometry"]
    missing = gather_logs([str(tmp_path / "gone.csv")])  # its log's error, later
    assert [log.name for log in missing] == ["gone"]


def test_gather_logs_refuses_an_empty_glob_and_two_logs_of_one_name(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"nothing\*\.csv: no file matches this pattern"):
        gather_logs([str(tmp_path / "nothing*.csv")])
    (tmp_path / "a.csv").write_text("t,dm,dr\n")
    (tmp_path / "a.tum").write_text("0 0 0 0 0 0 0 1\n")
    with pytest.raises(BatchError, match="both are named 'a'"):
        gather_logs([str(tmp_path / "a.csv"), str(tmp_path / "a.tum")])


@pytest.mark.parametrize(
    ("path", "name"),
    [
        ("/r/a/odometry.csv", "a/odometry"),
        ("/r/robot.clf.gz", "robot"),
        ("/r/b/run.2024.csv", "b/run.2024"),
        ("/r/x.bag", "x"),
    ],
)
def test_log_names_drop_the_suffix(path: str, name: str) -> None:
    assert log_name(Path(path), Path("/r")) == name
