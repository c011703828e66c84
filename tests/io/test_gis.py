"""The GIS outputs as GDAL reads them (pyogrio): the CRS written, one geometry type per layer.

Every check opens the files with GDAL itself, as QGIS would, rather than parsing the
JSON: a CRS GDAL does not read, or a layer it reads as geometry type "Unknown", fails.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import legs_odometry
from hallsnap import HallsnapError, HallwayMap, MapError
from hallsnap.cli import main
from hallsnap.io import read_odometry_csv, read_path, read_path_csv, write_odometry_csv
from hallsnap.io.gis import LOCAL_CRS_WKT, Placement, PlacementKind, geojson_layers
from hallsnap.io.maps import read_map, read_map_placement, write_map_json

pyogrio = pytest.importorskip("pyogrio")
pyproj = pytest.importorskip("pyproj")
import shapely  # noqa: E402  (after the skips: a core dependency, but imported with them)

Q = np.pi / 2
CORRIDOR = HallwayMap.from_records(
    [("A", 0, 0), ("C", 20, 0), ("B", 30, 0), ("N", 20, 12)],
    [("A", "C"), ("C", "B"), ("C", "N")],
    name="corridor",
)
GEOMETRY_TYPES = {"Point", "LineString"}


@pytest.fixture
def room_run(tmp_path: Path) -> tuple[Path, Path, Path]:
    """A corridor walk with a room visit (an excursion), and readings along it."""
    write_map_json(tmp_path / "map.json", CORRIDOR)
    legs = [(0.0, 8.0), (-Q, 5.0), (Q, 3.0), (np.pi, 3.0), (-Q, 5.0), (-Q, 12.0), (Q, 12.0)]
    write_odometry_csv(tmp_path / "odo.csv", legs_odometry(*legs))
    readings = tmp_path / "readings.csv"
    readings.write_text("t,temp\n4,20\n15,21.5\n40,19\n")
    return tmp_path / "map.json", tmp_path / "odo.csv", readings


def snap(files: tuple[Path, Path, Path], out: Path, *options: str) -> None:
    map_file, odometry, readings = files
    argv = ["snap", str(map_file), str(odometry), "--start", "A", "--heading", "0"]
    argv += ["--excursions", "--readings", str(readings), "--no-plot", "--out", str(out)]
    assert main([*argv, *options]) == 0


def gdal_layers(folder: Path) -> dict[str, dict[str, object]]:
    """GDAL's view of every GeoJSON file in ``folder``: CRS, geometry type, features."""
    return {p.name: pyogrio.read_info(p) for p in sorted(folder.glob("*.geojson"))}


