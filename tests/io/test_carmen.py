from __future__ import annotations

import bz2
import gzip
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest

from hallsnap import InputFileError, OdometryError
from hallsnap.io import (
    CarmenMessage,
    read_odometry_carmen,
    read_odometry_csv,
    read_path_csv,
    read_poses_carmen,
)

DATA = Path(__file__).parents[1] / "data" / "aces"
EXCERPT = DATA / "aces-excerpt.clf.bz2"


def write(tmp_path: Path, text: str, name: str = "robot.log") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def odom(x: float, y: float, theta: float, t: float) -> str:
    return f"ODOM {x} {y} {theta} 0.1 0.0 0.0 {t + 1000} host {t}\n"


def flaser(ranges: int, pose: str, t: float) -> str:
    return f"FLASER {ranges} {' '.join(['1.5'] * ranges)} 9 9 9 {pose} {t + 1000} host {t}\n"


def robotlaser(
    ranges: int, remissions: int | None, robot: str, t: float, *, remission_mode: bool = True
) -> str:
    params = "0 -1.5708 3.1416 0.0175 81.9 0.01" + (" 0" if remission_mode else "")
    counts = f"{ranges} {' '.join(['2.00'] * ranges)}"
    if remissions is not None:
        counts += f" {remissions} {' '.join(['0.5'] * remissions)}"
    return f"ROBOTLASER1 {params} {counts} 7 7 7 {robot} 0.3 0.0 0.5 0.2 1.0 {t + 1000} host {t}\n"


# --- the real excerpt -------------------------------------------------------------------


def test_excerpt_poses_are_the_rows_of_odometry_csv() -> None:
    poses = read_poses_carmen(EXCERPT)
    t, x, y, theta = read_path_csv(DATA / "odometry.csv")
    rows = np.searchsorted(t, poses.t)
    assert len(poses) == 150
    np.testing.assert_array_equal(t[rows], poses.t)
    np.testing.assert_array_equal(x[rows], poses.x)
    np.testing.assert_array_equal(y[rows], poses.y)
    np.testing.assert_allclose(np.angle(np.exp(1j * (theta[rows] - poses.theta))), 0, atol=1e-12)


def test_excerpt_increments_match_the_csv_reader() -> None:
    odo = read_odometry_carmen(EXCERPT)
    full = read_odometry_csv(DATA / "odometry.csv")
    first = int(np.searchsorted(full.t, odo.t[0]))
    # the first increment of the excerpt is 0 by construction; the rest are the log's
    np.testing.assert_allclose(odo.dm[1:], full.dm[first + 1 : first + len(odo)], atol=1e-12)
    np.testing.assert_allclose(odo.dr[1:], full.dr[first + 1 : first + len(odo)], atol=1e-12)
    assert 9 < odo.dm.sum() < 11  # about 10 m down the corridor


def test_flaser_odometry_poses_follow_the_odom_lines() -> None:
    lasers = read_poses_carmen(EXCERPT, message=CarmenMessage.FLASER)
    odom_poses = read_poses_carmen(EXCERPT, message="odom")
    assert len(lasers) == 150
    x = np.interp(lasers.t, odom_poses.t, odom_poses.x)
    y = np.interp(lasers.t, odom_poses.t, odom_poses.y)
    assert np.hypot(x - lasers.x, y - lasers.y).max() < 0.15


@pytest.mark.parametrize("compress", ["plain", "gz", "bz2"])
def test_plain_gzip_and_bzip2_read_alike(tmp_path: Path, compress: str) -> None:
    text = bz2.decompress(EXCERPT.read_bytes())
    p = tmp_path / f"aces.clf{'' if compress == 'plain' else '.' + compress}"
    p.write_bytes({"plain": text, "gz": gzip.compress(text), "bz2": bz2.compress(text)}[compress])
    np.testing.assert_array_equal(read_poses_carmen(p).x, read_poses_carmen(EXCERPT).x)


def test_compression_is_told_by_content_not_name(tmp_path: Path) -> None:
    p = tmp_path / "aces.log"
    shutil.copy(EXCERPT, p)  # bzip2 data under a plain name
    assert len(read_poses_carmen(p)) == 150


def test_a_compressed_name_on_plain_data_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, odom(0, 0, 0, 0) + odom(1, 0, 0, 1), "robot.log.gz")
    with pytest.raises(InputFileError, match=r"robot\.log\.gz: the name ends in \.gz, but"):
        read_poses_carmen(p)


def test_a_truncated_compressed_log_is_an_input_error(tmp_path: Path) -> None:
    p = tmp_path / "cut.clf.bz2"
    p.write_bytes(EXCERPT.read_bytes()[:5000])
    with pytest.raises(InputFileError, match=r"cut\.clf\.bz2: cannot decompress after line \d+"):
        read_poses_carmen(p)


