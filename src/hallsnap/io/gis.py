"""Where the map frame lies in the world, and GeoJSON that GIS tools read with it.

hallsnap works in the *map frame*: metres, on a plane, wherever the map put its origin.
GDAL and QGIS read a GeoJSON file without a ``crs`` member as longitude and latitude
(RFC 7946), so local metres written plainly land in the Gulf of Guinea.  A
:class:`Placement` says what the map frame is:

- ``local`` (the default): a local engineering CRS, metres on a plane with x east and y
  north (:data:`LOCAL_CRS_WKT`); coordinates are written as they are, with a ``crs``
  member GDAL reads.  Nothing extra is needed.
- ``projected``: the map frame placed in a projected CRS in metres (an EPSG code: a UTM
  zone, a national grid): a point ``(x, y)`` of the map is at ``offset + R(rotation) (x, y)``
  in it.  The projection's own scale error (at most 0.04 % in a UTM zone: 4 cm per
  100 m) is not corrected.  A map drawn in such a CRS is in it already (offset 0).
- ``geographic``: the map's origin at a latitude and longitude (WGS 84), its +x axis
  ``rotation`` degrees counter-clockwise from east; written as longitude and latitude
  (RFC 7946 GeoJSON, EPSG:4326), through a transverse Mercator projection centred on the
  origin (exact to well below a millimetre across a building).

``projected`` and ``geographic`` need pyproj (the ``gis`` extra).

:func:`geojson_layers` splits hallsnap's GeoJSON outputs into layers of one kind and one
geometry type each (``path``, ``intersections``, ``excursions``, ...), with the
coordinates placed and no vertex repeated, as GDAL wants them; every layer also carries a
``placement`` member, so that hallsnap reads its own files back in the map frame.

Examples
--------
>>> import numpy as np
>>> place = Placement.projected("EPSG:25832", 500000.0, 5700000.0, rotation_deg=90.0)
>>> [v.round(3).tolist() for v in place.to_world(np.array([10.0]), np.array([0.0]))]
[[500000.0], [5700010.0]]
>>> Placement.local().geojson_crs()["properties"]["name"][:6]
'ENGCRS'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import HallsnapError, MapError, MissingExtraError

__all__ = [
    "LOCAL_CRS_WKT",
    "Placement",
    "PlacementKind",
    "check_map_crs",
    "geojson_layers",
    "layer_name",
]

FloatArray = NDArray[np.float64]

LOCAL_CRS_WKT = (
    'ENGCRS["hallsnap map frame",EDATUM["hallsnap map frame"],CS[Cartesian,2],'
    'AXIS["x",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["y",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)
"""The map frame as a CRS: a local engineering CRS in metres (WKT2)."""

GEOGRAPHIC_CRS = "EPSG:4326"
MISSING = "placing the map in the world needs pyproj: pip install 'hallsnap[gis]'"
METRE_DECIMALS = 4  # 0.1 mm
DEGREE_DECIMALS = 9  # 1e-9 degree: 0.1 mm
LAYERS = {"path": "path", "intersection": "intersections", "turnaround": "intersections"}
"""The layer a feature ``kind`` goes to; any other kind ``k`` goes to ``k + "s"``."""
GEODETIC = ("EPSG:4326", "OGC:CRS84", "OGC:1.3:CRS84", "EPSG::4326", "CRS84")


class PlacementKind(str, Enum):
    """How the map frame is placed (see the module docstring)."""

    LOCAL = "local"
    PROJECTED = "projected"
    GEOGRAPHIC = "geographic"


@dataclass(frozen=True, slots=True)
class Placement:
    """The map frame's place in the world.  Build one with the class methods.

    Attributes
    ----------
    kind : PlacementKind
    crs : str
        ``projected``: the CRS, ``"EPSG:<code>"`` or WKT; otherwise empty.
    origin : tuple of float
        ``projected``: where the map's origin is in that CRS (m); ``geographic``: its
        latitude and longitude (degrees); ``local``: (0, 0).
    rotation_deg : float
        The map's +x axis, degrees counter-clockwise from east (from the CRS's +x axis).
    """

    kind: PlacementKind = PlacementKind.LOCAL
    crs: str = ""
    origin: tuple[float, float] = (0.0, 0.0)
    rotation_deg: float = 0.0

    @classmethod
    def local(cls) -> Placement:
        """The map frame as it is, in a local engineering CRS."""
        return cls()

    @classmethod
    def projected(
        cls, crs: str, x_m: float = 0.0, y_m: float = 0.0, *, rotation_deg: float = 0.0
    ) -> Placement:
        """The map frame placed in a projected CRS in metres (needs pyproj).

        Raises
        ------
        HallsnapError
            An unknown CRS, a geographic one, or one whose units are not metres.
        """
        _check_finite(x_m, y_m, rotation_deg)
        return cls(PlacementKind.PROJECTED, _projected_crs(crs), (x_m, y_m), rotation_deg)

    @classmethod
    def geographic(cls, lat_deg: float, lon_deg: float, *, rotation_deg: float = 0.0) -> Placement:
        """The map's origin at a WGS 84 latitude and longitude (needs pyproj to write)."""
        _check_finite(lat_deg, lon_deg, rotation_deg)
        if not (-90 < lat_deg < 90 and -180 <= lon_deg <= 180):
            raise HallsnapError(
                f"map origin: expected a latitude in (-90, 90) and a longitude in "
                f"[-180, 180] degrees, got {lat_deg:g}, {lon_deg:g}"
            )
        return cls(PlacementKind.GEOGRAPHIC, "", (lat_deg, lon_deg), rotation_deg)

    @property
    def gdal_crs(self) -> str:
        """The CRS of the placed coordinates, as GDAL takes it (WKT or ``EPSG:<code>``)."""
        if self.kind is PlacementKind.LOCAL:
            return LOCAL_CRS_WKT
        return self.crs if self.kind is PlacementKind.PROJECTED else GEOGRAPHIC_CRS

    @property
    def decimals(self) -> int:
        """Decimals that keep 0.1 mm: 4 for metres, 9 for degrees."""
        return DEGREE_DECIMALS if self.kind is PlacementKind.GEOGRAPHIC else METRE_DECIMALS

    def geojson_crs(self) -> dict[str, Any] | None:
        """The GeoJSON ``crs`` member GDAL reads; ``None`` for longitude and latitude."""
        if self.kind is PlacementKind.GEOGRAPHIC:
            return None
        name = self.gdal_crs
        if name.upper().startswith("EPSG:"):
            name = f"urn:ogc:def:crs:EPSG::{name.split(':', 1)[1]}"
        return {"type": "name", "properties": {"name": name}}

    def to_world(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Map-frame points ``(x, y)`` (m) in the placed CRS."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if self.kind is PlacementKind.LOCAL:
            return x, y
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        east, north = c * x - s * y, s * x + c * y
        if self.kind is PlacementKind.PROJECTED:
            return self.origin[0] + east, self.origin[1] + north
        lon, lat = self._transformer().transform(east, north)
        return np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)

    def to_map(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Points of the placed CRS back in the map frame (m): :meth:`to_world` undone."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if self.kind is PlacementKind.LOCAL:
            return x, y
        if self.kind is PlacementKind.PROJECTED:
            east, north = x - self.origin[0], y - self.origin[1]
        else:
            east, north = self._transformer().transform(x, y, direction="INVERSE")
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        return c * east + s * north, -s * east + c * north

    def as_dict(self) -> dict[str, Any]:
        """For ``summary.json`` and the files' ``placement`` member (see :meth:`from_dict`)."""
        return {
            "kind": self.kind.value,
            "crs": self.gdal_crs,
            "origin": list(self.origin),
            "rotation_deg": self.rotation_deg,
        }

    @classmethod
    def from_dict(cls, doc: Any, where: str) -> Placement:
        """A placement read back from :meth:`as_dict`; ``where`` names it in errors."""
        try:
            kind = PlacementKind(doc["kind"])
            origin = (float(doc["origin"][0]), float(doc["origin"][1]))
            rotation = float(doc["rotation_deg"])
            crs = str(doc["crs"]) if kind is PlacementKind.PROJECTED else ""
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise HallsnapError(
                f"{where}: placement: expected kind, crs, origin, rotation_deg, got {doc!r}"
            ) from err
        return cls(kind, crs, origin, rotation)

    def _transformer(self) -> Any:
        pyproj = _pyproj()
        lat, lon = self.origin
        local = f"+proj=tmerc +lat_0={lat!r} +lon_0={lon!r} +k=1 +x_0=0 +y_0=0 +ellps=WGS84"
        return pyproj.Transformer.from_crs(local, GEOGRAPHIC_CRS, always_xy=True)


def _check_finite(*values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        raise HallsnapError(f"map placement: expected finite numbers, got {values}")


def _pyproj() -> Any:
    try:
        import pyproj
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    return pyproj


def _projected_crs(text: str) -> str:
    """``text`` as ``EPSG:<code>`` (or WKT), checked to be a projected CRS in metres."""
    pyproj = _pyproj()
    try:
        crs = pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as err:
        raise HallsnapError(f"CRS {text!r}: not a coordinate reference system GDAL knows") from err
    units = {a.unit_name for a in crs.axis_info}
    if not crs.is_projected or units != {"metre"}:
        what = "a geographic CRS (degrees)" if crs.is_geographic else f"in {', '.join(units)}"
        raise HallsnapError(
            f"CRS {text!r} ({crs.name}): expected a projected CRS in metres, got {what}"
        )
    code = crs.to_epsg()
    return f"EPSG:{code}" if code is not None else str(crs.to_wkt())


def check_map_crs(name: str, where: str) -> Placement:
    """The placement a map file's CRS declares; its coordinates must be metres.

    ``name`` is a GeoJSON ``crs`` name or a GeoPackage layer's CRS: hallsnap's own
    :data:`LOCAL_CRS_WKT` (or any engineering CRS in metres) is the local frame; a
    projected CRS in metres places the map in it (offset 0); degrees are refused.

    Raises
    ------
    MapError
        A geographic CRS (longitude and latitude), or units other than metres.
    MissingExtraError
        A CRS other than the plain geodetic ones, without pyproj to check its units.
    """
    short = name.strip().replace("urn:ogc:def:crs:", "").upper()
    if short in GEODETIC or name.strip().endswith("CRS84"):
        raise MapError(f"{where}: {DEGREES}")
    if name.strip() == LOCAL_CRS_WKT:
        return Placement.local()
    try:
        pyproj = _pyproj()
    except MissingExtraError as err:
        raise MissingExtraError(
            f"{where}: the map declares the CRS {name[:60]!r}; checking that it is in "
            "metres needs pyproj: pip install 'hallsnap[gis]'"
        ) from err
    try:
        crs = pyproj.CRS.from_user_input(name)
    except pyproj.exceptions.CRSError as err:
        raise MapError(f"{where}: CRS {name[:60]!r}: not a CRS GDAL knows") from err
    if crs.is_geographic:
        raise MapError(f"{where}: {DEGREES}")
    units = {a.unit_name for a in crs.axis_info}
    if units != {"metre"}:
        raise MapError(f"{where}: CRS {crs.name}: expected metres, got {', '.join(units)}")
    if crs.is_projected:
        return Placement.projected(name)
    return Placement.local()


DEGREES = (
    "coordinates in longitude and latitude (a geographic CRS); hallsnap needs metres: "
    "save the layer in a projected CRS (a UTM zone, say) or a local one"
)


def layer_name(feature: dict[str, Any]) -> str:
    """The layer a feature of hallsnap's GeoJSON goes to, by its ``kind`` property."""
    kind = str((feature.get("properties") or {}).get("kind", "feature"))
    return LAYERS.get(kind, f"{kind}s")


def geojson_layers(collection: dict[str, Any], placement: Placement) -> dict[str, dict[str, Any]]:
    """Split a FeatureCollection into layers of one kind and one geometry type each.

    Every feature's coordinates are placed (:meth:`Placement.to_world`) and rounded to
    0.1 mm, and a vertex equal to the one before it is dropped, with its entry in every
    per-vertex list property (a list as long as the coordinates: ``times``).  A layer
    whose kind comes in several geometry types is split into ``<layer>_<type>``.

    Returns
    -------
    dict
        Layer name -> a FeatureCollection with ``name``, the ``crs`` member (none for
        longitude and latitude) and ``placement`` (:meth:`Placement.as_dict`).
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for f in collection["features"]:
        placed = _placed(f, placement)
        groups.setdefault((layer_name(f), placed["geometry"]["type"]), []).append(placed)
    names = [layer for layer, _ in groups]
    layers = {}
    for (layer, kind), features in groups.items():
        name = layer if names.count(layer) == 1 else f"{layer}_{kind.lower()}"
        doc: dict[str, Any] = {"type": "FeatureCollection", "name": name}
        crs = placement.geojson_crs()
        if crs is not None:
            doc["crs"] = crs
        doc["placement"] = placement.as_dict()
        doc["features"] = features
        layers[name] = doc
    return layers


def _placed(feature: dict[str, Any], placement: Placement) -> dict[str, Any]:
    geometry = feature["geometry"]
    xy = np.asarray(geometry["coordinates"], dtype=np.float64)
    flat = xy.reshape(-1, 2)
    x, y = placement.to_world(flat[:, 0], flat[:, 1])
    flat = np.asarray(np.round(np.column_stack([x, y]), placement.decimals), dtype=np.float64)
    props = dict(feature.get("properties") or {})
    if "units" in props:
        props["units"] = "deg" if placement.kind is PlacementKind.GEOGRAPHIC else "m"
    if geometry["type"] == "LineString":
        keep = np.ones(flat.shape[0], dtype=bool)
        keep[1:] = np.any(flat[1:] != flat[:-1], axis=1)
        keep[: max(0, 2 - int(keep.sum())) + 1] = True  # a line that never moves keeps 2
        for key, value in props.items():
            if isinstance(value, list) and len(value) == keep.size:
                props[key] = [v for v, k in zip(value, keep.tolist(), strict=True) if k]
        coords: Any = flat[keep].tolist()
    else:
        coords = flat.reshape(xy.shape).tolist()
    return {**feature, "properties": props, "geometry": {**geometry, "coordinates": coords}}
