"""Fuzzing: every reader and every command keeps the contract on mutated bundled files.

A few hundred inputs on every run (``pytest``); thousands with ``pytest -m fuzz``.  The
contract (``contract.py``): a result or a clean error, nothing else; within
``TIME_BUDGET_S`` each; after a failure nothing left and the folder as before; after a
success, strict JSON and finite numbers.  Hypothesis draws the mutations, derandomised
(the same inputs every run); the figures of a long run are in ``benchmarks/README.md``
(``python benchmarks/fuzz_contract.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))

import contract  # beside this file, not a package

pytest.importorskip("matplotlib")

READER_EXAMPLES = 15  # per reader, every run: 19 readers
COMMAND_EXAMPLES = 12  # per command, every run: 10 commands (noise, show: a picture each)
LONG_EXAMPLES = 200  # per target with -m fuzz: 5,800 inputs
MEMORY_BUDGET_MB = 4000  # the test process's peak, whatever the inputs


def fuzz_settings(examples: int) -> settings:
    return settings(
        max_examples=examples,
        deadline=None,  # the contract's own time budget catches hangs
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


@pytest.fixture(scope="session")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> contract.Seeds:
    return contract.Seeds.make(tmp_path_factory.mktemp("fuzz-seeds"))


@pytest.fixture(scope="session")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def check(target: str, seeds: contract.Seeds, data: st.DataObject, scratch: Path) -> None:
    outcome = contract.run_one(target, seeds, contract.HypothesisDraw(data), scratch)
    assert outcome.kept, f"{outcome.kind}: {outcome.detail}"
    assert contract.peak_rss_mb() < MEMORY_BUDGET_MB


@pytest.mark.parametrize("target", contract.READERS)
@fuzz_settings(READER_EXAMPLES)
@given(data=st.data())
def test_a_reader_keeps_the_contract(
    target: str, seeds: contract.Seeds, scratch: Path, data: st.DataObject
) -> None:
    check(target, seeds, data, scratch)


@pytest.mark.parametrize("target", contract.COMMANDS)
@fuzz_settings(COMMAND_EXAMPLES)
@given(data=st.data())
def test_a_command_keeps_the_contract(
    target: str, seeds: contract.Seeds, scratch: Path, data: st.DataObject
) -> None:
    check(target, seeds, data, scratch)


@pytest.mark.fuzz
@pytest.mark.parametrize("target", [*contract.READERS, *contract.COMMANDS])
@fuzz_settings(LONG_EXAMPLES)
@given(data=st.data())
def test_long_fuzz(target: str, seeds: contract.Seeds, scratch: Path, data: st.DataObject) -> None:
    check(target, seeds, data, scratch)


def test_the_seeds_themselves_are_read(seeds: contract.Seeds, scratch: Path) -> None:
    """Unmutated, every file is read: the mutations start from valid files."""
    from hallsnap.floorplan import read_occupancy, read_points, read_walls
    from hallsnap.io import read_map, read_odometry, read_poses
    from hallsnap.io.readings import read_readings_csv
    from hallsnap.io.results import read_path

    for name in ("map.json", "map.geojson", "grid8.json"):
        assert len(read_map(seeds.write(name, where=scratch))) > 1
    logs = ["odometry.csv", "poses.csv", "odometry.tum", "robot.log", "robot.log.gz"]
    logs += ["robot.clf.bz2"] + [n for n in seeds.files if n.startswith("odometry.")]
    for name in logs:
        assert len(read_odometry(seeds.write(name, where=scratch))) > 100, name
    assert len(read_poses(seeds.write("truth.csv", where=scratch))) > 100
    assert len(read_readings_csv(seeds.write("readings.csv", where=scratch))) > 10
    for name in ("path.csv", "path.geojson", "grid.yaml", "grid.pgm"):
        seeds.write(name, where=scratch)
    assert len(read_path(scratch / "path.csv").t) > 100
    assert read_occupancy(scratch / "grid.yaml").free.any()
    assert read_walls(seeds.write("walls.geojson", where=scratch)).segments.shape[0] == 5
    for name in ("points.csv", "points.geojson"):
        assert len(read_points(seeds.write(name, where=scratch))) == 4
