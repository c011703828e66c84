from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hallsnap import InputFileError, Odometry, OdometryError, SnappedPath
from hallsnap.io import read_odometry_tum, read_poses_tum, write_path_tum


def write(tmp_path: Path, text: str, name: str = "traj.tum") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def snapped(t: np.ndarray, x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> SnappedPath:
    return SnappedPath(t, x, y, theta, np.zeros((0, 2)), np.zeros(0))


def test_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    n = 400
    t = 1.7e9 + np.cumsum(rng.uniform(0.05, 0.2, n))
    x, y = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    p = tmp_path / "path.tum"
    write_path_tum(p, snapped(t, x, y, theta))
    back = read_poses_tum(p)
    np.testing.assert_allclose(back.t, t, atol=5e-7, rtol=0)
    np.testing.assert_allclose(back.x, x, atol=5e-5)
    np.testing.assert_allclose(back.y, y, atol=5e-5)
    np.testing.assert_allclose(np.angle(np.exp(1j * (back.theta - theta))), 0, atol=1e-8)


def test_rows_without_a_position_are_left_out(tmp_path: Path) -> None:
    t = np.arange(5.0)
    x = np.array([0.0, np.nan, 2.0, 3.0, np.nan])
    p = tmp_path / "path.tum"
    write_path_tum(p, snapped(t, x, np.zeros(5), np.zeros(5)))
    assert read_poses_tum(p).t.tolist() == [0.0, 2.0, 3.0]


def test_written_file_is_what_evo_reads(tmp_path: Path) -> None:
    p = tmp_path / "path.tum"
    write_path_tum(
        p, snapped(np.array([0.5, 1.0]), np.ones(2), np.zeros(2), np.array([0.0, -1.0]))
    )
    lines = p.read_text().splitlines()
    assert lines[0].startswith("#")
    # evo splits on single spaces and needs exactly 8 entries, no trailing delimiter
    rows = [line.split(" ") for line in lines[1:]]
    assert [len(r) for r in rows] == [8, 8]
    q = np.array([[float(v) for v in r[4:]] for r in rows])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1, atol=1e-8)
    assert rows[1][3] == "0"  # z = 0


def test_the_write_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import hallsnap.io.tum

    def broken(*args: object) -> bytes:
        raise OSError("disk full")

    p = tmp_path / "path.tum"
    p.write_text("old\n")
    monkeypatch.setattr(hallsnap.io.tum, "format_csv", broken)
    with pytest.raises(OSError, match="disk full"):
        write_path_tum(p, snapped(np.arange(3.0), np.zeros(3), np.zeros(3), np.zeros(3)))
    assert p.read_text() == "old\n"
    assert [q.name for q in tmp_path.iterdir()] == ["path.tum"]


def test_comments_blank_lines_and_any_whitespace(tmp_path: Path) -> None:
    p = write(
        tmp_path,
        "# timestamp tx ty tz qx qy qz qw\n\n"
        "1.0  0 0 0\t0 0 0 1\n"
        "  # a comment inside\n"
        "2.0 3 4 9 0 0 1 0  # turned around\n",
    )
    poses = read_poses_tum(p)
    assert poses.t.tolist() == [1.0, 2.0]
    assert poses.x.tolist() == [0.0, 3.0]
    assert poses.y.tolist() == [0.0, 4.0]
    assert poses.theta.tolist() == pytest.approx([0.0, np.pi])


@given(st.floats(-3.1, 3.1), st.floats(0.1, 10))
@settings(max_examples=50, deadline=None)
def test_yaw_of_scaled_quaternions(yaw: float, scale: float) -> None:
    from hallsnap.io.poses import yaw_of_quaternion

    q = scale * np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    assert float(yaw_of_quaternion(*q)) == pytest.approx(yaw, abs=1e-9)


def test_yaw_ignores_a_small_roll(tmp_path: Path) -> None:
    # yaw 0.5 then roll 0.1 about the body x axis: q = q_yaw * q_roll
    cy, sy, cr, sr = np.cos(0.25), np.sin(0.25), np.cos(0.05), np.sin(0.05)
    qw, qx, qy, qz = cy * cr, cy * sr, sy * sr, sy * cr
    p = write(tmp_path, f"0 0 0 0 0 0 0 1\n1 1 0 0 {qx} {qy} {qz} {qw}\n")
    assert read_poses_tum(p).theta[1] == pytest.approx(0.5, abs=1e-9)


def test_odometry_is_the_increments_of_the_poses(tmp_path: Path) -> None:
    p = write(tmp_path, "0 0 0 0 0 0 0 1\n1 2 0 0 0 0 0 1\n2 2 0 0 0 0 0.7071068 0.7071068\n")
    odo = read_odometry_tum(p)
    expected = Odometry.from_poses([0, 1, 2], [0, 2, 2], [0, 0, 0], [0, 0, np.pi / 2])
    np.testing.assert_allclose(odo.dm, expected.dm, atol=1e-9)
    np.testing.assert_allclose(odo.dr, expected.dr, atol=1e-6)


def test_a_camera_frame_gets_a_warning(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    # optical frame: z forward, pitched 90 degrees from upright
    q = f"0 {np.sin(np.pi / 4)} 0 {np.cos(np.pi / 4)}"
    p = write(tmp_path, f"0 0 0 0 {q}\n1 0 0 1 {q}\n")
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        read_poses_tum(p)
    assert "tilted 90 deg from upright" in caplog.text


def test_jitter_is_repaired_and_a_jump_back_refused(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    p = write(tmp_path, "# h\n0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n0.9 2 0 0 0 0 0 1\n")
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        assert read_poses_tum(p).t.tolist() == [0.0, 1.0, 1.0]
    assert "1 timestamp went backwards by up to 0.100 s" in caplog.text
    p = write(tmp_path, "# h\n5 0 0 0 0 0 0 1\n6 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n")
    with pytest.raises(OdometryError, match=r"traj\.tum line 4: time goes back 4 s"):
        read_poses_tum(p)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n",
            r"line 1: expected 8 numbers \(timestamp tx .*\), got 7",
        ),
        ("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n", r"line 2: expected 8 numbers .*got 7 fields"),
        (
            "# h\n0 0 0 0 0 0 0 1\n1 a 0 0 0 0 0 1\n",
            r"line 3: column tx: expected a number, got 'a'",
        ),
        ("0 0 0 0 0 0 0 1\n1 0 nan 0 0 0 0 1\n", r"line 2: column ty: expected a finite number"),
        ("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 0\n", r"line 2: expected a unit quaternion .*all zeros"),
        ("0 0 0 0 0 0 0 1\n", r"traj\.tum: expected at least 2 poses, got 1"),
        ("# only a comment\n", r"traj\.tum: expected at least 2 poses, got 0"),
    ],
)
def test_bad_input_is_named(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(OdometryError, match=message):
        read_poses_tum(write(tmp_path, text))


def test_binary_and_missing_files(tmp_path: Path) -> None:
    p = tmp_path / "traj.tum"
    p.write_bytes(b"\x00\x01\x02")
    with pytest.raises(InputFileError, match=r"expected a text TUM trajectory file, got binary"):
        read_poses_tum(p)
    with pytest.raises(InputFileError, match=r"none\.tum: TUM trajectory file not found"):
        read_poses_tum(tmp_path / "none.tum")
