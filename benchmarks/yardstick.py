"""Issue 17's yardstick in one command: check the re-marked maps, measure, write the tables.

Run from the repository root::

    python benchmarks/yardstick.py                     # as below, defaults
    python benchmarks/yardstick.py --walks 30 --jobs 2 --repeat 3

1. ``make_remarked.py --check``: the maps in ``benchmarks/data/remarked/`` are the ones
   ``remarked.py`` makes and pass ``hallsnap map check`` (stops here if not);
2. ``options_matrix.py --readme``: every documented option on aces, intel and fr079, on
   every marking of their maps (``--repeat`` runs per cell);
3. ``sim2_eval.py --readme``: simulated walks of both generators (``--walks`` per cell,
   ``--jobs`` processes).

Both tables are written into ``benchmarks/README.md`` between their markers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_remarked  # next to this script
import options_matrix
import sim2_eval


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", default="8", help="sim2_eval.py's walks per cell (default 8)")
    ap.add_argument("--jobs", default="1", help="sim2_eval.py's processes (default 1)")
    ap.add_argument("--repeat", default="1", help="options_matrix.py's runs per cell")
    args = ap.parse_args(argv)
    if make_remarked.main(["--check"]) != 0:
        print("the re-marked maps do not check out; nothing measured", file=sys.stderr)
        return 1
    matrix = options_matrix.main(["--readme", "--repeat", args.repeat])
    simulated = sim2_eval.main(["--readme", "--walks", args.walks, "--jobs", args.jobs])
    return max(matrix, simulated)


if __name__ == "__main__":
    sys.exit(main())