# --- which message -------------------------------------------------------------------------


def test_odom_lines_are_preferred_to_laser_poses(tmp_path: Path) -> None:
    p = write(
        tmp_path,
        flaser(3, "5 5 0", 0.0)
        + odom(0, 0, 0, 0.1)
        + flaser(3, "6 5 0", 0.15)
        + odom(1, 0, 0, 0.2),
    )
    assert read_poses_carmen(p).x.tolist() == [0.0, 1.0]
    assert read_poses_carmen(p, message="FLASER").x.tolist() == [5.0, 6.0]


def test_flaser_odometry_pose_is_used_not_the_laser_pose(tmp_path: Path) -> None:
    p = write(
        tmp_path, "PARAM a b host 0\n" + flaser(4, "1 2 0.5", 0.0) + flaser(4, "2 2 0.5", 1.0)
    )
    poses = read_poses_carmen(p)
    assert poses.x.tolist() == [1.0, 2.0]
    assert poses.theta.tolist() == [0.5, 0.5]
    assert poses.t.tolist() == [0.0, 1.0]


@pytest.mark.parametrize("remissions", [None, 0, 3])
def test_robotlaser_robot_pose_is_read(tmp_path: Path, remissions: int | None) -> None:
    p = write(
        tmp_path,
        robotlaser(5, remissions, "1 0 0.25", 0.0)
        + flaser(3, "9 9 9", 0.5)
        + robotlaser(5, remissions, "3 0 0.25", 1.0),
    )
    poses = read_poses_carmen(p)  # ROBOTLASER1 before FLASER
    assert poses.x.tolist() == [1.0, 3.0]
    assert poses.theta.tolist() == [0.25, 0.25]


@pytest.mark.parametrize("remissions", [0, 2])
def test_robotlaser_of_older_writers_without_remission_mode(
    tmp_path: Path, remissions: int
) -> None:
    p = write(
        tmp_path,
        robotlaser(180, remissions, "1 0 0.5", 0.0, remission_mode=False)
        + robotlaser(180, remissions, "2 0 0.5", 1.0, remission_mode=False),
    )
    assert read_poses_carmen(p).x.tolist() == [1.0, 2.0]


def test_comments_blank_lines_and_other_messages_are_skipped(tmp_path: Path) -> None:
    p = write(
        tmp_path,
        "# CARMEN Logfile\n\nPARAM robot_use_laser on host 0\nSYNC tag host 0\n"
        + odom(0, 0, 0, 0)
        + "RLASER 2 1 1 0 0 0 0 0 0 0 host 0\n"
        + odom(0, 1, 0, 1),
    )
    assert read_poses_carmen(p).y.tolist() == [0.0, 1.0]


# --- time -----------------------------------------------------------------------------------


def test_jitter_is_repaired_with_a_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    p = write(
        tmp_path,
        odom(0, 0, 0, 0.0)
        + odom(1, 0, 0, 0.5)
        + odom(2, 0, 0, 0.4)
        + odom(3, 0, 0, 0.6)
        + odom(4, 0, 0, 0.55)
        + odom(5, 0, 0, 1.2),
    )
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        poses = read_poses_carmen(p)
    assert poses.t.tolist() == [0.0, 0.5, 0.5, 0.6, 0.6, 1.2]
    assert poses.x.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert "2 timestamps went backwards by up to 0.100 s" in caplog.text
    assert "the first at line 3" in caplog.text


