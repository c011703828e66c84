from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hallsnap import InputFileError, Odometry, OdometryError
from hallsnap.io import read_odometry_csv, write_odometry_csv


def write(tmp_path: Path, text: str | bytes, name: str = "odo.csv") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def test_increments_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    odo = Odometry(
        np.cumsum(rng.uniform(0.01, 0.1, 500)), rng.normal(0, 0.05, 500), rng.normal(0, 0.01, 500)
    )
    p = tmp_path / "o.csv"
    write_odometry_csv(p, odo)
    back = read_odometry_csv(p)
    np.testing.assert_allclose(back.t, odo.t, atol=5e-7)
    np.testing.assert_allclose(back.dm, odo.dm, atol=5e-7)
    np.testing.assert_allclose(back.dr, odo.dr, atol=5e-8)


def test_columns_are_found_by_name_and_extras_ignored(tmp_path: Path) -> None:
    p = write(tmp_path, "note, DR ,t,dm\nstart,0.0,0,0\n,0.1,1,2.5\n")
    odo = read_odometry_csv(p)
    assert odo.dm.tolist() == [0.0, 2.5]
    assert odo.dr.tolist() == [0.0, 0.1]


def test_poses_become_increments(tmp_path: Path) -> None:
    p = write(tmp_path, "t,x,y,theta\n0,0,0,0\n1,1,0,0\n2,1,1,1.5707963\n")
    odo = read_odometry_csv(p)
    assert odo.dm.round(4).tolist() == [0.0, 1.0, 0.7071]
    assert odo.dr.round(4).tolist() == [0.0, 0.0, 1.5708]


def test_a_byte_order_mark_and_crlf_are_fine(tmp_path: Path) -> None:
    p = write(tmp_path, "\ufefft,dm,dr\r\n0,0,0\r\n1,1,0\r\n".encode())
    assert read_odometry_csv(p).dm.tolist() == [0.0, 1.0]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "empty file; expected a header line"),
        ("t,dm,dr\n", "header only; expected at least 2 samples"),
        ("t,dm\n0,0\n1,1\n", "line 1: expected columns t,dm,dr or t,x,y,theta, found t,dm"),
        ("t,speed,dr\n0,0,0\n", "found t,speed,dr"),
        ("t,dm,dr\n0,0,0\n1,fast,0\n", "line 3: column dm: expected a number, got 'fast'"),
        ("t,dm,dr\n0,0,0\n1,nan,0\n", "line 3: dm is nan"),
        ("t,dm,dr\n0,0,0\n1,0,inf\n2,0,0\n", "line 3: dr is inf"),
        ("t,dm,dr\n0,0,0\n\n# comment\n2,0,0\n1,0,0\n", "line 6: time goes backwards"),
        ("t,dm,dr\n0,0,0\n1,0\n", "line 3: expected 3 fields, got 2"),
        ("t,dm,dr\n0,0,0\n", "expected at least 2 samples after line 1, got 1"),
        ("t,dm,dr\n0,0,0\n50000000,1,0\n1e8,1,0\n", "expected seconds.*nanoseconds"),
    ],
)
def test_bad_odometry_files_name_the_line(tmp_path: Path, content: str, message: str) -> None:
    p = write(tmp_path, content)
    with pytest.raises(OdometryError, match=message) as info:
        read_odometry_csv(p)
    assert str(info.value).startswith(str(p))
    assert "\n" not in str(info.value)


def test_binary_garbage_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, bytes(range(256)) * 4)
    with pytest.raises(InputFileError, match="expected a text CSV file, got binary data"):
        read_odometry_csv(p)


def test_undecodable_text_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, b"t,dm,dr\n0,0,0\n\xff\xfe\xfa,1,1\n")
    with pytest.raises(InputFileError, match="expected UTF-8 text"):
        read_odometry_csv(p)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="odometry file not found"):
        read_odometry_csv(tmp_path / "nope.csv")
    with pytest.raises(InputFileError, match="expected an odometry file, got a directory"):
        read_odometry_csv(tmp_path)


def test_path_csv_columns_are_found_by_name(tmp_path: Path) -> None:
    from hallsnap.io import read_path_csv

    p = tmp_path / "gt.csv"
    p.write_text("x,y,theta,t,extra\n1,2,0,5,a\n3,,0,6,b\n")
    t, x, y, _ = read_path_csv(p)
    assert t.tolist() == [5.0, 6.0]
    assert x.tolist() == [1.0, 3.0]
    assert np.isnan(y[1])
