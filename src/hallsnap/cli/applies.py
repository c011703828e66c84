"""Which options have a use in which mode: one table, so that none is silently ignored.

Each option of :data:`TABLE` is parsed with the default ``None`` (unset), so that an
option given is told from one left out even when given its default value.  Before a
command runs, :func:`settle` refuses every option given where it has no use, in one
line that says what it needs, then fills in the defaults.  The search's options
come and go with the search: an option's entry here is its whole rule.

An entry's ``needs`` is a list of alternatives that must all hold, in order (the first
that fails is the one the message names); each is met by any one of its needs
(:class:`Need`): ``--beam-width`` needs the plain snap (not ``--excursions``), and
``--method beam`` or ``--alternatives N``; ``--geo-rotation`` needs ``--geo-origin`` or
``--geo-crs``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

from hallsnap.errors import HallsnapError

__all__ = ["TABLE", "Need", "Use", "given_needing", "settle"]

BEAM_WIDTH = 5  # --beam-width's default: the paper's "set of 5 unique guesses"
WINDOW_S = 1.5  # --window's default: the paper's 30 frames at 20 Hz


@dataclass(frozen=True, slots=True)
class Need:
    """A condition an option needs: what it is called, and what stands in its way.

    ``now`` gives the option in the way as given (``--method greedy``), for the message;
    None where the condition is an option left out (``--value``).
    """

    text: str
    holds: Callable[[argparse.Namespace], bool]
    now: Callable[[argparse.Namespace], str | None]


@dataclass(frozen=True, slots=True)
class Use:
    """An option's attribute, its default, and what it needs to have a use."""

    dest: str
    default: object
    needs: tuple[tuple[Need, ...], ...] = ()


def _method(name: str) -> Need:
    return Need(f"--method {name}", lambda a: a.method == name, lambda a: f"--method {a.method}")


def _given(option: str, dest: str, metavar: str) -> Need:
    return Need(f"{option} {metavar}", lambda a: _set(a, dest), lambda a: None)


def _set(args: argparse.Namespace, dest: str) -> bool:
    value = getattr(args, dest, None)
    return value is not None and value is not False


PLAIN = Need(
    "the plain snap (not --excursions)",
    lambda a: a.excursions != "on",
    lambda a: "--excursions",
)
BEAM, GLOBAL = _method("beam"), _method("global")
ALTERNATIVES = _given("--alternatives", "alternatives", "N")
READINGS = _given("--readings", "readings", "CSV")
VALUE = _given("--value", "value", "COLUMN")
ODOMETRY = _given("--odometry", "odometry", "FILE")
GEO_ORIGIN = _given("--geo-origin", "geo_origin", "LAT,LON")
GEO_CRS = _given("--geo-crs", "geo_crs", "CRS")
TUM_OUT = Need("--save-as tum", lambda a: "tum" in a.save_as, lambda a: None)

# the placement of the GIS outputs (cli/interop.py), on snap and locate alike
PLACEMENT = {
    "--geo-offset": Use("geo_offset", None, ((GEO_CRS,),)),
    "--geo-rotation": Use("geo_rotation", None, ((GEO_ORIGIN, GEO_CRS),)),
}

SNAP = {
    "--beam-width": Use("beam_width", BEAM_WIDTH, ((PLAIN,), (BEAM, ALTERNATIVES))),
    "--turnarounds": Use("turnarounds", 0.0, ((BEAM, GLOBAL),)),
    "--alternatives": Use("alternatives", 0, ((PLAIN,),)),
    "--calibrate": Use("calibrate", False, ((PLAIN,),)),
    "--metric": Use("metric", None, ((PLAIN,),)),
    "--window": Use("window", WINDOW_S, ((PLAIN,),)),
    "--min-turn": Use("min_turn", None, ((PLAIN,),)),
    "--min-length": Use("min_length", None, ((PLAIN,),)),
    "--time-column": Use("time_column", "t", ((READINGS,),)),
    "--value": Use("value", None, ((READINGS,),)),
    "--units": Use("units", None, ((VALUE,),)),
    "--at-times": Use("at_times", None, ((TUM_OUT,),)),
    **PLACEMENT,
}

TABLE: dict[str, dict[str, Use]] = {
    "snap": SNAP,
    "locate": {"--units": Use("units", None, ((VALUE,),)), **PLACEMENT},
    # a batch's logs bring their own readings (a manifest's column): no --readings here
    "batch": {
        **{k: v for k, v in SNAP.items() if k not in ("--time-column", "--value", "--at-times")},
        "--time-column": Use("time_column", "t"),
        "--value": Use("value", None),
    },
    "evaluate": {
        "--format": Use("format", None, ((ODOMETRY,),)),
        "--topic": Use("topic", None, ((ODOMETRY,),)),
        "--tf-frames": Use("tf_frames", None, ((ODOMETRY,),)),
    },
}


def settle(args: argparse.Namespace) -> None:
    """Refuse the options of ``args.command`` given where they have no use; fill defaults.

    ``args.given_options`` is set to the options of the table that were given.

    Raises
    ------
    HallsnapError
        The first option given without a use: ``--turnarounds: not with --method
        greedy; it needs --method beam or --method global``, ``--units: it needs
        --value COLUMN``.
    """
    table = TABLE.get(args.command, {})
    given = tuple(option for option, use in table.items() if _set(args, use.dest))
    for option in given:
        for alternatives in table[option].needs:
            if not any(need.holds(args) for need in alternatives):
                raise HallsnapError(_refusal(option, alternatives, args))
    for use in table.values():
        if getattr(args, use.dest, None) is None:
            setattr(args, use.dest, use.default)
    args.given_options = given


def _refusal(option: str, alternatives: tuple[Need, ...], args: argparse.Namespace) -> str:
    """``--option: not with <what is in the way>; it needs <one of the needs>``."""
    now = [text for need in alternatives if (text := need.now(args)) is not None]
    needed = " or ".join(need.text for need in alternatives)
    in_the_way = f"not with {', '.join(dict.fromkeys(now))}; " if now else ""
    return f"{option}: {in_the_way}it needs {needed}"


def given_needing(args: argparse.Namespace, need: Need) -> list[str]:
    """The options given (see :func:`settle`) that need ``need`` among their conditions."""
    table = TABLE.get(args.command, {})
    return [
        option
        for option in getattr(args, "given_options", ())
        if any(need in alternatives for alternatives in table[option].needs)
    ]
