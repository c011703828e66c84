"""The contract every reader and command keeps, and mutations of the bundled files to test it.

Any bytes in, and any option values: a result or a clean error (a :class:`HallsnapError`,
exit code 2), nothing else; within a time budget; after a failure the folder exactly as
before, no staging or temporaries left; after a success, strict JSON and finite numbers.

Used by ``tests/fuzz/test_fuzz.py`` (hypothesis drives the draws) and by
``benchmarks/fuzz_contract.py`` (a seeded ``random.Random`` does).  No test here.
"""

from __future__ import annotations

import bz2
import contextlib
import gzip
import io
import json
import os
import random
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from hallsnap.errors import HallsnapError

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "src" / "hallsnap" / "data"
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "io"))

TIME_BUDGET_S = 30  # per input: past it, a hang
TOKENS = [
    b"nan", b"inf", b"-inf", b"1e309", b"-1e308", b"1e300", b"9" * 400, b"0", b"-0", b"",
    b"\x00", b"\x1b[2J", b"\n", b"\r\n", b",", b"[" * 3000, b"{", b'"', b"\xff\xfe",
    "é✓".encode(), b"1" * 5000, b"   ", b"#", b"1e-300", b"-1", b"3.5", b"ODOM", b"\t",
    b"1e15", b"-1e15", b"null", b"true", b"[]", b"{}", b"0x10", b"1_000",
]  # fmt: skip


class Draw(Protocol):
    """Where random choices come from: hypothesis in tests, a seeded Random in benchmarks."""

    def integer(self, low: int, high: int) -> int: ...

    def choice(self, items: Sequence[Any]) -> Any: ...


class RandomDraw:
    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def integer(self, low: int, high: int) -> int:
        return self.rng.randint(low, high)

    def choice(self, items: Sequence[Any]) -> Any:
        return items[self.rng.randrange(len(items))]


class HypothesisDraw:
    def __init__(self, data: Any) -> None:
        from hypothesis import strategies as st

        self.data, self.st = data, st

    def integer(self, low: int, high: int) -> int:
        return int(self.data.draw(self.st.integers(low, high)))

    def choice(self, items: Sequence[Any]) -> Any:
        return self.data.draw(self.st.sampled_from(list(items)))


# -- mutations ---------------------------------------------------------------------------


def mutate_bytes(data: bytes, draw: Draw) -> bytes:
    """One to four byte-level edits: flips, tokens, cuts, repeats, truncation, line edits."""
    out = bytearray(data)
    for _ in range(draw.integer(1, 4)):
        op = draw.choice(_BYTE_OPS)
        out = bytearray(op(bytes(out), draw))
    return bytes(out)


def _flip(b: bytes, draw: Draw) -> bytes:
    if not b:
        return b
    k = draw.integer(0, len(b) - 1)
    return b[:k] + bytes([b[k] ^ (1 << draw.integer(0, 7))]) + b[k + 1 :]


def _insert(b: bytes, draw: Draw) -> bytes:
    k = draw.integer(0, len(b))
    return b[:k] + draw.choice(TOKENS) + b[k:]


def _delete(b: bytes, draw: Draw) -> bytes:
    if not b:
        return b
    a = draw.integer(0, len(b) - 1)
    return b[:a] + b[a + draw.integer(1, min(64, len(b) - a)) :]


def _truncate(b: bytes, draw: Draw) -> bytes:
    return b[: draw.integer(0, len(b))]


def _repeat(b: bytes, draw: Draw) -> bytes:
    if not b:
        return b
    a = draw.integer(0, len(b) - 1)
    piece = b[a : a + draw.integer(1, 200)]
    return b[:a] + piece * draw.integer(2, 50) + b[a:]


def _field(b: bytes, draw: Draw) -> bytes:
    """Replace one field (between separators) with a token."""
    import re

    spans = [m.span() for m in re.finditer(rb"[^,\s:\[\]{}\"]+", b[:200_000])]
    if not spans:
        return b
    a, e = draw.choice(spans)
    return b[:a] + draw.choice(TOKENS) + b[e:]