def test_local_outputs_open_in_gdal_as_metres_in_a_local_crs(
    room_run: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    snap(room_run, out)
    layers = gdal_layers(out)
    assert sorted(layers) == [
        "excursions.geojson",
        "intersections.geojson",
        "path.geojson",
        "readings.geojson",
    ]
    local = pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
    for name, info in layers.items():
        crs = pyproj.CRS.from_user_input(info["crs"])
        assert not crs.is_geographic, name  # not read as degrees
        assert crs.equals(local), (name, info["crs"])
        assert {a.unit_name for a in crs.axis_info} == {"metre"}
        assert info["geometry_type"] in GEOMETRY_TYPES, (name, info["geometry_type"])
    assert layers["path.geojson"]["geometry_type"] == "LineString"
    assert layers["intersections.geojson"]["geometry_type"] == "Point"
    assert layers["excursions.geojson"]["features"] == 1
    # the coordinates are the map frame's: the path ends at N (20, 12), with its times
    meta, _, geometry, fields = pyogrio.raw.read(out / "path.geojson")
    line = shapely.from_wkb(geometry[0])
    assert shapely.get_coordinates(line)[-1] == pytest.approx([20.0, 12.0], abs=1e-3)
    times = fields[list(meta["fields"]).index("times")][0]
    assert len(times) == shapely.get_num_coordinates(line)


def test_no_line_repeats_a_vertex(room_run: tuple[Path, Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    snap(room_run, out)
    for name in ("path.geojson", "excursions.geojson"):
        for f in json.loads((out / name).read_text())["features"]:
            xy = np.asarray(f["geometry"]["coordinates"])
            assert np.all(np.any(xy[1:] != xy[:-1], axis=1)), name
            if "times" in f["properties"]:
                assert len(f["properties"]["times"]) == len(xy)


def test_a_projected_placement_is_the_crs_gdal_reports_and_reads_back(
    room_run: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    local, placed = tmp_path / "local", tmp_path / "placed"
    snap(room_run, local)
    options = ["--geo-crs", "EPSG:25832", "--geo-offset", "500000,5700000"]
    snap(room_run, placed, *options, "--geo-rotation", "30", "--save-as", "gpkg")
    for name, info in gdal_layers(placed).items():
        assert pyproj.CRS.from_user_input(info["crs"]).to_epsg() == 25832, name
    ours = json.loads((local / "path.geojson").read_text())["features"][0]
    theirs = json.loads((placed / "path.geojson").read_text())["features"][0]
    a, b = (
        np.asarray(ours["geometry"]["coordinates"]),
        np.asarray(theirs["geometry"]["coordinates"]),
    )
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    expected = np.column_stack([c * a[:, 0] - s * a[:, 1], s * a[:, 0] + c * a[:, 1]])
    np.testing.assert_allclose(b - [500000, 5700000], expected, atol=2e-4)
    # hallsnap reads its placed files back in the map frame: locate agrees with snap
    back = read_path(placed / "path.csv")
    np.testing.assert_allclose(back.vertices_xy_m, a, atol=2e-4)
    assert back.off_map.any()  # the excursion's span, from excursions.geojson
    again = tmp_path / "again"
    readings = room_run[2]
    assert main(["locate", str(placed / "path.csv"), str(readings), "--out", str(again)]) == 0
    assert (again / "readings.csv").read_text() == (placed / "readings.csv").read_text()
    summary = json.loads((placed / "summary.json").read_text())
    assert summary["placement"]["crs"] == "EPSG:25832"
    assert (
        json.loads((again / "readings.geojson").read_text())["crs"]
        == json.loads((placed / "readings.geojson").read_text())["crs"]
    )


def test_a_geographic_placement_is_longitude_and_latitude_at_true_distances(
    room_run: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    snap(room_run, out, "--geo-origin=-33.8568,151.2153", "--geo-rotation", "-20")
    for name, info in gdal_layers(out).items():
        assert pyproj.CRS.from_user_input(info["crs"]).to_epsg() == 4326, name
    doc = json.loads((out / "intersections.geojson").read_text())
    assert "crs" not in doc  # RFC 7946: longitude and latitude, no crs member
    at = {f["properties"]["id"]: f["geometry"]["coordinates"] for f in doc["features"]}
    assert at["A"] == pytest.approx([151.2153, -33.8568], abs=1e-9)
    geod = pyproj.Geod(ellps="WGS84")
    azimuth, _, metres = geod.inv(*at["A"], *at["C"])
    assert metres == pytest.approx(20.0, abs=1e-3)  # A-C is 20 m on the map
    assert azimuth == pytest.approx(90 + 20, abs=1e-3)  # +x turned 20 deg clockwise
    _, _, metres = geod.inv(*at["C"], *at["N"])
    assert metres == pytest.approx(12.0, abs=1e-3)
    back = read_path(out / "path.csv")
    assert back.vertices_xy_m[-1] == pytest.approx([20.0, 12.0], abs=1e-3)
    _, x, y, _ = read_path_csv(out / "path.csv")  # path.csv stays in the map frame
    assert (x[-1], y[-1]) == pytest.approx((20.0, 12.0), abs=1e-3)


def test_a_geopackage_has_a_layer_per_kind_each_of_one_geometry_type(
    room_run: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    snap(room_run, out, "--save-as", "gpkg")
    layers = dict(pyogrio.list_layers(out / "path.gpkg").tolist())
    assert layers == {
        "path": "LineString",
        "intersections": "Point",
        "excursions": "LineString",
        "map_intersections": "Point",
        "map_hallways": "LineString",
        "readings": "Point",
        "samples": "Point",
    }
    local = pyproj.CRS.from_wkt(LOCAL_CRS_WKT)
    for name in layers:
        info = pyogrio.read_info(out / "path.gpkg", layer=name)
        assert pyproj.CRS.from_user_input(info["crs"]).equals(local), name
    samples = pyogrio.read_info(out / "path.gpkg", layer="samples")
    assert samples["features"] == len(read_odometry_csv(room_run[1]))
    assert {"t", "theta", "off_map"} <= set(samples["fields"])
    _, _, _, fields = pyogrio.raw.read(out / "path.gpkg", layer="path")
    names = list(pyogrio.read_info(out / "path.gpkg", layer="path")["fields"])
    times = json.loads(fields[names.index("times")][0])
    assert (
        times
        == json.loads((out / "path.geojson").read_text())["features"][0]["properties"]["times"]
    )


def qgis_layers(tmp_path: Path, crs: str) -> Path:
    """A GeoPackage map as QGIS writes one (through GDAL): a line layer and a point layer."""
    gpkg = tmp_path / "floor.gpkg"
    origin = np.array([500000.0, 5700000.0])
    x0, y0 = origin
    lines = [
        [[0, 20], [10, 20.02], [20, 20], [20, 0]],  # a polyline with corners and a kink
        [[0, 0], [0, 20]],  # through the point W
        [[10, 20.015], [10, 0]],  # the cross corridor, its end 5 mm off the vertex
    ]
    geoms = [shapely.linestrings(np.asarray(c, float) + origin) for c in lines]
    geoms.append(
        shapely.multilinestrings([[[x0, y0], [x0 + 10, y0]], [[x0 + 10, y0], [x0 + 20, y0]]])
    )
    pyogrio.raw.write(
        gpkg,
        shapely.to_wkb(np.array(geoms, dtype=object)),
        field_data=[np.array(["north", "west", "cross", "south"], dtype=object)],
        fields=["name"],
        layer="hallways",
        driver="GPKG",
        geometry_type="Unknown",  # LineStrings and a MultiLineString in one layer
        crs=crs,
    )
    points = shapely.points(np.array([[0.0, 10.0], [0.0, 20.0]]) + origin)
    pyogrio.raw.write(
        gpkg,
        shapely.to_wkb(points),
        field_data=[np.array(["W", "NW"], dtype=object)],
        fields=["id"],
        layer="points",
        driver="GPKG",
        geometry_type="Point",
        crs=crs,
    )
    return gpkg


def test_a_qgis_geopackage_map_builds_checks_clean_snaps_and_keeps_its_crs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hallsnap import walk_odometry

    gpkg = qgis_layers(tmp_path, "EPSG:25832")
    hmap = read_map(gpkg)
    assert read_map_placement(gpkg).kind is PlacementKind.PROJECTED
    assert main(["map", "check", str(gpkg)]) == 0
    at = {
        tuple(np.round(v - [500000, 5700000])): i for i, v in zip(hmap.ids, hmap.xy_m, strict=True)
    }
    corners = [(0, 10), (0, 20), (10, 20), (10, 0), (20, 0), (20, 20), (10, 20)]
    odo = tmp_path / "odo.csv"
    write_odometry_csv(
        odo, walk_odometry(hmap, [at[k] for k in corners], rng=np.random.default_rng(3))
    )
    out = tmp_path / "out"
    argv = ["snap", str(gpkg), str(odo), "--start", "W", "--heading", "90", "--no-plot"]
    assert main([*argv, "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["intersections"] == [
        at[k] for k in corners
    ]
    for name, info in gdal_layers(out).items():
        assert pyproj.CRS.from_user_input(info["crs"]).to_epsg() == 25832, name
    # the map is in a CRS: placing it again is refused
    assert main([*argv, "--out", str(tmp_path / "o2"), "--geo-crs", "EPSG:25833"]) == 2
    assert "the map is in EPSG:25832 already" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("crs", "message"),
    [
        ("EPSG:4326", "coordinates in longitude and latitude"),
        ("urn:ogc:def:crs:OGC:1.3:CRS84", "coordinates in longitude and latitude"),
        ("EPSG:2263", "expected metres, got US survey foot"),
    ],
)
def test_a_map_not_in_metres_is_refused(tmp_path: Path, crs: str, message: str) -> None:
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": crs}},
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 0]]},
            }
        ],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(MapError, match=message):
        read_map(p)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--geo-crs", "EPSG:4326"], "expected a projected CRS in metres, got a geographic CRS"),
        (["--geo-crs", "EPSG:2263"], "expected a projected CRS in metres, got in US survey foot"),
        (["--geo-crs", "EPSG:999999"], "not a coordinate reference system GDAL knows"),
        (["--geo-offset", "1,2"], "--geo-offset: it needs --geo-crs CRS"),
        (
            ["--geo-rotation", "5"],
            "--geo-rotation: it needs --geo-origin LAT,LON or --geo-crs CRS",
        ),
        (["--geo-origin", "50,8", "--geo-crs", "EPSG:25832"], "give one"),
        (["--geo-origin", "95,8"], "expected a latitude in \\(-90, 90\\)"),
    ],
)
def test_bad_placements_are_one_line_and_exit_2(
    room_run: tuple[Path, Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    options: list[str],
    message: str,
) -> None:
    map_file, odometry, _ = room_run
    argv = ["snap", str(map_file), str(odometry), "--start", "A", "--out", str(tmp_path / "o")]
    assert main([*argv, *options]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert err.count("\n") == 1
    assert re.search(message, err)
    assert not (tmp_path / "o").exists()


def test_placements_round_trip_and_undo_themselves() -> None:
    x, y = np.array([0.0, 10.0, -3.5]), np.array([0.0, 2.0, 40.0])
    for place in (
        Placement.local(),
        Placement.projected("EPSG:32633", 400000, 6000000, rotation_deg=12.5),
        Placement.geographic(61.5, 23.8, rotation_deg=-100),
    ):
        again = Placement.from_dict(place.as_dict(), "test")
        assert again == place
        bx, by = place.to_map(*place.to_world(x, y))
        np.testing.assert_allclose([bx, by], [x, y], atol=1e-6)
    with pytest.raises(HallsnapError, match="placement: expected kind"):
        Placement.from_dict({"kind": "local"}, "summary.json")


def test_a_layer_of_mixed_geometry_types_is_split() -> None:
    collection = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"kind": "mark"},
                "geometry": {"type": "Point", "coordinates": [0, 0]},
            },
            {
                "type": "Feature",
                "properties": {"kind": "mark"},
                "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 0], [1, 0]]},
            },
        ],
    }
    layers = geojson_layers(collection, Placement.local())
    assert sorted(layers) == ["marks_linestring", "marks_point"]
    assert layers["marks_linestring"]["features"][0]["geometry"]["coordinates"] == [[0, 0], [1, 0]]


