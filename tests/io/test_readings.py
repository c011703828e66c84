from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import InputFileError, OdometryError, SnappedPath
from hallsnap.io.readings import (
    column_values,
    read_readings_csv,
    write_readings_csv,
    write_readings_geojson,
)
from hallsnap.locate import locate_readings


@pytest.fixture
def corridor_path() -> SnappedPath:
    t = np.arange(21.0)
    x = np.arange(21.0)
    return SnappedPath(
        t, x, np.zeros(21), np.zeros(21), np.array([[0.0, 0], [20, 0]]), np.array([0.0, 20.0])
    )


def test_columns_and_their_types_survive(tmp_path: Path, corridor_path: SnappedPath) -> None:
    src = tmp_path / "r.csv"
    src.write_text(
        'time,count,temp,note,x\n1.5,3,20.25,"a, quoted",7\n2.5,-4,1e1,plain,\n30,5,nan,late,8\n'
    )
    readings = read_readings_csv(src, time_column="time")
    hmap = toy_map("corridor")
    located = locate_readings(hmap, corridor_path, readings.t)
    write_readings_csv(tmp_path / "out.csv", readings, located)
    write_readings_geojson(tmp_path / "out.geojson", readings, located)
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0] == (
        "time,count,temp,note,x,x_located,y,hallway_from,hallway_to,offset_m,status"
    )
    assert lines[1] == '1.5,3,20.25,"a, quoted",7,1.5000,0.0000,A,B,1.5000,ok'
    assert lines[3] == "30,5,nan,late,8,,,,,,after_path"
    geo = json.loads((tmp_path / "out.geojson").read_text())
    assert [f["geometry"]["coordinates"] for f in geo["features"]] == [[1.5, 0.0], [2.5, 0.0]]
    props = geo["features"][0]["properties"]
    assert props == {
        "time": 1.5,
        "count": 3,
        "temp": 20.25,
        "note": "a, quoted",
        "x": 7,
        "hallway_from": "A",
        "hallway_to": "B",
        "offset_m": 1.5,
    }
    assert geo["features"][1]["properties"]["x"] is None
    assert geo["features"][1]["properties"]["temp"] == 10.0


def test_value_columns_are_numbers(tmp_path: Path) -> None:
    src = tmp_path / "r.csv"
    src.write_text("t,v,name\n0,1.5,a\n1,,b\n")
    readings = read_readings_csv(src)
    np.testing.assert_array_equal(column_values(readings, "v"), [1.5, np.nan])
    with pytest.raises(OdometryError, match="value column 'name': expected numbers"):
        column_values(readings, "name")
    with pytest.raises(OdometryError, match="value column 'w': not in the readings"):
        column_values(readings, "w")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "empty file; expected a header line with a time column"),
        ("t,v\n", "header only; expected readings after line 1"),
        ("time,v\n1,2\n", "line 1: no time column 't'; found time, v"),
        ("t,v\n1,2\n2\n", "line 3: expected 2 fields, got 1"),
        ("t,v\n1,2\n\nsoon,3\n", "line 4: column t: expected a finite time, got 'soon'"),
        ("t,v\n1,2\ninf,3\n", "line 3: column t: expected a finite time, got 'inf'"),
    ],
)
def test_bad_reading_files_name_the_line(tmp_path: Path, content: str, message: str) -> None:
    src = tmp_path / "r.csv"
    src.write_text(content)
    with pytest.raises(OdometryError, match=message) as info:
        read_readings_csv(src)
    assert str(info.value).startswith(str(src))


def test_binary_and_missing_reading_files(tmp_path: Path) -> None:
    src = tmp_path / "r.csv"
    src.write_bytes(b"t,v\n\x00\x01\x02")
    with pytest.raises(InputFileError, match="got binary data"):
        read_readings_csv(src)
    src.write_bytes(b"t,v\n1,\xff\xfe\n")
    with pytest.raises(InputFileError, match="line 2: expected UTF-8"):
        read_readings_csv(src)
    with pytest.raises(InputFileError, match="readings file not found"):
        read_readings_csv(tmp_path / "none.csv")


def test_form_feeds_are_text_and_unterminated_quotes_are_refused(tmp_path: Path) -> None:
    src = tmp_path / "r.csv"
    src.write_text("t,note\n0.5,a\x0cb\n1.0,c\n")
    assert read_readings_csv(src).rows[0] == ["0.5", "a\x0cb"]
    src.write_text('t,note\n0.5,"open\n')
    with pytest.raises(OdometryError, match="expected CSV"):
        read_readings_csv(src)


def test_the_csv_columns_are_the_located_columns_of_python(
    tmp_path: Path, corridor_path: SnappedPath
) -> None:
    src = tmp_path / "r.csv"
    src.write_text("t\n1.5\n2.5\n30\n")
    readings = read_readings_csv(src)
    hmap = toy_map("corridor")
    located = locate_readings(hmap, corridor_path, readings.t)
    write_readings_csv(tmp_path / "out.csv", readings, located)
    with (tmp_path / "out.csv").open() as f:
        rows = list(csv.DictReader(f))
    columns = located.columns()
    assert list(rows[0])[1:] == list(columns)
    for name, values in columns.items():
        text = [r[name] for r in rows]
        if values.dtype.kind == "f":
            np.testing.assert_allclose([float(v or "nan") for v in text], values, atol=1e-4)
        else:
            assert text == values.tolist()