def _lines(b: bytes, draw: Draw) -> bytes:
    """Line edits: drop, duplicate many times, swap, or freeze a line's first field."""
    rows = b.split(b"\n")
    if len(rows) < 3:
        return b
    k, m = draw.integer(1, len(rows) - 1), draw.integer(1, len(rows) - 1)
    op = draw.integer(0, 3)
    if op == 0:
        del rows[k]
    elif op == 1:
        rows[k:k] = [rows[k]] * draw.integer(2, 500)
    elif op == 2:
        rows[k], rows[m] = rows[m], rows[k]
    else:  # every line from k on gets line k's first field: time that stops
        head = rows[k].split(b",", 1)[0].split(b" ", 1)[0]
        rows[k:] = [head + r[len(r.split(b",", 1)[0].split(b" ", 1)[0]) :] for r in rows[k:]]
    return b"\n".join(rows)


_BYTE_OPS = (_flip, _insert, _delete, _truncate, _repeat, _field, _field, _lines, _lines)

JSON_VALUES: list[Any] = [
    None, True, 0, -1, 1.5, 1e308, -1e308, 10**400, "", "x" * 70_000, [], {}, [1, 2],
    {"a": 1}, "A\x1b[31m", [[[[[[0]]]]]], 1e-320, float("nan"), float("inf"),
]  # fmt: skip


def mutate_json(text: bytes, draw: Draw) -> bytes:
    """Structural edits of a JSON document: replace, drop or repeat a node; or bytes."""
    try:
        doc = json.loads(text)
    except ValueError:
        return mutate_bytes(text, draw)
    for _ in range(draw.integer(1, 3)):
        doc = _mutate_node(doc, draw, depth=0)
    return json.dumps(doc).encode()


def _mutate_node(node: Any, draw: Draw, depth: int) -> Any:
    kids = (
        list(node)
        if isinstance(node, dict)
        else list(range(len(node)))
        if isinstance(node, list)
        else []
    )
    if not kids or depth > 6 or draw.integer(0, 3) == 0:
        if draw.integer(0, 5) == 0:
            return [node] * draw.integer(0, 3) if depth else node
        return draw.choice(JSON_VALUES)
    key = draw.choice(kids)
    op = draw.integer(0, 5)
    if op == 0:  # drop it
        if isinstance(node, dict):
            node = {k: v for k, v in node.items() if k != key}
        else:
            node = node[:key] + node[key + 1 :]
        return node
    if op == 1 and isinstance(node, list):  # repeat it
        return node[: key + 1] + [node[key]] * draw.integer(1, 20) + node[key + 1 :]
    node = dict(node) if isinstance(node, dict) else list(node)
    node[key] = _mutate_node(node[key], draw, depth + 1)
    return node


def mutate(kind: str, data: bytes, draw: Draw) -> bytes:
    """A mutation suited to the file: JSON structure half of the time for JSON files."""
    if kind == "json" and draw.integer(0, 1) == 0:
        return mutate_json(data, draw)
    return mutate_bytes(data, draw)


# -- the contract ------------------------------------------------------------------------


class HangError(Exception):
    """An input ran past the time budget."""


