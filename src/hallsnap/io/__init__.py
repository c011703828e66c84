"""Readers and writers, one module per format family.

- :mod:`hallsnap.io.maps`: hallway maps as hallsnap JSON or GeoJSON.
- :mod:`hallsnap.io.odometry_csv`: odometry logs as CSV (``t,dm,dr`` or ``t,x,y,theta``).
- :mod:`hallsnap.io.results`: a snap's ``summary.json``, ``path.csv`` and ``path.geojson``.

Writers never leave a half-written file: they write to a temporary name beside the
target and rename it when done (:mod:`hallsnap.io.atomic`).
"""

from __future__ import annotations

from hallsnap.io.maps import read_map, write_map_geojson, write_map_json
from hallsnap.io.odometry_csv import read_odometry_csv, write_odometry_csv
from hallsnap.io.results import read_path_csv, summary_dict, write_path_csv

__all__ = [
    "read_map",
    "read_odometry_csv",
    "read_path_csv",
    "summary_dict",
    "write_map_geojson",
    "write_map_json",
    "write_odometry_csv",
    "write_path_csv",
]
