"""The decoder's probability model: its priors and the odometry's error parameters.

Costs are negative log-probabilities (nats).  The odometry's parameters (motion scale,
left and right turn scales, heading drift per metre, the spreads) are estimated from the
log itself (:mod:`hallsnap.decode.estimate`); the priors say what a walk through a
building is like and are fixed, each named here with why.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["LOG_2PI", "Model", "OdometryErrors"]


@dataclass(frozen=True, slots=True)
class OdometryErrors:
    """The odometry's systematic errors and spreads, as estimated from a log.

    Attributes
    ----------
    motion_scale : float
        True forward motion per metre the odometry reports.
    turn_scale_left, turn_scale_right : float
        Rotation the odometry reports per radian turned to the left (right).
    drift_rad_per_m : float
        Rotation the odometry reports per metre driven (forward) without turning.
    motion_var_m : float
        Variance of the motion error per metre driven (m^2 per m): a random walk.
    motion_rel_var : float
        Variance of the motion error of a piece relative to its length (a scale error
        that holds along a straight run).
    heading_sigma_rad : float
        Spread of a long straight piece's facing about its hallway's direction.
    heading_walk_rad2_per_m : float
        Variance per metre driven with which the odometry's heading error wanders.
    turn_sigma : float
        Spread of the rotation error per radian turned.
    """

    motion_scale: float = 1.0
    turn_scale_left: float = 1.0
    turn_scale_right: float = 1.0
    drift_rad_per_m: float = 0.0
    motion_var_m: float = 0.05
    motion_rel_var: float = 0.01
    heading_sigma_rad: float = 0.1
    heading_walk_rad2_per_m: float = 0.0005
    turn_sigma: float = 0.02


@dataclass(frozen=True, slots=True)
class Model:
    """Priors of a walk through a building, and the odometry's errors.

    Attributes
    ----------
    errors : OdometryErrors
    turn_cost : float
        Prior cost of turning at an intersection: a device goes straight on more often
        than it turns.
    uturn_cost : float
        Prior cost of turning back, at an intersection or in a hallway.
    heading_outlier : float
        Share of pieces on the map whose facing fits no hallway (sidesteps, swerves).
    hallway_half_width_m : float
        How far a sidestep may take the device off a hallway's centre line: a long piece
        facing off the hallway would leave it.
    off_map_cost_per_m : float
        Prior cost per metre travelled off the map: the map's hallways are where a
        device mostly is.
    leave_cost : float
        Prior cost of leaving the map (and, as much, of coming back).
    room_depth_m : float
        Off the map the device is in rooms next to the hallways: a metre travelled this
        far from the map costs twice what it costs beside it.
    off_turn_rate : float
        Share of piece boundaries off the map where the device turns (anywhere, any way).
    same_door : float
        Share of stretches off the map that come back onto it where they left it (a room
        mostly has one door).
    landing_sigma_m : float
        Spread of where the dead reckoning of a stretch off the map ends, about where
        the device comes back onto the map, at no travel; it grows with the travel.
    """

    errors: OdometryErrors = dataclasses.field(default_factory=OdometryErrors)
    turn_cost: float = 1.0
    uturn_cost: float = 2.0
    heading_outlier: float = 0.05
    hallway_half_width_m: float = 0.75
    off_map_cost_per_m: float = 0.5
    leave_cost: float = 3.0
    room_depth_m: float = 3.0
    off_turn_rate: float = 0.5
    landing_sigma_m: float = 0.5
    same_door: float = 0.0

    def with_errors(self, errors: OdometryErrors) -> Model:
        """This model with other odometry errors."""
        return dataclasses.replace(self, errors=errors)


LOG_2PI = float(np.log(2.0 * np.pi))
