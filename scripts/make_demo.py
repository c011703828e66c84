"""Build the demo's bundled files in src/hallsnap/data/.

- office.json: an office floor with many similar turns, like the paper's Fig. 2(b): four
  long parallel corridors joined by cross-halls at irregular spacing, a few dead ends, and
  one 45-degree hallway across a lobby.
- demo_odometry.csv: a 20 Hz log of a known walk on it, with realistic drift (motion scale,
  left/right turn scale, gyro bias, noise, wobble, stops).
- demo_readings.csv: a temperature and humidity sensor carried on that walk, read at 2 Hz,
  with a cold draft by one window (COLD_SPOT) that chills the air within a few metres.
- demo_truth.json: that walk, and where the draft is.
- grid8.json and corridors.json: the other bundled maps of the robustness study: a regular
  8 x 8 grid of 10 m hallways, and two long parallel corridors joined by short cross-halls.

Run from the repository root: python scripts/make_demo.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hallsnap import HallwayMap, OdometryNoise, random_walk
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.simulate import SimulatedWalk, simulate_walk

DATA = Path(__file__).resolve().parents[1] / "src" / "hallsnap" / "data"
COLUMNS = [0.0, 10.0, 20.0, 32.0, 40.0, 52.0, 60.0, 72.0, 80.0]
ROWS = [0.0, 10.0, 22.0, 30.0]
# cross-halls missing between row r and row r + 1 at these columns (offices in between)
MISSING = {(0, 2), (0, 5), (1, 1), (1, 3), (1, 6), (1, 7), (2, 2), (2, 4), (2, 7)}
STUBS = [
    ("R3C1", (10.0, 36.0)),
    ("R3C5", (52.0, 38.0)),
    ("R0C3", (32.0, -7.0)),
    ("R0C7", (72.0, -6.0)),
    ("R2C8", (88.0, 22.0)),
]


COLD_SPOT = (46.0, 0.0)  # a draughty window on the R0C4-R0C5 corridor
READING_RATE_HZ = 2.0


def sensor_readings(walk: SimulatedWalk, rng: np.random.Generator) -> str:
    """CSV of the sensor: 21 degC air, 5 degC colder at the window, fading over ~3 m."""
    x, y, _ = walk.true_poses()
    t = walk.odometry.t
    times = np.arange(t[0], t[-1], 1.0 / READING_RATE_HZ)
    px, py = np.interp(times, t, x), np.interp(times, t, y)
    d = np.hypot(px - COLD_SPOT[0], py - COLD_SPOT[1])
    temperature = 21.0 - 5.0 * np.exp(-(d**2) / (2 * 3.0**2)) + rng.normal(0, 0.15, times.size)
    humidity = 45.0 + 8.0 * np.exp(-(d**2) / (2 * 3.0**2)) + rng.normal(0, 0.5, times.size)
    rows = [
        f"{a:.3f},{b:.2f},{c:.1f},th-07"
        for a, b, c in zip(times, temperature, humidity, strict=True)
    ]
    return "t,temperature_c,humidity_pct,sensor\n" + "\n".join(rows) + "\n"


def office_map() -> HallwayMap:
    nodes = {f"R{r}C{c}": (x, y) for r, y in enumerate(ROWS) for c, x in enumerate(COLUMNS)}
    halls = [
        (f"R{r}C{c}", f"R{r}C{c + 1}") for r in range(len(ROWS)) for c in range(len(COLUMNS) - 1)
    ]
    halls += [
        (f"R{r}C{c}", f"R{r + 1}C{c}")
        for r in range(len(ROWS) - 1)
        for c in range(len(COLUMNS))
        if (r, c) not in MISSING
    ]
    for k, (base, xy) in enumerate(STUBS):
        nodes[f"D{k}"] = xy
        halls.append((base, f"D{k}"))
    halls.append(("R1C6", "R2C7"))  # the 45-degree hallway across the lobby
    rows = [(k, x, y) for k, (x, y) in nodes.items()]
    return HallwayMap.from_records(rows, halls, name="office")


def grid_map(n: int = 8, spacing_m: float = 10.0) -> HallwayMap:
    """A regular n x n grid of hallways: the hardest case for relative measures."""
    points = [(f"G{r}{c}", spacing_m * c, spacing_m * r) for r in range(n) for c in range(n)]
    halls = [(f"G{r}{c}", f"G{r}{c + 1}") for r in range(n) for c in range(n - 1)]
    halls += [(f"G{r}{c}", f"G{r + 1}{c}") for r in range(n - 1) for c in range(n)]
    return HallwayMap.from_records(points, halls, name="grid8")


CROSS_X = [0.0, 6.0, 14.0, 20.0, 28.0, 34.0, 42.0, 48.0, 56.0, 62.0, 70.0, 76.0, 84.0, 90.0, 100.0]


def corridors_map() -> HallwayMap:
    """Two long parallel corridors 8 m apart, joined by many short cross-halls."""
    points = [
        (f"{side}{k}", x, y) for side, y in (("S", 0.0), ("N", 8.0)) for k, x in enumerate(CROSS_X)
    ]
    halls = [(f"{side}{k}", f"{side}{k + 1}") for side in "SN" for k in range(len(CROSS_X) - 1)]
    halls += [(f"S{k}", f"N{k}") for k in range(len(CROSS_X))]
    return HallwayMap.from_records(points, halls, name="corridors")


def main() -> None:
    write_map_json(DATA / "grid8.json", grid_map())
    write_map_json(DATA / "corridors.json", corridors_map())
    hmap = office_map()
    rng = np.random.default_rng(20131)
    walk = random_walk(hmap, 28, rng=rng, start="R0C0")
    noise = OdometryNoise(
        motion_scale=1.03,
        turn_scale_left=0.96,
        turn_scale_right=1.05,
        gyro_bias_rad_s=0.002,
        motion_noise=0.05,
        rotation_noise_rad=0.004,
        wobble_rad=0.05,
        wobble_period_s=3.0,
    )
    simulated = simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        rate_hz=20.0,
        speed_mps=1.1,
        speed_variation=0.2,
        stop_probability=0.15,
    )
    odo = simulated.odometry
    DATA.mkdir(parents=True, exist_ok=True)
    write_map_json(DATA / "office.json", hmap)
    write_odometry_csv(DATA / "demo_odometry.csv", odo)
    (DATA / "demo_readings.csv").write_text(sensor_readings(simulated, rng))
    first = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
    truth = {
        "map": "office.json",
        "odometry": "demo_odometry.csv",
        "start": hmap.ids[walk[0]],
        "heading_deg": float(np.degrees(np.arctan2(first[1], first[0]))),
        "intersections": [hmap.ids[i] for i in walk],
        "noise": {k: getattr(noise, k) for k in noise.__dataclass_fields__},
        "seed": 20131,
        "readings": "demo_readings.csv",
        "cold_spot": {"x": COLD_SPOT[0], "y": COLD_SPOT[1], "hallway": "R0C4-R0C5"},
    }
    (DATA / "demo_truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    print(
        f"{len(hmap)} intersections, {len(hmap.hallways)} hallways; walk of {len(walk) - 1} "
        f"hallways, {len(odo)} samples, {odo.duration_s:.0f} s"
    )


if __name__ == "__main__":
    main()
