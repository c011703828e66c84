from __future__ import annotations

import bz2
import gzip
import shutil
from pathlib import Path

import numpy as np
import pytest

from hallsnap import InputFileError, OdometryError
from hallsnap.io import OdometryFormat, detect_format, read_odometry, read_poses

DATA = Path(__file__).parents[1] / "data" / "aces"
EXCERPT = DATA / "aces-excerpt.clf.bz2"
TUM = "# timestamp tx ty tz qx qy qz qw\n0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n"
CSV = "t,dm,dr\n0,0,0\n1,1,0\n2,1,0\n"
CARMEN = "ODOM 0 0 0 0 0 0 5 h 0\nODOM 1 0 0 0 0 0 6 h 1\nODOM 2 0 0 0 0 0 7 h 2\n"


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("name", "fmt"),
    [
        ("a.csv", OdometryFormat.CSV),
        ("a.tum", OdometryFormat.TUM),
        ("a.clf", OdometryFormat.CARMEN),
        ("a.log", OdometryFormat.CARMEN),
        ("a.clf.gz", OdometryFormat.CARMEN),
        ("a.LOG.bz2", OdometryFormat.CARMEN),
        ("a.bag", OdometryFormat.ROSBAG),
        ("a.db3", OdometryFormat.ROSBAG),
        ("a.mcap", OdometryFormat.ROSBAG),
        ("metadata.yaml", OdometryFormat.ROSBAG),
    ],
)
def test_format_by_extension(tmp_path: Path, name: str, fmt: OdometryFormat) -> None:
    assert detect_format(write(tmp_path, name, "whatever")) is fmt


def test_a_folder_is_a_ros2_bag(tmp_path: Path) -> None:
    assert detect_format(tmp_path) is OdometryFormat.ROSBAG


@pytest.mark.parametrize(
    ("text", "fmt"),
    [
        (TUM, OdometryFormat.TUM),
        (CSV, OdometryFormat.CSV),
        (CARMEN, OdometryFormat.CARMEN),
        ("# CARMEN Logfile\n# message_name [message contents]\n", OdometryFormat.CARMEN),
        (b"#ROSBAG V2.0\n\x00\x01", OdometryFormat.ROSBAG),
        (b"SQLite format 3\x00...", OdometryFormat.ROSBAG),
        (b"\x89MCAP0\r\n", OdometryFormat.ROSBAG),
        (gzip.compress(CARMEN.encode()), OdometryFormat.CARMEN),
        (bz2.compress(CARMEN.encode()), OdometryFormat.CARMEN),
    ],
)
def test_format_by_content(tmp_path: Path, text: str | bytes, fmt: OdometryFormat) -> None:
    assert detect_format(write(tmp_path, "odometry.txt", text)) is fmt
    assert detect_format(write(tmp_path, "odometry", text)) is fmt


def test_a_long_tum_file_is_recognised_though_cut(tmp_path: Path) -> None:
    rows = "".join(f"{i * 0.1:.6f} {i} 0.5 0 0 0 0.1 0.99498744\n" for i in range(5000))
    assert detect_format(write(tmp_path, "traj.txt", rows)) is OdometryFormat.TUM


@pytest.mark.parametrize("text", ["hello there\n", "1 2 3\n4 5 6\n", ""])
def test_an_unknown_format_lists_the_formats(tmp_path: Path, text: str) -> None:
    p = write(tmp_path, "mystery.txt", text)
    with pytest.raises(
        InputFileError,
        match=r"mystery\.txt: cannot tell the odometry format .* expected one of: csv \(.*\), "
        r"tum \(.*\), carmen \(.*\), rosbag \(.*\); or name the format",
    ):
        detect_format(p)


def test_a_compressed_csv_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, "odo.csv.gz", gzip.compress(CSV.encode()))
    with pytest.raises(InputFileError, match=r"a compressed csv file; only CARMEN logs are read"):
        detect_format(p)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"gone\.csv: odometry file not found"):
        read_odometry(tmp_path / "gone.csv")


@pytest.mark.parametrize(("name", "text"), [("a.csv", CSV), ("a.tum", TUM), ("a.log", CARMEN)])
def test_each_format_is_read(tmp_path: Path, name: str, text: str) -> None:
    odo = read_odometry(write(tmp_path, name, text))
    np.testing.assert_allclose(odo.dm, [0.0, 1.0, 1.0])
    np.testing.assert_allclose(odo.t, [0.0, 1.0, 2.0])


def test_the_real_excerpt_and_its_copies(tmp_path: Path) -> None:
    plain = write(tmp_path, "aces.txt", bz2.decompress(EXCERPT.read_bytes()))
    renamed = tmp_path / "aces-log"
    shutil.copy(EXCERPT, renamed)
    expected = read_odometry(EXCERPT).dm
    for p in (plain, renamed):
        np.testing.assert_array_equal(read_odometry(p).dm, expected)


def test_a_named_format_overrides_the_guess(tmp_path: Path) -> None:
    p = write(tmp_path, "traj.csv", TUM)
    with pytest.raises(OdometryError):
        read_odometry(p)
    assert len(read_odometry(p, format="TUM")) == 3
    assert len(read_odometry(p, format=OdometryFormat.TUM)) == 3


def test_an_unknown_format_name_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, "a.csv", CSV)
    with pytest.raises(
        OdometryError, match=r"odometry format: expected one of csv .*; got 'kitti'"
    ):
        read_odometry(p, format="kitti")


def test_a_topic_for_a_file_that_is_no_bag(tmp_path: Path) -> None:
    p = write(tmp_path, "a.csv", CSV)
    with pytest.raises(OdometryError, match=r"a topic \(/odom\) is only read from ROS bags"):
        read_odometry(p, topic="/odom")


def test_a_ros_bag_is_read_through_the_dispatcher(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from test_rosbag import samples, write_bag

    bag = write_bag(tmp_path / "run", "mcap", {"/odom": samples()})
    assert len(read_odometry(bag, topic="/odom")) == 20
    assert len(read_poses(bag)) == 20


def test_poses_from_a_csv_of_poses() -> None:
    gt = read_poses(DATA / "groundtruth.csv")
    assert len(gt) == 440
    assert gt.t[0] == pytest.approx(21.0199, abs=1e-4)


def test_poses_of_every_text_format(tmp_path: Path) -> None:
    for name, text in (("a.tum", TUM), ("a.log", CARMEN)):
        assert read_poses(write(tmp_path, name, text)).x.tolist() == [0.0, 1.0, 2.0]
