"""How the command line reads its options: negative numbers, and old spellings.

- :class:`Parser` takes a value that starts with a minus and a digit for a value, never
  for an option: ``--start-pose -0.3,-0.1,-90`` and ``--heading -90`` (no option of
  hallsnap starts with a digit).
- :func:`add_old_spelling` keeps an option's old spelling working for a release, out of
  ``--help``, with a ``warning: ...`` that names the new one.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Sequence
from typing import Any

from hallsnap.cli.common import warn

__all__ = ["Parser", "add_old_spelling"]

# a minus, then a digit (or a point and a digit): -90, -0.3,-0.1,-90, -.5, -1e-3, -1:0:0.5
_NEGATIVE = re.compile(r"^-\.?\d")


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that reads ``-0.3,-0.1,-90`` as a value, not an option.

    ``argparse`` takes an argument for a negative number only if it is one number
    (``-90``); a list of them (``-0.3,-0.1,-90``) it takes for an unknown option, so the
    option before it "expected one argument".  Sub-parsers are made of the same class.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE


class _OldSpelling(argparse.Action):
    """Store the value as the new spelling does, and warn that the old one goes."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        self.new = kwargs.pop("new")
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        warn(f"{option_string} is deprecated and goes in the next release: use {self.new}")
        setattr(namespace, self.dest, values)


def add_old_spelling(
    parser: argparse.ArgumentParser,
    old: str,
    new: str,
    *,
    dest: str,
    choices: Sequence[str] | None = None,
    type: Callable[[str], Any] = str,
) -> None:
    """Accept ``old`` for the option ``new`` (same ``dest``), hidden from ``--help``.

    ``choices`` and ``type``: those of ``new``, so that the old spelling's value is
    checked and converted as the new one's is.
    """
    parser.add_argument(
        old,
        dest=dest,
        action=_OldSpelling,
        new=new,
        choices=choices,
        type=type,
        help=argparse.SUPPRESS,
        default=argparse.SUPPRESS,
    )
