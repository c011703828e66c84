"""Readers and writers, one module per format family.

- :mod:`hallsnap.io.maps`: hallway maps as hallsnap JSON or GeoJSON.
- :mod:`hallsnap.io.odometry_csv`: odometry logs as CSV (``t,dm,dr`` or ``t,x,y,theta``).
- :mod:`hallsnap.io.carmen`: CARMEN robot logs (``ODOM``, ``ROBOTLASER1``, ``FLASER``),
  plain or compressed.
- :mod:`hallsnap.io.tum`: TUM trajectory files (evo's format), read and written.
- :mod:`hallsnap.io.rosbag`: odometry from ROS 1 and ROS 2 bags: ``nav_msgs/Odometry``,
  ``/tf`` or ``geometry_msgs/TwistStamped`` (the ``ros`` extra;
  :mod:`hallsnap.io.ros_messages` turns transforms and velocities into poses).
- :mod:`hallsnap.io.formats`: any of the above, told by name and content.
- :mod:`hallsnap.io.ros_write`: a snapped path as a ROS 1 or ROS 2 bag (``nav_msgs/Path``
  and a ``geometry_msgs/PoseStamped`` per sample).
- :mod:`hallsnap.io.gis`, :mod:`hallsnap.io.layers`, :mod:`hallsnap.io.geopackage`: GIS
  outputs with their CRS (GeoJSON per kind, GeoPackage), maps drawn in a GIS
  (:mod:`hallsnap.io.linework`).
- :mod:`hallsnap.io.poses`: the pose record the log readers return, and the repair of
  timestamps that jitter backwards.
- :mod:`hallsnap.io.results`: a snap's ``summary.json``, ``path.csv`` and ``path.geojson``;
  :func:`read_path` reads a snapped path back.
- :mod:`hallsnap.io.evaluation`: ``evaluation.json`` and the per-sample ``errors.csv`` of
  ``hallsnap evaluate``.

Writers never leave a half-written file: they write to a temporary name beside the
target and rename it when done (:mod:`hallsnap.io.atomic`).  A run's folder of outputs is
published all at once, touching only the files hallsnap wrote there
(:mod:`hallsnap.io.publish`; the file system primitives in :mod:`hallsnap.io.fsutil`).
"""

from __future__ import annotations

from hallsnap.io.carmen import CarmenMessage, read_odometry_carmen, read_poses_carmen
from hallsnap.io.formats import OdometryFormat, detect_format, read_odometry, read_poses
from hallsnap.io.maps import read_map, write_map_geojson, write_map_json
from hallsnap.io.odometry_csv import read_odometry_csv, write_odometry_csv
from hallsnap.io.poses import Poses
from hallsnap.io.results import read_path, read_path_csv, summary_dict, write_path_csv
from hallsnap.io.rosbag import read_odometry_rosbag, read_poses_rosbag
from hallsnap.io.tum import read_odometry_tum, read_poses_tum, write_path_tum

__all__ = [
    "CarmenMessage",
    "OdometryFormat",
    "Poses",
    "detect_format",
    "read_map",
    "read_odometry",
    "read_odometry_carmen",
    "read_odometry_csv",
    "read_odometry_rosbag",
    "read_odometry_tum",
    "read_path",
    "read_path_csv",
    "read_poses",
    "read_poses_carmen",
    "read_poses_rosbag",
    "read_poses_tum",
    "summary_dict",
    "write_map_geojson",
    "write_map_json",
    "write_odometry_csv",
    "write_path_csv",
    "write_path_tum",
]
