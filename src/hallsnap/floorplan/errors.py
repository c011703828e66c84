"""The exceptions of :mod:`hallsnap.floorplan`.

Both derive from the package-wide family in :mod:`hallsnap.errors`, so the command line
prints them as one line and exits with code 2.
"""

from __future__ import annotations

from hallsnap.errors import MapError

__all__ = ["FloorPlanError", "PointInWallError"]


class FloorPlanError(MapError):
    """A floor plan (occupancy grid YAML, image, walls, marked points) is malformed."""


class PointInWallError(FloorPlanError):
    """A marked point lies inside a wall or an occupied cell."""