@contextlib.contextmanager
def time_budget(seconds: float) -> Iterator[None]:
    def ring(*_: object) -> None:
        raise HangError(f"over {seconds} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class Outcome:
    """What one input did: ``kind`` is result, error, crash, hang, left or bad-output."""

    target: str
    kind: str
    detail: str = ""
    seconds: float = 0.0

    @property
    def kept(self) -> bool:
        return self.kind in ("result", "error")


def call_reader(target: str, read: Callable[[], object]) -> Outcome:
    """A reader's contract: a result or a HallsnapError, within the time budget."""
    start = time.perf_counter()
    try:
        with time_budget(TIME_BUDGET_S):
            read()
    except HallsnapError as err:
        return _clean_error(target, str(err), start)
    except HangError as err:
        return Outcome(target, "hang", str(err), time.perf_counter() - start)
    except Exception as err:  # noqa: BLE001 - any other exception breaks the contract
        return Outcome(
            target, "crash", f"{type(err).__name__}: {err}"[:300], time.perf_counter() - start
        )
    return Outcome(target, "result", "", time.perf_counter() - start)


def _clean_error(target: str, message: str, start: float) -> Outcome:
    if "\n" in message or not message:
        return Outcome(target, "crash", f"message not one line: {message[:200]!r}")
    return Outcome(target, "error", message[:200], time.perf_counter() - start)


def call_command(target: str, argv: list[str], workdir: Path, out: Path) -> Outcome:
    """A command's contract, through ``hallsnap.cli.main`` in this process.

    Exit 0 (or ``map check``'s 1): strict JSON, finite numbers, no staging left.  Exit 2:
    one ``error:`` line, ``workdir`` exactly as before.  Anything else, an exception
    out of ``main``, or time over budget breaks it.
    """
    from hallsnap.cli import main

    before = snapshot(workdir)
    err = io.StringIO()
    start = time.perf_counter()
    try:
        with (
            time_budget(TIME_BUDGET_S),
            contextlib.redirect_stderr(err),
            contextlib.redirect_stdout(io.StringIO()),
        ):
            try:
                code = main(argv)
            except SystemExit as done:  # argparse
                code = done.code if isinstance(done.code, int) else 2
    except HangError as e:
        _restore(workdir, before)
        return Outcome(target, "hang", f"{e}: {argv}"[:300], time.perf_counter() - start)
    except Exception as e:  # noqa: BLE001
        _restore(workdir, before)
        return Outcome(
            target, "crash", f"{type(e).__name__}: {e}: {argv}"[:300], time.perf_counter() - start
        )
    took = time.perf_counter() - start
    text = err.getvalue()
    check = argv[:2] == ["map", "check"]
    if code == 0 or (check and code == 1):
        bad = bad_outputs(workdir, before)
        if bad:
            return Outcome(target, "bad-output", bad, took)
        _restore(workdir, before)
        return Outcome(target, "result", "", took)
    if code != 2:
        return Outcome(target, "crash", f"exit {code}: {text.strip()[-300:]}", took)
    errors = [row for row in text.splitlines() if row.startswith("error: ") or "error:" in row]
    after = snapshot(workdir)
    if after != before:
        changed = sorted(set(after.items()) ^ set(before.items()))[:3]
        _restore(workdir, before)
        return Outcome(target, "left", f"{changed}: {argv}"[:300], took)
    if not errors:
        return Outcome(target, "crash", f"exit 2 without an error line: {text[-200:]!r}", took)
    return Outcome(target, "error", errors[-1][:200], took)


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``folder``: (size, mtime in ns), by relative path."""
    out = {}
    for p in sorted(folder.rglob("*")):
        with contextlib.suppress(OSError):
            st = p.lstat()
            out[str(p.relative_to(folder))] = (
                st.st_size if p.is_file() else -1,
                st.st_mtime_ns if p.is_file() else 0,
            )
    return out


def _restore(folder: Path, before: dict[str, tuple[int, int]]) -> None:
    """Remove what a run added, so that the next input starts from the same folder."""
    import shutil

    for rel in sorted(set(snapshot(folder)) - set(before), key=len, reverse=True):
        p = folder / rel
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)


def bad_outputs(folder: Path, before: dict[str, tuple[int, int]]) -> str:
    """After a success: staging left, JSON that is not strict, numbers that are not finite."""
    now = snapshot(folder)
    for rel in now:
        if ".hallsnap-stage-" in rel or rel.endswith(".hallsnap-tmp"):
            return f"left behind: {rel}"
    for rel, stamp in now.items():
        p = folder / rel
        if before.get(rel) == stamp or not p.is_file():
            continue
        if p.suffix in (".json", ".geojson"):
            try:
                json.loads(p.read_text(encoding="utf-8"), parse_constant=_no_constant)
            except (ValueError, UnicodeDecodeError) as err:
                return f"{rel}: not strict JSON: {err}"[:300]
        elif p.name in ("path.csv", "odometry.csv"):
            tokens = set(p.read_text(encoding="utf-8").lower().replace("\n", ",").split(","))
            if tokens & {"nan", "inf", "-inf"}:
                return f"{rel}: numbers not finite"
    return ""


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is no JSON")


# -- the seed files ----------------------------------------------------------------------


@dataclass
class Seeds:
    """The bundled files, and files made from them, that mutations start from."""

    folder: Path
    files: dict[str, bytes] = field(default_factory=dict)

    @classmethod
    def make(cls, folder: Path) -> Seeds:
        folder.mkdir(parents=True, exist_ok=True)
        seeds = cls(folder)
        odo_lines = (DATA / "demo_odometry.csv").read_bytes().split(b"\n")
        seeds.files["map.json"] = (DATA / "office.json").read_bytes()
        seeds.files["odometry.csv"] = b"\n".join(odo_lines[:1200]) + b"\n"
        seeds.files["readings.csv"] = (
            b"\n".join((DATA / "demo_readings.csv").read_bytes().split(b"\n")[:60]) + b"\n"
        )
        seeds.files["grid8.json"] = (DATA / "grid8.json").read_bytes()
        from hallsnap.io import read_map, read_odometry_csv
        from hallsnap.io.maps import map_to_geojson

        hmap = read_map(DATA / "office.json")
        seeds.files["map.geojson"] = json.dumps(map_to_geojson(hmap)).encode()
        odo = read_odometry_csv(seeds.write("odometry.csv"))
        x, y, th = odo.dead_reckon(0.0, 0.0, 0.0)
        rows = "".join(
            f"{t:.6f},{a:.4f},{b:.4f},{c:.6f}\n"
            for t, a, b, c in zip(odo.t, x, y, th, strict=True)
        )
        seeds.files["poses.csv"] = ("t,x,y,theta\n" + rows).encode()
        tum = "".join(
            f"{t:.6f} {a:.4f} {b:.4f} 0 0 0 {np.sin(c / 2):.9f} {np.cos(c / 2):.9f}\n"
            for t, a, b, c in zip(odo.t, x, y, th, strict=True)
        )
        seeds.files["odometry.tum"] = tum.encode()
        carmen = "# CARMEN Logfile\n" + "".join(
            f"ODOM {a:.4f} {b:.4f} {c:.6f} 0 0 0 {t:.6f} host {t:.6f}\n"
            for t, a, b, c in zip(odo.t, x, y, th, strict=True)
        )
        seeds.files["robot.log"] = carmen.encode()
        seeds.files["robot.log.gz"] = gzip.compress(carmen.encode(), mtime=0)
        seeds.files["robot.clf.bz2"] = bz2.compress(carmen.encode())
        seeds.files["truth.csv"] = seeds.files["poses.csv"]
        seeds._floorplan()
        seeds._bags(odo.t, x, y, th)
        seeds._run()
        return seeds

    def write(self, name: str, data: bytes | None = None, where: Path | None = None) -> Path:
        p = (where or self.folder) / name
        p.write_bytes(self.files[name] if data is None else data)
        return p

    def _floorplan(self) -> None:
        free = np.zeros((40, 60), bool)
        free[18:23, 3:57] = True
        free[4:36, 28:33] = True
        pixels = np.where(free, 254, 0).astype(np.uint8)
        self.files["grid.pgm"] = b"P5\n60 40\n255\n" + pixels.tobytes()
        self.files["grid.yaml"] = (
            b"image: grid.pgm\nresolution: 0.25\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            b"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
        )
        with contextlib.suppress(ImportError):
            from PIL import Image

            buf = io.BytesIO()
            Image.fromarray(pixels).save(buf, format="PNG")
            self.files["grid.png"] = buf.getvalue()
        walls = {
            "type": "FeatureCollection",
            "features": [
                {
                    "type": "Feature",
                    "properties": {},
                    "geometry": {"type": "LineString", "coordinates": c},
                }
                for c in (
                    [[0, 1], [30, 1]],
                    [[0, -1], [30, -1]],
                    [[14, -1], [14, -6], [16, -6], [16, -1]],
                )
            ],
        }
        self.files["walls.geojson"] = json.dumps(walls).encode()
        self.files["points.csv"] = b"id,x,y\nA,1,0\nB,15,0\nC,29,0\nD,15,-5\n"
        self.files["points.geojson"] = json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"id": i},
                        "geometry": {"type": "Point", "coordinates": [x, y]},
                    }
                    for i, x, y in (("A", 1, 0), ("B", 15, 0), ("C", 29, 0), ("D", 15, -5))
                ],
            }
        ).encode()

    def _bags(self, t: Any, x: Any, y: Any, th: Any) -> None:
        try:
            from test_rosbag import write_bag
        except ImportError:
            return
        rows = list(zip((t + 1.0).tolist(), x.tolist(), y.tolist(), th.tolist(), strict=True))[
            :300
        ]
        bag = write_bag(self.folder / "seed.bag", "ros1", {"/odom": rows})
        self.files["odometry.bag"] = bag.read_bytes()
        for kind, ext in (("sqlite3", ".db3"), ("mcap", ".mcap")):
            folder = write_bag(self.folder / f"seed-{kind}", kind, {"/odom": rows})
            storage = next(p for p in folder.iterdir() if p.suffix == ext)
            self.files[f"odometry{ext}"] = storage.read_bytes()

    def _run(self) -> None:
        """A snap's outputs, to mutate what locate, evaluate and noise read."""
        from hallsnap.cli import main

        out = self.folder / "seed-run"
        odo = self.write("odometry.csv")
        argv = ["snap", str(self.write("map.json")), str(odo), "--start", "R0C0", "--heading", "0"]
        with contextlib.redirect_stdout(io.StringIO()):
            code = main([*argv, "--no-plot", "--no-excursions", "--out", str(out)])
        assert code == 0
        for name in ("summary.json", "path.csv", "path.geojson"):
            self.files[name] = (out / name).read_bytes()
        summary = json.loads(self.files["summary.json"])
        summary["map_file"] = "map.json"
        self.files["summary.json"] = json.dumps(summary).encode()


JSON_FILES = {
    "map.json",
    "map.geojson",
    "grid8.json",
    "walls.geojson",
    "points.geojson",
    "summary.json",
    "path.geojson",
}


def kind_of(name: str) -> str:
    return "json" if name in JSON_FILES else "bytes"


# -- the targets: every reader and every command -------------------------------------------

Target = Callable[[Seeds, Draw, Path], Outcome]


def _read(
    name: str, seed: str, read: Callable[[Path], object], *, as_name: str | None = None
) -> Target:
    def run(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
        data = mutate(kind_of(seed), seeds.files[seed], draw)
        p = work / (as_name or seed)
        p.write_bytes(data)
        return call_reader(name, lambda: read(p))

    return run


def _compressed(name: str, seed: str, read: Callable[[Path], object]) -> Target:
    """A compressed log: its bytes mutated, or its text mutated and compressed again."""

    def run(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
        data = seeds.files[seed]
        if draw.integer(0, 1):
            data = mutate_bytes(data, draw)
        else:
            text = mutate_bytes(seeds.files["robot.log"], draw)
            data = gzip.compress(text, mtime=0) if seed.endswith(".gz") else bz2.compress(text)
        p = work / seed
        p.write_bytes(data)
        return call_reader(name, lambda: read(p))

    return run


def _occupancy(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    from hallsnap.floorplan import read_occupancy

    names = ["grid.yaml", "grid.pgm"] + (["grid.png"] if "grid.png" in seeds.files else [])
    victim = draw.choice(names)
    for name in ("grid.yaml", "grid.pgm", "grid.png"):
        if name in seeds.files:
            data = seeds.files[name]
            if name == "grid.yaml" and victim == "grid.png":
                data = data.replace(b"grid.pgm", b"grid.png")
            seeds.write(name, mutate_bytes(data, draw) if name == victim else data, work)
    return call_reader("occupancy grid", lambda: read_occupancy(work / "grid.yaml"))


def _path(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    from hallsnap.io.results import read_path

    victim = draw.choice(["path.csv", "path.geojson"])
    for name in ("path.csv", "path.geojson"):
        data = seeds.files[name]
        seeds.write(name, mutate(kind_of(name), data, draw) if name == victim else data, work)
    return call_reader("snapped path", lambda: read_path(work / "path.csv"))


def _readers() -> dict[str, Target]:
    from hallsnap.floorplan import read_points, read_walls
    from hallsnap.io import read_map, read_odometry, read_poses
    from hallsnap.io.readings import read_readings_csv

    return {
        "map (hallsnap JSON)": _read("map (hallsnap JSON)", "map.json", read_map),
        "map (GeoJSON)": _read("map (GeoJSON)", "map.geojson", read_map),
        "odometry CSV t,dm,dr": _read("odometry CSV t,dm,dr", "odometry.csv", read_odometry),
        "odometry CSV t,x,y,theta": _read("odometry CSV t,x,y,theta", "poses.csv", read_odometry),
        "ground truth (poses)": _read("ground truth (poses)", "truth.csv", read_poses),
        "TUM": _read("TUM", "odometry.tum", read_odometry),
        "TUM (told by content)": _read(
            "TUM (told by content)", "odometry.tum", read_odometry, as_name="traj.txt"
        ),
        "CARMEN": _read("CARMEN", "robot.log", read_odometry),
        "CARMEN .gz": _compressed("CARMEN .gz", "robot.log.gz", read_odometry),
        "CARMEN .bz2": _compressed("CARMEN .bz2", "robot.clf.bz2", read_odometry),
        "ROS 1 bag": _read("ROS 1 bag", "odometry.bag", read_odometry),
        "ROS 2 bag (sqlite3)": _read("ROS 2 bag (sqlite3)", "odometry.db3", read_odometry),
        "ROS 2 bag (mcap)": _read("ROS 2 bag (mcap)", "odometry.mcap", read_odometry),
        "readings CSV": _read("readings CSV", "readings.csv", read_readings_csv),
        "snapped path": _path,
        "occupancy grid": _occupancy,
        "walls": _read("walls", "walls.geojson", read_walls),
        "points CSV": _read("points CSV", "points.csv", read_points),
        "points GeoJSON": _read("points GeoJSON", "points.geojson", read_points),
    }


OPTION_VALUES = [
    "0",
    "-1",
    "1e308",
    "nan",
    "inf",
    "-0",
    "1e-300",
    "abc",
    "",
    "5",
    "0.5",
    "2",
    "1e9",
    "9" * 400,
    "45",
]
SNAP_NUMBERS = [
    "--heading",
    "--beam-width",
    "--alternatives",
    "--window",
    "--min-turn",
    "--min-length",
    "--turnarounds",
    "--straight-tolerance",
]
SNAP_FLAGS = [
    ["--open-end"], ["--calibrate"], ["--method", "greedy"], ["--method", "beam"],
    ["--excursions"], ["--no-excursions"], ["--save-as", "tum"], ["--metric", "relative"],
    ["--metric", "distance"], ["--force"], [],
]  # fmt: skip
STARTS = [
    ["--start", "R0C0"],
    ["--start", "R0C0", "--heading", "0"],
    ["--start", "auto"],
    ["--start-pose", "1,0,0"],
    ["--start", "nowhere"],
]


def _options(draw: Draw, numbers: Sequence[str], flags: Sequence[list[str]]) -> list[str]:
    argv: list[str] = []
    for _ in range(draw.integer(0, 2)):
        argv += [draw.choice(numbers), draw.choice(OPTION_VALUES)]
    for _ in range(draw.integer(0, 2)):
        argv += draw.choice(flags)
    return argv


def _victims(seeds: Seeds, draw: Draw, work: Path, names: Sequence[str]) -> dict[str, Path]:
    """Write ``names`` into ``work``, one of them (or none) mutated."""
    victim = draw.choice([*names, None])
    return {
        n: seeds.write(n, mutate(kind_of(n), seeds.files[n], draw) if n == victim else None, work)
        for n in names
    }


def _snap(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    odo = draw.choice(["odometry.csv", "poses.csv", "odometry.tum", "robot.log", "robot.log.gz"])
    f = _victims(seeds, draw, work, ["map.json", odo, "readings.csv"])
    argv = ["snap", str(f["map.json"]), str(f[odo]), *draw.choice(STARTS)]
    if draw.integer(0, 2) == 0:
        argv += [
            "--readings",
            str(f["readings.csv"]),
            "--value",
            draw.choice(["temperature_c", "t", "nope"]),
        ]
    argv += _options(draw, SNAP_NUMBERS, SNAP_FLAGS)
    if draw.integer(0, 9):
        argv.append("--no-plot")
    out = work / "out"
    return call_command("snap", [*argv, "--out", str(out)], work, out)


def _run_folder(seeds: Seeds, draw: Draw, work: Path, names: Sequence[str]) -> dict[str, Path]:
    run = work / "run"
    run.mkdir()
    seeds.write("map.json", where=work)
    return _victims(seeds, draw, run, names)


def _locate(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    f = _run_folder(seeds, draw, work, ["path.csv", "path.geojson", "summary.json"])
    readings = seeds.write(
        "readings.csv",
        mutate_bytes(seeds.files["readings.csv"], draw) if draw.integer(0, 1) else None,
        work,
    )
    argv = ["locate", str(f["path.csv"]), str(readings), "--out", str(work / "out")]
    argv += _options(
        draw, ["--time-column"], [["--value", "temperature_c"], ["--allow-unlocated"], []]
    )
    old = Path.cwd()
    os.chdir(work)  # summary.json names map.json, relative to here
    try:
        return call_command("locate", argv, work, work / "out")
    finally:
        os.chdir(old)


def _evaluate(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    f = _run_folder(seeds, draw, work, ["path.csv", "path.geojson", "summary.json"])
    truth = seeds.write(
        "truth.csv",
        mutate_bytes(seeds.files["truth.csv"], draw) if draw.integer(0, 1) else None,
        work,
    )
    argv = ["evaluate", str(f["path.csv"]), str(truth), "--out", str(work / "out")]
    argv += _options(
        draw, ["--max-error"], [["--odometry", str(seeds.write("odometry.csv", where=work))], []]
    )
    return call_command("evaluate", argv, work, work / "out")


def _noise(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    f = _run_folder(seeds, draw, work, ["summary.json"])
    return call_command(
        "noise", ["noise", str(f["summary.json"].parent)], work, f["summary.json"].parent
    )


def _map_argument(seeds: Seeds, draw: Draw, work: Path) -> str:
    choice = draw.integer(0, 3)
    if choice == 0:
        return draw.choice(["office", "grid8", "corridors"])
    name = draw.choice(["map.json", "map.geojson", "grid8.json"])
    return str(seeds.write(name, mutate(kind_of(name), seeds.files[name], draw), work))


SIM_NUMBERS = [
    "--walk-length",
    "--seed",
    "--rate",
    "--alpha",
    "--beta",
    "--motion-scale",
    "--turn-scale-left",
    "--gyro-bias",
    "--motion-noise",
    "--rotation-noise",
    "--wobble",
    "--stop-probability",
]


def _simulate(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    argv = ["simulate", _map_argument(seeds, draw, work), "--walk-length", "4"]
    argv += _options(
        draw, SIM_NUMBERS, [["--u-turns"], ["--start", "R0C0"], ["--start", "zz"], []]
    )
    return call_command("simulate", [*argv, "--out", str(work / "out")], work, work / "out")


STUDY_VALUES = [
    "0",
    "0:0.1:0.05",
    "nan:1:0.1",
    "0:0.1:1e-7",
    "1:0:0.1",
    "-1",
    "0.2",
    "inf",
    "a:b:c",
    "0:1e308:1",
]


def _study(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    argv = ["study", _map_argument(seeds, draw, work), "--iterations", "1", "--walk-length", "3"]
    argv += [
        "--workers",
        "1",
        "--methods",
        draw.choice(["greedy", "global", "beam,global:gaussian", "nope", ""]),
    ]
    argv += ["--alpha", draw.choice(STUDY_VALUES), "--beta", draw.choice(STUDY_VALUES)]
    argv += _options(
        draw, ["--iterations", "--walk-length", "--seed", "--workers"], [["--level", "raw"], []]
    )
    return call_command("study", [*argv, "--out", str(work / "out")], work, work / "out")


def _map_check(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    return call_command(
        "map check", ["map", "check", _map_argument(seeds, draw, work)], work, work
    )


def _map_show(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    argv = ["map", "show", _map_argument(seeds, draw, work), "-o", str(work / "out" / "map.png")]
    return call_command("map show", argv, work, work / "out")


def _plan(seeds: Seeds, draw: Draw, work: Path) -> list[str]:
    names = ["grid.yaml", "grid.pgm"]
    f = _victims(seeds, draw, work, names)
    return ["--grid", str(f["grid.yaml"])]


def _map_build(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    if draw.integer(0, 1):
        plan = _plan(seeds, draw, work)
        points = seeds.write("points.csv", b"id,x,y\nA,1,5\nB,14,5\nC,7.5,1.5\nD,7.5,8.5\n", work)
    else:
        f = _victims(
            seeds, draw, work, ["walls.geojson", draw.choice(["points.csv", "points.geojson"])]
        )
        plan = ["--walls", str(f["walls.geojson"])]
        points = next(p for n, p in f.items() if n.startswith("points"))
    argv = ["map", "build", *plan, "--points", str(points), "-o", str(work / "out" / "m.json")]
    argv += _options(draw, ["--clearance-m", "--hole-m2", "--collinear-tol-m"], [[]])
    return call_command("map build", argv, work, work / "out")


def _map_propose(seeds: Seeds, draw: Draw, work: Path) -> Outcome:
    argv = ["map", "propose", *_plan(seeds, draw, work), "-o", str(work / "out" / "p.geojson")]
    argv += _options(draw, ["--merge-m", "--min-stub-m", "--smooth-m", "--hole-m2"], [[]])
    return call_command("map propose", argv, work, work / "out")


def _commands() -> dict[str, Target]:
    return {
        "snap": _snap,
        "locate": _locate,
        "evaluate": _evaluate,
        "noise": _noise,
        "simulate": _simulate,
        "study": _study,
        "map check": _map_check,
        "map show": _map_show,
        "map build": _map_build,
        "map propose": _map_propose,
    }


def targets() -> dict[str, Target]:
    """Every reader and every command, by name."""
    return {**_readers(), **_commands()}


READERS = (
    "map (hallsnap JSON)", "map (GeoJSON)", "odometry CSV t,dm,dr", "odometry CSV t,x,y,theta",
    "ground truth (poses)", "TUM", "TUM (told by content)", "CARMEN", "CARMEN .gz", "CARMEN .bz2",
    "ROS 1 bag", "ROS 2 bag (sqlite3)", "ROS 2 bag (mcap)", "readings CSV", "snapped path",
    "occupancy grid", "walls", "points CSV", "points GeoJSON",
)  # fmt: skip
COMMANDS = (
    "snap",
    "locate",
    "evaluate",
    "noise",
    "simulate",
    "study",
    "map check",
    "map show",
    "map build",
    "map propose",
)


def run_one(target: str, seeds: Seeds, draw: Draw, scratch: Path) -> Outcome:
    """One input for ``target`` in a fresh folder under ``scratch`` (removed after)."""
    import shutil
    import tempfile

    work = Path(tempfile.mkdtemp(dir=scratch))
    try:
        return targets()[target](seeds, draw, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
