"""The ``hallsnap`` command line.

``hallsnap snap MAP ODOMETRY --start NODE`` snaps a log and writes its results into a
folder; ``hallsnap demo`` does the same on the bundled office floor and says whether it
found the known walk.  Errors in the input are one line on stderr and exit code 2; a
traceback only with ``--debug``.  Warnings are one line each on stderr, ``warning: ...``;
numpy's floating-point warnings only with ``--debug``.  Text from input files is printed
escaped (no line breaks or terminal codes) and cut to :data:`~hallsnap.errors.MAX_MESSAGE_CHARS`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

from hallsnap.cli.applies import settle
from hallsnap.cli.batch import run_batch_command
from hallsnap.cli.common import log_to_stderr
from hallsnap.cli.parser import _parser
from hallsnap.cli.snapping import _demo, _evaluate, _locate, _noise, _snap
from hallsnap.cli.studies import _simulate, _study
from hallsnap.cli.view import run_view
from hallsnap.errors import HallsnapError, one_line
from hallsnap.map_cli import run_map

__all__ = ["EXIT_BAD_INPUT", "EXIT_BROKEN_PIPE", "EXIT_INTERNAL", "main"]

EXIT_INTERNAL = 1  # a bug: please report it (map check: 3)
EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 128 + 13  # what a shell reports for a program killed by SIGPIPE
MAP_CHECK_INTERNAL = 3  # map check uses 1 for "problems found"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    0: done; 1: an internal error (a bug: please report it); 2: bad input or usage;
    3: the demo did not find its known walk; 4: a batch finished, but some logs failed.
    ``map check``: 0 clean, 1 problems found,
    2 bad input, 3 an internal error.  A closed pipe on stdout (``| head``) ends the
    run quietly with 141, as for other programs.
    """
    args = _parser().parse_args(argv)
    with log_to_stderr(debug=args.debug), _warnings_logged():
        try:
            return _run(args)
        except HallsnapError as err:
            if args.debug:
                raise
            _print_error(str(err))
            return EXIT_BAD_INPUT
        except BrokenPipeError:
            _silence_stdout()
            return EXIT_BROKEN_PIPE
        except Exception as err:
            if args.debug:
                raise
            _print_error(
                f"internal error: {type(err).__name__}: {err} (run with --debug for the traceback)"
            )
            map_check = args.command == "map" and args.map_command == "check"
            return MAP_CHECK_INTERNAL if map_check else EXIT_INTERNAL


def _run(args: Any) -> int:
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
    code = commands[args.command](args)
    sys.stdout.flush()  # a closed pipe shows here, not at exit
    return code


def _print_error(text: str) -> None:
    with contextlib.suppress(OSError):
        print(f"error: {one_line(text)}", file=sys.stderr)


def _silence_stdout() -> None:
    """After a broken pipe: send what is still buffered for stdout nowhere."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


@contextlib.contextmanager
def _warnings_logged() -> Iterator[None]:
    """Python warnings as log records, one line each in the one style.

    numpy's floating-point warnings (RuntimeWarning) go to the debug log.
    """
    log = logging.getLogger("hallsnap.cli")

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        if issubclass(category, RuntimeWarning):
            log.debug("%s: %s", category.__name__, message)
        else:
            log.warning("%s", message)

    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = show
        yield
