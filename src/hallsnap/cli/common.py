"""What the commands share: argument types, the bundled maps, and small output helpers.

Every warning of the command line is one line on stderr, ``warning: ...``: the
commands' own through :func:`warn`, the library's log records (``logging``, logger
``hallsnap``) through the handler :func:`log_to_stderr` installs while a command runs.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import numpy as np

from hallsnap.errors import excerpt, one_line
from hallsnap.io.atomic import OutputSet
from hallsnap.io.maps import read_map
from hallsnap.io.text import MAX_COORDINATE_M
from hallsnap.map import HallwayMap
from hallsnap.parallel import Executor, Inline, dask_client, process_pool

DEMO_MISMATCH = 3
SOME_FAILED = 4  # hallsnap batch: it finished, but some logs failed (see batch.csv)


BUNDLED = ("office", "grid8", "corridors")
SAVE_AS = {"tum": "path.tum", "gpkg": "path.gpkg", "ros1": "path.bag", "ros2": "path.mcap"}
BUILT_MAP = "built_map.json"  # snap --build-map: the map made from the grid, in --out


NOISE_OPTIONS = (
    ("motion-scale", 1.0, "logged motion per true metre"),
    ("turn-scale-left", 1.0, "logged rotation per true radian, left turns"),
    ("turn-scale-right", 1.0, "logged rotation per true radian, right turns"),
    ("gyro-bias", 0.0, "rotation added every second, radians per second"),
    ("motion-noise", 0.0, "per-sample motion noise, a fraction"),
    ("rotation-noise", 0.0, "per-sample rotation noise, radians"),
    ("wobble", 0.0, "amplitude of a slow heading sway, radians"),
    ("stop-probability", 0.0, "chance of a 5 s stop halfway along each hallway, a fraction"),
)


AUTO = "auto"


def _number(text: str, what: str = "a number") -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {excerpt(text)}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected {what} (finite), got {excerpt(text)}")
    return value


def _degrees(text: str) -> float:
    value = _number(text, "degrees")
    if abs(value) > MAX_DEGREES:
        raise argparse.ArgumentTypeError(
            f"expected degrees within +-{MAX_DEGREES:g}, got {excerpt(text)}"
        )
    return value


MAX_DEGREES = 360.0  # a heading or pose angle: one full turn either way


def _comma_numbers(text: str, count: int, what: str) -> tuple[float, ...]:
    """``count`` finite numbers separated by commas, or an error naming ``what``."""
    try:
        values = tuple(float(p) for p in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not np.isfinite(values).all():
        raise argparse.ArgumentTypeError(f"expected {what}, got {excerpt(text)}")
    if max(abs(v) for v in values) > MAX_COORDINATE_M:
        raise argparse.ArgumentTypeError(
            f"expected {what} within +-{MAX_COORDINATE_M:g}, got {excerpt(text)}"
        )
    return values


def _pose(text: str) -> tuple[float, float, float]:
    x, y, deg = _comma_numbers(text, 3, "X,Y,DEG (three numbers)")
    if abs(deg) > MAX_DEGREES:
        raise argparse.ArgumentTypeError(
            f"expected X,Y,DEG with DEG within +-{MAX_DEGREES:g}, got {excerpt(text)}"
        )
    return x, y, deg


def _two_numbers(text: str) -> tuple[float, float]:
    a, b = _comma_numbers(text, 2, "two numbers A,B")
    return a, b


def _frames(text: str) -> tuple[str, str]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(
            f"expected PARENT,CHILD (two frame names), got {excerpt(text)}"
        )
    return parts[0], parts[1]


def _bounded(
    low: float, high: float, *, low_open: bool = False, high_open: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite number from ``low`` to ``high`` (either end excluded)."""
    if low == 0 and low_open:
        floor = "a positive number"
    else:
        floor = f"a number {'>' if low_open else '>='} {low:g}"
    ceiling = f"a number {'<' if high_open else '<='} {high:g}"

    def parse(text: str) -> float:
        value = _number(text)
        if value < low or (low_open and value == low):
            raise argparse.ArgumentTypeError(f"expected {floor}, got {excerpt(text)}")
        if value > high or (high_open and value == high):
            raise argparse.ArgumentTypeError(f"expected {ceiling}, got {excerpt(text)}")
        return value

    return parse


