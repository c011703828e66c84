"""The README's evo line, end to end: hallsnap snap writes path.tum, evo_ape scores it.

evo (``evo_ape``, the test extra) runs as a user runs it, as a command; its median must be
the median ``hallsnap evaluate`` reports for the same snap, within 1 cm.  evo writes its
settings into ``~/.evo``, so it runs with a home of its own in the test's folder.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hallsnap.cli import main
from hallsnap.io import read_poses_tum
from hallsnap.io.tum import write_poses_tum

pytest.importorskip("evo")

ROOT = Path(__file__).resolve().parents[2]
ACES = ROOT / "tests" / "data" / "aces"
EVO_APE = Path(sys.executable).with_name("evo_ape")


def evo_ape(tmp_path: Path, truth: Path, estimate: Path) -> dict[str, float]:
    """evo_ape's statistics for ``evo_ape tum TRUTH ESTIMATE`` with its defaults."""
    results = tmp_path / "ape.zip"
    env = {**os.environ, "HOME": str(tmp_path), "MPLBACKEND": "Agg"}
    subprocess.run(
        [str(EVO_APE), "tum", str(truth), str(estimate), "--save_results", str(results)],
        check=True,
        capture_output=True,
        env=env,
        timeout=300,
    )
    with zipfile.ZipFile(results) as z:
        stats: dict[str, float] = json.loads(z.read("stats.json"))
    return stats


@pytest.fixture(scope="module")
def aces_snap(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The ACES example's command (examples/aces/README.md), path.tum at the truth's stamps."""
    folder = tmp_path_factory.mktemp("aces")
    truth = folder / "groundtruth.tum"
    gt = np.loadtxt(ACES / "groundtruth.csv", delimiter=",", skiprows=1)
    write_poses_tum(truth, *gt.T)
    out = folder / "out"
    argv = ["snap", str(ROOT / "examples" / "aces" / "map.json"), str(ACES / "odometry.csv")]
    argv += ["--start-pose", "0.897,-0.181,-26.01", "--save-as", "tum"]
    argv += ["--at-times", str(truth), "--no-plot", "--out", str(out)]
    assert main(argv) == 0
    return truth, out


def test_path_tum_has_a_pose_at_every_stamp_of_the_truth(aces_snap: tuple[Path, Path]) -> None:
    truth, out = aces_snap
    ours, theirs = read_poses_tum(out / "path.tum"), read_poses_tum(truth)
    np.testing.assert_array_equal(ours.t, theirs.t)


def test_evo_ape_gives_the_median_hallsnap_evaluate_gives(
    aces_snap: tuple[Path, Path], tmp_path: Path
) -> None:
    truth, out = aces_snap
    assert main(["evaluate", str(out / "path.csv"), str(truth), "--out", str(tmp_path)]) == 0
    ours = json.loads((tmp_path / "evaluation.json").read_text())["snapped"]
    assert ours["coverage"] == 1.0
    stats = evo_ape(tmp_path, truth, out / "path.tum")
    assert stats["median"] == pytest.approx(ours["median_m"], abs=0.01)
    assert stats["max"] < 5.0  # every pose was matched: none left at an odd distance


def test_at_times_needs_the_tum_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["snap", str(ROOT / "examples" / "aces" / "map.json"), str(ACES / "odometry.csv")]
    argv += ["--start-pose", "0.897,-0.181,-26.01", "--at-times", str(ACES / "groundtruth.csv")]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == "error: --at-times: it needs --save-as tum\n"
    assert not (tmp_path / "o").exists()