def test_an_isolated_spike_is_lowered_not_spread(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # a stamp printed wrongly (1.0 among 0.3 s steps) would otherwise hold back two more
    p = write(
        tmp_path,
        odom(0, 0, 0, 0.0)
        + odom(1, 0, 0, 1.0)
        + odom(2, 0, 0, 0.6)
        + odom(3, 0, 0, 0.9)
        + odom(4, 0, 0, 1.2),
    )
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        poses = read_poses_carmen(p)
    assert poses.t.tolist() == pytest.approx([0.0, 0.3, 0.6, 0.9, 1.2])
    assert "1 isolated timestamp spike lowered" in caplog.text


def test_a_large_step_back_in_time_is_an_error(tmp_path: Path) -> None:
    p = write(tmp_path, "# c\n" + odom(0, 0, 0, 10.0) + odom(1, 0, 0, 8.5) + odom(2, 0, 0, 11))
    with pytest.raises(OdometryError, match=r"robot\.log line 3: time goes back 1\.5 s"):
        read_poses_carmen(p)


def test_the_jitter_bound_is_a_knob(tmp_path: Path) -> None:
    p = write(tmp_path, odom(0, 0, 0, 1.0) + odom(1, 0, 0, 0.8) + odom(2, 0, 0, 2.0))
    assert len(read_poses_carmen(p)) == 3
    with pytest.raises(OdometryError, match=r"line 2: time goes back 0\.2 s"):
        read_poses_carmen(p, max_jitter_s=0.1)


def test_time_is_the_logger_timestamp(tmp_path: Path) -> None:
    p = write(tmp_path, "ODOM 0 0 0 0 0 0 500.0 host 3.0\nODOM 1 0 0 0 0 0 400.0 host 4.0\n")
    assert read_poses_carmen(p).t.tolist() == [3.0, 4.0]


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("ODOM 1 2 3 0 0 0 5 host\n", r"line 2: ODOM x y theta .* expected 10 fields, got 9"),
        (
            "ODOM 1 abc 3 0 0 0 5 host 5\n",
            r"line 2: ODOM field y: expected a finite number, got 'abc'",
        ),
        (
            "ODOM nan 0 3 0 0 0 5 host 5\n",
            r"line 2: ODOM field x: expected a finite number, got 'nan'",
        ),
        (
            "ODOM 1 0 3 0 0 0 5 host x5\n",
            r"line 2: ODOM field logger_timestamp: expected a finite",
        ),
        (
            "FLASER 3 1 1 0 0 0 1 1 1 5 host 5\n",
            r"line 2: FLASER with 3 readings: expected 14 fields, got 13",
        ),
        ("FLASER x 1 1\n", r"line 2: FLASER field num_readings: expected a count"),
        ("FLASER\n", r"line 2: FLASER: expected num_readings after the name"),
        ("ROBOTLASER1 0 0 0\n", r"line 2: ROBOTLASER1: expected laser_type .* the 4 fields"),
        (
            "ROBOTLASER1 0 0 0 0 0 0 0 2 1 1 -4 0 0 0 0 0 0 0 0 0 0 0 0 5 h 5\n",
            r"line 2: ROBOTLASER1: expected laser_type .* the 27 fields do not fit",
        ),
        (
            "ROBOTLASER1 0 0 0 0 0 0 0 2 1 1 1 0.5 0 0 0 0 0 0 5 h 5\n",
            r"line 2: ROBOTLASER1: expected .* the 22 fields do not fit that",
        ),
    ],
)
def test_malformed_lines_are_named(tmp_path: Path, line: str, message: str) -> None:
    p = write(tmp_path, odom(0, 0, 0, 0) + line + odom(1, 0, 0, 9))
    with pytest.raises(OdometryError, match=message):
        read_poses_carmen(p, message=line.split()[0])


def test_a_log_without_pose_messages_lists_what_it_has(tmp_path: Path) -> None:
    p = write(tmp_path, "# c\nPARAM a b host 0\nSYNC x host 0\n")
    with pytest.raises(
        OdometryError,
        match=r"expected CARMEN ODOM, ROBOTLASER1 or FLASER lines, found none "
        r"\(message types in the file: PARAM, SYNC\)",
    ):
        read_poses_carmen(p)


def test_a_single_pose_is_too_few(tmp_path: Path) -> None:
    p = write(tmp_path, odom(0, 0, 0, 0))
    with pytest.raises(OdometryError, match=r"robot\.log: expected at least 2 ODOM lines, got 1"):
        read_poses_carmen(p)


def test_an_asked_for_message_that_is_absent(tmp_path: Path) -> None:
    p = write(tmp_path, odom(0, 0, 0, 0) + odom(1, 0, 0, 1))
    with pytest.raises(OdometryError, match=r"expected at least 2 FLASER lines, got 0"):
        read_poses_carmen(p, message="FLASER")


def test_an_unknown_message_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, odom(0, 0, 0, 0) + odom(1, 0, 0, 1))
    with pytest.raises(
        OdometryError, match=r"expected one of ODOM, ROBOTLASER1, FLASER, got 'GPS'"
    ):
        read_poses_carmen(p, message="GPS")


def test_binary_data_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "robot.log"
    p.write_bytes(b"ODOM 0 0 0 0 0 0 0 h 0\n\x00\x01\x02\n")
    with pytest.raises(InputFileError, match=r"robot\.log line 2: expected a text CARMEN log"):
        read_poses_carmen(p)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"nope\.clf: CARMEN log file not found"):
        read_poses_carmen(tmp_path / "nope.clf")
    with pytest.raises(InputFileError, match=r"expected a CARMEN log file, got a directory"):
        read_poses_carmen(tmp_path)