def _whole(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number from ``low`` to ``high``."""

    def parse(text: str) -> int:
        value = _count(text) if low >= 0 else _integer(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"expected a whole number from {low:,} to {high:,}, got {excerpt(text)}"
            )
        return value

    return parse


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {excerpt(text)}") from None


def _tolerance(text: str) -> float:
    value = _degrees(text)
    if not 0 <= value < 90:
        raise argparse.ArgumentTypeError(f"expected degrees in [0, 90), got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {excerpt(text)}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {excerpt(text)}")
    return value


def _at_least_one(text: str) -> int:
    value = _count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _map_file(text: str | Path) -> Path:
    """The file of a map given by path, or by a bundled map's name (its file in the package).

    ``summary.json`` records it, so that ``locate`` and ``view`` find the map again.
    """
    name = str(text)
    if name in BUNDLED and not Path(name).exists():
        return Path(str(resources.files("hallsnap") / "data" / f"{name}.json"))
    return Path(name)


def _load_map(text: str | Path) -> HallwayMap:
    """A map file, or one of the bundled maps by name."""
    return read_map(_map_file(text))


def _outputs(
    args: argparse.Namespace,
    folder: Path,
    owns: Sequence[str],
    inputs: Sequence[Path | str | None],
) -> OutputSet:
    """The output folder of a command: ``owns`` its names, refusing to overwrite ``inputs``."""
    files = [Path(p) for p in inputs if p is not None and Path(p).exists()]
    return OutputSet(folder, owns=owns, inputs=files, force=bool(getattr(args, "force", False)))


def _wrote(files: OutputSet) -> str:
    return f"wrote {', '.join(sorted(p.name for p in files.written))} in {files.folder}/"


def warn(message: str) -> None:
    """Say ``message`` on stderr as every warning of the command line is: ``warning: ...``."""
    print(f"warning: {one_line(message)}", file=sys.stderr)


class _Formatter(logging.Formatter):
    """A log record as :func:`warn` says it: ``warning: message`` (``debug: ...``, ...)."""

    def format(self, record: logging.LogRecord) -> str:
        return f"{record.levelname.lower()}: {one_line(record.getMessage())}"


@contextmanager
def log_to_stderr(*, debug: bool) -> Iterator[None]:
    """While the block runs, hallsnap's log records go to stderr (debug ones with ``debug``).

    The handler is on the ``hallsnap`` logger only and is removed afterwards, so that
    ``main`` called from Python leaves the logging set-up as it found it.
    """
    log = logging.getLogger("hallsnap")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter())
    level = log.level
    log.setLevel(logging.DEBUG if debug else logging.WARNING)
    log.addHandler(handler)
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(level)


@contextmanager
def _executor(args: argparse.Namespace, workers: int) -> Iterator[Executor]:
    """Where the jobs run: a Dask cluster, a process pool, or this process.

    A cluster with ``--scheduler`` or ``--dask``; else a pool of ``workers`` processes,
    or, for one worker, this process itself.
    """
    if args.scheduler is not None or args.dask:
        _quiet_dask(args.debug)
        client = dask_client(args.scheduler, workers=workers)
        try:
            yield client
        finally:
            client.close()
    elif workers == 1:
        yield Inline()
    else:
        pool = process_pool(workers)
        try:
            yield pool
        finally:  # after Ctrl-C, drop the jobs not started rather than run them
            pool.shutdown(cancel_futures=True)


def _quiet_dask(debug: bool) -> None:
    """Dask distributed logs a cluster's every step at INFO: warnings only, but with --debug."""
    if importlib.util.find_spec("distributed") is None:
        return  # dask_client says what to install
    import distributed  # noqa: F401 - it sets its loggers' levels when imported

    logging.getLogger("distributed").setLevel(logging.DEBUG if debug else logging.WARNING)


def _plots_available() -> bool:
    if importlib.util.find_spec("matplotlib") is not None:
        return True
    warn("no evaluation.png: it needs matplotlib: pip install 'hallsnap[plot]'")
    return False
