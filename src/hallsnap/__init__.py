"""hallsnap: find where a device actually went indoors.

Snap the relative odometry a device logged onto a map of straight hallways and recover
the path it took, time-stamped, after *Iterative Snapping of Odometry Trajectories for Path
Identification*.

Units and frames, everywhere: metres, seconds, radians; angles counter-clockwise
positive, heading 0 along +x of the map frame, wrapped to (-pi, pi] unless said otherwise.
The command line speaks degrees for headings.

The pieces, in the order a snap uses them:

- :class:`HallwayMap` (:mod:`hallsnap.map`): intersections and straight hallways;
- :class:`Odometry` (:mod:`hallsnap.odometry`): ``t``, ``dm``, ``dr`` arrays; dead reckoning;
- :func:`segment_turns` (:mod:`hallsnap.segment`): cut the log at its turns;
- :func:`snap` (:mod:`hallsnap.search`): choose a hallway run for each segment;
- :func:`place_samples` (:mod:`hallsnap.path`): a map pose for every sample;
- :func:`snap_odometry` (:mod:`hallsnap.pipeline`): all of the above in one call.
"""

from __future__ import annotations

import logging

from hallsnap.chords import segment_chords
from hallsnap.errors import HallsnapError, InputFileError, MapError, OdometryError, SnapError
from hallsnap.excursion_path import place_excursions
from hallsnap.map import HallwayMap, Moves
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, place_samples
from hallsnap.pipeline import ExcursionCheck, PathMatch, snap_odometry
from hallsnap.search import (
    Method,
    MetricName,
    SnappedSegment,
    SnapResult,
    Start,
    relative_similarity,
    sampled_distance,
    snap,
    start_at_node,
    start_at_pose,
)
from hallsnap.search.excursions import snap_excursions
from hallsnap.segment import Segment, segment_turns
from hallsnap.simulate import OdometryNoise, random_walk, walk_odometry

__version__ = "0.1.0"

__all__ = [
    "ExcursionCheck",
    "HallsnapError",
    "HallwayMap",
    "InputFileError",
    "MapError",
    "Method",
    "MetricName",
    "Moves",
    "Odometry",
    "OdometryError",
    "OdometryNoise",
    "PathMatch",
    "Segment",
    "SnapError",
    "SnapResult",
    "SnappedPath",
    "SnappedSegment",
    "Start",
    "__version__",
    "place_excursions",
    "place_samples",
    "random_walk",
    "relative_similarity",
    "sampled_distance",
    "segment_chords",
    "segment_turns",
    "snap",
    "snap_excursions",
    "snap_odometry",
    "start_at_node",
    "start_at_pose",
    "walk_odometry",
]

logging.getLogger(__name__).addHandler(logging.NullHandler())
