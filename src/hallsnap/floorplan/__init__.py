"""Hallway maps from floor plans: marked points plus walls or an occupancy grid.

Needs the ``floorplan`` extra (``pip install 'hallsnap[floorplan]'``: scikit-image and
Pillow) for reading grid images and proposing points.

* :func:`read_occupancy` reads a ROS ``map_server`` grid (YAML + PGM/PNG),
  :func:`read_walls` wall lines and polygons from GeoJSON, :func:`read_points` marked
  points from CSV or GeoJSON.
* :func:`build_map` joins the points by the hallways the plan allows (paper, section 4.1).
* :func:`propose_points` suggests points from a grid's free-space skeleton.
* :func:`check_map` lists a map's likely mistakes.

Coordinates are metres in the map frame, as everywhere in hallsnap.
"""

from hallsnap.floorplan.build import build_map, visible_pairs
from hallsnap.floorplan.check import check_map
from hallsnap.floorplan.errors import FloorPlanError, PointInWallError
from hallsnap.floorplan.occupancy import OccupancyGrid, read_occupancy, write_occupancy
from hallsnap.floorplan.points import MarkedPoint, read_points, write_points_geojson
from hallsnap.floorplan.propose import propose_points
from hallsnap.floorplan.walls import Walls, read_walls

__all__ = [
    "FloorPlanError",
    "MarkedPoint",
    "OccupancyGrid",
    "PointInWallError",
    "Walls",
    "build_map",
    "check_map",
    "propose_points",
    "read_occupancy",
    "read_points",
    "read_walls",
    "visible_pairs",
    "write_occupancy",
    "write_points_geojson",
]
