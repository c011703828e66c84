from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import TOY_MAPS, toy_map
from hallsnap import InputFileError, MapError
from hallsnap.io import read_map, write_map_geojson, write_map_json


@pytest.mark.parametrize("name", sorted(TOY_MAPS))
@pytest.mark.parametrize("writer", [write_map_json, write_map_geojson])
def test_round_trip(tmp_path: Path, name: str, writer) -> None:  # type: ignore[no-untyped-def]
    hmap = toy_map(name)
    p = tmp_path / "m.json"
    writer(p, hmap)
    back = read_map(p)
    assert back.ids == hmap.ids
    assert back.xy_m.tolist() == hmap.xy_m.tolist()
    assert back.hallways.tolist() == hmap.hallways.tolist()
    assert back.name == name


def test_minimal_native_map_with_integer_ids(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    p.write_text(
        '{"intersections": [{"id": 1, "x": 0, "y": 0}, {"id": 2, "x": 4, "y": 0}],'
        ' "hallways": [[1, 2]]}'
    )
    hmap = read_map(p)
    assert hmap.ids == ("1", "2")
    assert hmap.name == "m"


def test_geojson_lines_match_points_by_coordinates(tmp_path: Path) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"id": "A"},
                "geometry": {"type": "Point", "coordinates": [0.0, 0.0]},
            },
            {
                "type": "Feature",
                "id": "B",
                "properties": {},
                "geometry": {"type": "Point", "coordinates": [10.0, 0.0]},
            },
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "LineString", "coordinates": [[0.004, 0.0], [9.995, 0.003]]},
            },
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    hmap = read_map(p)
    assert hmap.ids == ("A", "B")
    assert hmap.hallways.tolist() == [[0, 1]]


def native(**changes: object) -> str:
    doc: dict[str, object] = {
        "intersections": [{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 5, "y": 0}],
        "hallways": [["A", "B"]],
    }
    doc.update(changes)
    return json.dumps(doc)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", r"line 1: expected JSON"),
        (native(intersections=[]), "expected at least one intersection, got none"),
        (native(hallways=[]), "expected at least one hallway, got none"),
        (
            native(intersections=[{"id": "A", "x": 0, "y": 0}, {"id": "A", "x": 1, "y": 0}]),
            "duplicate id 'A'",
        ),
        (native(hallways=[["A", "Q"]]), "hallway 0: unknown intersection id 'Q'"),
        (native(hallways=[["A", "A"]]), "self-loop 'A'-'A'"),
        (
            native(intersections=[{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 0, "y": 0}]),
            "expected a length of at least",
        ),
        (
            native(intersections=[{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": "far", "y": 0}]),
            r"intersections\[1\].x: expected a number, got 'far'",
        ),
        (
            '{"intersections": [{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 1e999, "y": 0}], '
            '"hallways": [["A", "B"]]}',
            r"intersections\[1\].x: expected a finite number",
        ),
        (native(hallways=[["A"]]), r"hallways\[0\]: expected a pair of ids"),
        (native(intersections=[{"id": "A", "x": 0}]), r"intersections\[0\]: missing 'y'"),
        ('{"hallways": []}', "intersections: missing; expected a list"),
        (native(format="other/2"), "format: expected 'hallsnap.map/1'"),
        (native(units="ft"), "units: expected 'm', got 'ft'"),
        ("[1, 2]", "expected a JSON object, got list"),
        ('{"type": "FeatureCollection", "features": []}', "expected Point features"),
        (
            '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, '
            '"geometry": {"type": "Point", "coordinates": [0, 0]}}]}',
            "needs an 'id' property",
        ),
    ],
)
def test_bad_maps_name_the_file_and_field(tmp_path: Path, content: str, message: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(MapError, match=message) as info:
        read_map(p)
    assert str(info.value).startswith(str(p))


def test_geojson_line_ends_must_meet_points(tmp_path: Path) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"id": "A"},
                "geometry": {"type": "Point", "coordinates": [0.0, 0.0]},
            },
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "LineString", "coordinates": [[0.0, 0.0], [3.0, 0.0]]},
            },
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(MapError, match=r"features\[1\] end \(3, 0\): no intersection within 1 cm"):
        read_map(p)


def test_binary_and_missing_maps(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(InputFileError, match="expected a UTF-8 JSON map"):
        read_map(p)
    with pytest.raises(InputFileError, match="map file not found"):
        read_map(tmp_path / "none.json")
    with pytest.raises(InputFileError, match="got a directory"):
        read_map(tmp_path)


def feature(kind: str, coords: object, **props: object) -> dict[str, object]:
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": kind, "coordinates": coords},
    }


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            feature("LineString", [[0, 0], [5, 0.8], [10, 0]]),
            r"features\[2\]: a hallway must be straight; vertex 1 is 0.80 m off",
        ),
        (
            feature("MultiLineString", [[[0, 0], [10, 0]]]),
            r"features\[2\].geometry: expected a Point .*, got 'MultiLineString'",
        ),
        (
            {"type": "Feature", "properties": [1], "geometry": None},
            r"features\[2\].properties: expected an object, got list",
        ),
        (
            feature("LineString", [[0, 0], [10, 0]], **{"from": "A", "to": "Q"}),
            r"features\[2\].properties.to: unknown intersection id 'Q'",
        ),
    ],
)
def test_bad_geojson_hallways_name_the_feature(
    tmp_path: Path, extra: dict[str, object], message: str
) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            feature("Point", [0.0, 0.0], id="A"),
            feature("Point", [10.0, 0.0], id="B"),
            extra,
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(MapError, match=message):
        read_map(p)


def test_a_collinear_polyline_is_one_straight_hallway(tmp_path: Path) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            feature("Point", [0.0, 0.0], id="A"),
            feature("Point", [10.0, 0.0], id="B"),
            feature("LineString", [[0, 0], [4, 0.002], [10, 0]]),
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    assert read_map(p).hallways.tolist() == [[0, 1]]
