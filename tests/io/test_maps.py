from __future__ import annotations

import json
from pathlib import Path

import numpy as np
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
        (
            '{"type": "FeatureCollection", "features": []}',
            r"expected LineString or MultiLineString features \(hallways\), found none",
        ),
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


def test_a_line_end_on_no_point_is_a_dead_end_with_an_id_of_its_own(tmp_path: Path) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            feature("Point", [0.0, 0.0], id="A"),
            feature("LineString", [[0.0, 0.0], [3.0, 0.0]]),
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    hmap = read_map(p)
    assert hmap.ids == ("A", "n1")
    assert hmap.xy_m.tolist() == [[0.0, 0.0], [3.0, 0.0]]


def test_binary_and_missing_maps(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    p.write_bytes(b"\x00\x01\xff\xfe binary")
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
            feature("Polygon", [[[0, 0], [10, 0], [0, 5], [0, 0]]]),
            r"features\[2\].geometry: expected a Point .*, got 'Polygon'",
        ),
        (
            feature("MultiLineString", [[[0, 0], [5, 0]], [[5, 0], [10, 0]]], to="B"),
            r"features\[2\]: from/to name the ends of one line, not of a MultiLineString",
        ),
        (
            feature("LineString", [[0, 0], [0.004, 0], [0.0, 0.003]]),
            r"features\[2\]: a hallway shorter than 1 cm",
        ),
        (
            feature("LineString", [[0, 0], [5, "north"]]),
            r"features\[2\].geometry.coordinates\[1\]\[1\]: expected a number, got 'north'",
        ),
        (
            feature("LineString", [[0, 0], 5]),
            r"features\[2\].geometry.coordinates\[1\]: expected \[x, y\], got 5",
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


def test_two_points_marked_within_a_centimetre_are_refused(tmp_path: Path) -> None:
    doc = {
        "type": "FeatureCollection",
        "features": [
            feature("Point", [0.0, 0.0], id="A"),
            feature("Point", [0.005, 0.0], id="B"),
            feature("LineString", [[0, 0], [10, 0]]),
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(MapError, match=r"features\[1\]: point 'B' is within 1 cm of point 'A'"):
        read_map(p)


def qgis_floor() -> dict[str, object]:
    """A floor as a QGIS user draws it (10 m grid, metres, local frame):

    - the north corridor as one polyline with a vertex at each corner and digitising
      noise (a vertex 0.02 m off: the old reader refused it), turning down the east side;
    - two south corridors as one MultiLineString;
    - a west corridor running straight through the marked point W (a T drawn through);
    - a cross corridor from the north corridor's middle vertex (drawn 5 mm off it) to
      the south corridors' shared vertex;
    - a dead-end stub south from the middle of the second south corridor, its end 4 mm
      off the line and on no vertex of it (noded automatically).
    """
    return {
        "type": "FeatureCollection",
        "name": "qgis floor",
        "features": [
            feature("Point", [0.0, 10.0], id="W"),
            feature("Point", [0.0, 20.0], id="NW"),
            feature("LineString", [[0, 20], [10, 20.02], [20, 20], [20, 0]]),
            feature("MultiLineString", [[[0, 0], [10, 0]], [[10, 0], [20, 0]]]),
            feature("LineString", [[0, 0], [0, 20]]),
            feature("LineString", [[10, 20.015], [10, 0]]),
            feature("LineString", [[0, 10], [6, 10]]),
            feature("LineString", [[15, 0.004], [15, -5]]),
        ],
    }


def test_a_map_drawn_in_qgis_is_noded_into_hallways(tmp_path: Path) -> None:
    p = tmp_path / "floor.geojson"
    p.write_text(json.dumps(qgis_floor()))
    hmap = read_map(p)
    xy = {i: tuple(np.round(v, 2)) for i, v in zip(hmap.ids, hmap.xy_m.tolist(), strict=True)}
    assert xy["W"] == (0.0, 10.0)
    assert xy["NW"] == (0.0, 20.0)
    degree = np.bincount(hmap.hallways.ravel(), minlength=len(hmap))
    by_place = {xy[i]: int(d) for i, d in zip(hmap.ids, degree, strict=True)}
    # the junctions are noded: W (T through a point), the cross corridor's two ends
    assert by_place[(0.0, 10.0)] == 3
    assert by_place[(10.0, 20.02)] == 3  # the polyline's vertex, where the cross ends
    assert by_place[(10.0, 0.0)] == 3  # the MultiLineString's shared vertex
    assert by_place[(15.0, 0.0)] == 3  # the stub's end, on no vertex
    assert by_place[(20.0, 20.0)] == 2  # a corner of the polyline
    assert len(hmap.hallways) == 11
    assert hmap.name == "qgis floor"


def test_the_qgis_map_checks_clean_and_snaps(tmp_path: Path) -> None:
    from hallsnap import snap_odometry, start_at_node, walk_odometry
    from hallsnap.floorplan import check_map
    from hallsnap.pipeline import route_ids

    p = tmp_path / "floor.geojson"
    p.write_text(json.dumps(qgis_floor()))
    hmap = read_map(p)
    assert check_map(hmap) == []
    at = {tuple(np.round(v)): i for i, v in zip(hmap.ids, hmap.xy_m.tolist(), strict=True)}
    corners = [(0, 10), (0, 20), (10, 20), (10, 0), (15, 0), (20, 0), (20, 20), (10, 20)]
    walk = [at[k] for k in corners]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(3))
    run = snap_odometry(hmap, odo, start_at_node(hmap, "W", np.pi / 2))
    assert route_ids(run) == walk


def test_a_map_server_yaml_given_as_a_map_says_how_to_make_a_map(tmp_path: Path) -> None:
    p = tmp_path / "grid.yaml"
    p.write_text("image: grid.pgm\nresolution: 0.05\norigin:\n- 0.0\n- 0.0\n- 0.0\n")
    with pytest.raises(MapError, match="a ROS map_server occupancy grid, not a hallway map") as e:
        read_map(p)
    assert f"hallsnap map build --grid {p} --points points.geojson" in str(e.value)
    assert "--build-map" in str(e.value)


def test_an_image_given_as_a_map_says_how_to_make_a_map(tmp_path: Path) -> None:
    p = tmp_path / "plan.pgm"
    p.write_bytes(b"P5\n2 2\n255\n\x00\xff\xfe\x00")
    with pytest.raises(MapError, match="an image, not a hallway map; give its ROS map_server"):
        read_map(p)


def test_a_line_that_crosses_itself_is_noded_there(tmp_path: Path) -> None:
    # a loop drawn as one line: east, north, west, then south through its own first leg
    coords = [[0, 5], [10, 5], [10, 10], [5, 10], [5, 0]]
    p = tmp_path / "m.geojson"
    p.write_text(
        json.dumps({"type": "FeatureCollection", "features": [feature("LineString", coords)]})
    )
    hmap = read_map(p)
    at = {tuple(np.round(v, 6)): i for i, v in enumerate(hmap.xy_m.tolist())}
    degree = np.bincount(hmap.hallways.ravel(), minlength=len(hmap))
    assert degree[at[(5.0, 5.0)]] == 4  # the crossing is an intersection
    from hallsnap.floorplan import check_map

    assert not [line for line in check_map(hmap) if "cross" in line]
