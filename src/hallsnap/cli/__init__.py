"""The ``hallsnap`` command line.

``hallsnap snap MAP ODOMETRY --start NODE`` snaps a log and writes its results into a
folder; ``hallsnap demo`` does the same on the bundled office floor and says whether it
found the known walk.  Errors in the input are one line on stderr and exit code 2; a
traceback only with ``--debug``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hallsnap.cli.applies import settle
from hallsnap.cli.batch import run_batch_command
from hallsnap.cli.common import log_to_stderr
from hallsnap.cli.parser import _parser
from hallsnap.cli.snapping import _demo, _evaluate, _locate, _noise, _snap
from hallsnap.cli.studies import _simulate, _study
from hallsnap.cli.view import run_view
from hallsnap.errors import HallsnapError
from hallsnap.map_cli import run_map

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    0: done; 1: an internal error (a bug: please report it); 2: bad input or usage;
    3: the demo did not find its known walk.
    """
    args = _parser().parse_args(argv)
    with log_to_stderr(debug=args.debug):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    """Run the parsed command: an error in the input is one line, exit code 2."""
    try:
        settle(args)
        commands = {
            "snap": _snap,
            "batch": run_batch_command,
            "locate": _locate,
            "demo": _demo,
            "noise": _noise,
            "evaluate": _evaluate,
            "simulate": _simulate,
            "study": _study,
            "map": run_map,
            "view": run_view,
        }
        return commands[args.command](args)
    except HallsnapError as err:
        if args.debug:
            raise
        print(f"error: {err}", file=sys.stderr)
        return 2
    except Exception as err:
        if args.debug:
            raise
        print(
            f"error: internal error: {type(err).__name__}: {err} "
            "(run with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1