def test_a_qgis_geopackage_with_its_layer_styles_table_reads_as_a_map(tmp_path: Path) -> None:
    gpkg = qgis_layers(tmp_path, "EPSG:25832")
    styles = np.array(["<qgis/>"], dtype=object)  # QGIS saves layer styles in the file
    pyogrio.raw.write(
        gpkg, None, field_data=[styles], fields=["styleQML"], layer="layer_styles", driver="GPKG"
    )
    (tmp_path / "plain").mkdir()
    assert read_map(gpkg).ids == read_map(qgis_layers(tmp_path / "plain", "EPSG:25832")).ids
    assert read_map_placement(gpkg).kind is PlacementKind.PROJECTED


def test_an_sqlite_file_without_geometries_is_not_a_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import sqlite3

    db = tmp_path / "bag.db3"  # a ROS 2 bag given as the map, say
    with sqlite3.connect(db) as connection:
        connection.execute("create table messages (id integer, data blob)")
    assert main(["map", "check", str(db)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"error: {db}: expected a GeoPackage of hallway lines, got no layer with "
        "geometries (tables: messages)\n"
    )


def test_a_geopackage_feature_without_a_geometry_is_named(tmp_path: Path) -> None:
    gpkg = tmp_path / "floor.gpkg"
    lines = np.array([shapely.linestrings([[0.0, 0.0], [10.0, 0.0]]), None], dtype=object)
    pyogrio.raw.write(
        gpkg,
        shapely.to_wkb(lines),
        field_data=[],
        fields=[],
        layer="hallways",
        driver="GPKG",
        geometry_type="LineString",
        crs="EPSG:25832",
    )
    with pytest.raises(MapError, match=r"floor.gpkg layer hallways feature 1: no geometry"):
        read_map(gpkg)


def test_geopackage_line_ends_left_blank_name_no_point(tmp_path: Path) -> None:
    gpkg = tmp_path / "floor.gpkg"
    lines = [
        shapely.linestrings([[0.0, 0.0], [10.0, 0.0]]),
        shapely.linestrings([[10.0, 0.0], [10.0, 8.0]]),
    ]
    blank = np.array([False, True])  # integer ids, the second line's left blank
    pyogrio.raw.write(
        gpkg,
        shapely.to_wkb(np.array(lines, dtype=object)),
        field_data=[np.array([7, 0]), np.array([8, 0])],
        fields=["from", "to"],
        field_mask=[blank, blank],
        layer="hallways",
        driver="GPKG",
        geometry_type="LineString",
        crs="EPSG:25832",
    )
    pyogrio.raw.write(
        gpkg,
        shapely.to_wkb(shapely.points(np.array([[0.0, 0.0], [10.0, 0.0]]))),
        field_data=[np.array([7, 8])],
        fields=["id"],
        layer="points",
        driver="GPKG",
        geometry_type="Point",
        crs="EPSG:25832",
    )
    hmap = read_map(gpkg)
    assert [(hmap.ids[a], hmap.ids[b]) for a, b in hmap.hallways.tolist()] == [
        ("7", "8"),
        ("8", "n1"),
    ]


def test_a_map_in_degrees_is_refused_in_one_plain_line(tmp_path: Path) -> None:
    line = {"type": "LineString", "coordinates": [[8.0, 50.0], [8.001, 50.0]]}
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}},
        "features": [{"type": "Feature", "properties": {}, "geometry": line}],
    }
    p = tmp_path / "m.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(MapError) as refused:
        read_map(p)
    assert str(refused.value).startswith(f"{p}: crs: coordinates in longitude and latitude")
