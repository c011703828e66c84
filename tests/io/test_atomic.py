"""The output folder: a run owns only what it writes, one run at a time, all or nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hallsnap.errors import InputFileError
from hallsnap.io import atomic
from hallsnap.io import publish as publishing
from hallsnap.io.atomic import (
    MANIFEST_NAME,
    FolderBusyError,
    OutputConflictError,
    OutputSet,
    check_not_input,
    check_readable,
    open_atomic,
)


def publish(folder: Path, files: dict[str, str], **kwargs: object) -> OutputSet:
    with OutputSet(folder, **kwargs) as out:  # type: ignore[arg-type]
        for name, text in files.items():
            out.path(name).write_text(text)
    return out


def fail_while_writing(out: Path) -> None:
    with OutputSet(out, owns=["x.txt"]) as files:
        files.path("x.txt").write_text("half")
        raise ValueError("boom")


def fail_while_writing_one(target: Path) -> None:
    with open_atomic(target) as f:
        f.write(b"half")
        raise ValueError("boom")


def listing(folder: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in folder.iterdir() if p.is_file() and p.name[0] != "."}


def siblings(folder: Path) -> list[str]:
    """Everything beside and inside ``folder`` that is hidden staging."""
    names = [p.name for p in folder.parent.iterdir() if atomic.STAGE_MARK in p.name]
    if folder.is_dir():
        names += [p.name for p in folder.iterdir() if atomic.STAGE_MARK in p.name]
    return names


def test_a_new_folder_gets_the_files_and_a_manifest(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b"
    publish(out, {"x.txt": "1", "y.txt": "2"}, owns=["x.txt", "y.txt"])
    assert listing(out) == {"x.txt": "1", "y.txt": "2"}
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert sorted(manifest["files"]) == ["x.txt", "y.txt"]
    assert manifest["files"]["x.txt"]["bytes"] == 1
    assert not siblings(out)


def test_a_second_run_replaces_its_own_files_and_removes_its_stale_ones(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "old", "y.txt": "old"}, owns=["x.txt", "y.txt"])
    publish(out, {"x.txt": "new"}, owns=["x.txt", "y.txt"])
    assert listing(out) == {"x.txt": "new"}
    assert sorted(json.loads((out / MANIFEST_NAME).read_text())["files"]) == ["x.txt"]


def test_an_owned_folder_is_exchanged_whole(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "old"}, owns=["x.txt"])
    before = out.stat().st_ino
    publish(out, {"x.txt": "new"}, owns=["x.txt"])
    assert out.stat().st_ino != before  # a new folder took the old one's place at once
    assert listing(out) == {"x.txt": "new"}
    assert not siblings(out)


def test_files_of_other_runs_outside_the_scope_are_kept(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"summary.json": "{}", "path.csv": "t"}, owns=["summary.json", "path.csv"])
    publish(out, {"readings.csv": "r"}, owns=["readings.csv", "values.png"])
    assert listing(out) == {"summary.json": "{}", "path.csv": "t", "readings.csv": "r"}
    manifest = json.loads((out / MANIFEST_NAME).read_text())["files"]
    assert sorted(manifest) == ["path.csv", "readings.csv", "summary.json"]
    # and they stay hallsnap's: the next snap may replace them
    publish(out, {"summary.json": "{1}"}, owns=["summary.json", "path.csv"])
    assert listing(out) == {"summary.json": "{1}", "readings.csv": "r"}


def test_someone_elses_file_of_an_output_name_is_refused_before_any_work(tmp_path: Path) -> None:
    (tmp_path / "values.png").write_text("mine")
    with pytest.raises(OutputConflictError, match=r"holds values.png, not written by hallsnap"):
        OutputSet(tmp_path, owns=["values.png", "x.txt"]).__enter__()
    assert (tmp_path / "values.png").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["values.png"]


def test_a_file_changed_since_hallsnap_wrote_it_is_not_its_any_more(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "hallsnap's"}, owns=["x.txt"])
    (out / "x.txt").write_text("edited by hand")
    with pytest.raises(OutputConflictError, match="changed since"):
        publish(out, {"x.txt": "new"}, owns=["x.txt"])
    assert (out / "x.txt").read_text() == "edited by hand"


def test_a_copied_folder_is_still_hallsnaps(tmp_path: Path) -> None:
    import shutil

    publish(tmp_path / "a", {"x.txt": "1"}, owns=["x.txt"])
    shutil.copytree(tmp_path / "a", tmp_path / "b")  # new inodes and times: by content
    publish(tmp_path / "b", {"x.txt": "2"}, owns=["x.txt"])
    assert listing(tmp_path / "b") == {"x.txt": "2"}


def test_force_replaces_and_removes_such_files(tmp_path: Path) -> None:
    (tmp_path / "x.txt").write_text("mine")
    (tmp_path / "y.txt").write_text("mine too")
    (tmp_path / "other.txt").write_text("kept")
    publish(tmp_path, {"x.txt": "new"}, owns=["x.txt", "y.txt"], force=True)
    assert listing(tmp_path) == {"x.txt": "new", "other.txt": "kept"}


def test_a_shared_folder_keeps_every_other_file(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("keep")
    (tmp_path / "sub").mkdir()
    publish(tmp_path, {"x.txt": "1"}, owns=["x.txt", "y.txt"])
    publish(tmp_path, {"y.txt": "2"}, owns=["x.txt", "y.txt"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [MANIFEST_NAME, "notes.txt", "sub", "y.txt"]
    assert (tmp_path / "notes.txt").read_text() == "keep"


def test_an_input_is_never_overwritten(tmp_path: Path) -> None:
    readings = tmp_path / "readings.csv"
    readings.write_text("t\n1\n")
    with pytest.raises(OutputConflictError, match="is an input of this run"):
        OutputSet(tmp_path, owns=["readings.csv"], inputs=[readings]).__enter__()
    # not even one hallsnap wrote itself
    publish(tmp_path / "out", {"readings.csv": "a"}, owns=["readings.csv"])
    again = tmp_path / "out" / "readings.csv"
    with pytest.raises(OutputConflictError, match="would be overwritten"):
        OutputSet(tmp_path / "out", owns=["readings.csv"], inputs=[again]).__enter__()
    assert readings.read_text() == "t\n1\n"


def test_a_failed_run_leaves_the_old_result_and_no_staging(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "old"}, owns=["x.txt"])
    with pytest.raises(ValueError, match="boom"):
        fail_while_writing(out)
    assert listing(out) == {"x.txt": "old"}
    assert not siblings(out)


def test_a_failed_first_run_leaves_no_folder(tmp_path: Path) -> None:
    out = tmp_path / "new" / "out"
    with pytest.raises(ValueError, match="boom"):
        fail_while_writing(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_second_run_into_a_busy_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with OutputSet(out, owns=["x.txt"]) as first:
        with pytest.raises(FolderBusyError, match="another hallsnap run is writing there"):
            OutputSet(out, owns=["x.txt"]).__enter__()
        first.path("x.txt").write_text("1")
    publish(out, {"x.txt": "2"}, owns=["x.txt"])  # free again
    assert listing(out) == {"x.txt": "2"}


def test_a_run_killed_among_its_renames_is_finished_by_the_next(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "mine.txt").write_text("keep")  # a shared folder: files renamed one by one
    publish(tmp_path, {"a.txt": "old", "b.txt": "old"}, owns=["a.txt", "b.txt"])
    real = Path.replace
    moved = []

    def die_after_one(self: Path, target: Path) -> Path:
        if atomic.STAGE_MARK in str(self) and self.parent != target.parent and moved:
            raise KeyboardInterrupt  # a kill, as far as this run is concerned
        moved.append(self.name)
        return real(self, target)

    monkeypatch.setattr(Path, "replace", die_after_one)
    with pytest.raises(KeyboardInterrupt):
        publish(tmp_path, {"a.txt": "new", "b.txt": "new"}, owns=["a.txt", "b.txt"])
    monkeypatch.setattr(Path, "replace", real)
    assert listing(tmp_path) != {"a.txt": "new", "b.txt": "new", "mine.txt": "keep"}
    with OutputSet(tmp_path, owns=["c.txt"]):  # any next run finishes the publishing first
        assert listing(tmp_path) == {"a.txt": "new", "b.txt": "new", "mine.txt": "keep"}
    assert not siblings(tmp_path)


def test_staging_left_by_a_killed_run_is_removed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "1"}, owns=["x.txt"])
    stale = [tmp_path / f".out{atomic.STAGE_MARK}dead", out / f"{atomic.STAGE_MARK}dead"]
    for s in stale:
        s.mkdir()
        (s / "x.txt").write_text("6 MB of a report")
    publish(out, {"x.txt": "2"}, owns=["x.txt"])
    assert not any(s.exists() for s in stale)


def test_a_directory_where_an_output_goes_is_refused_up_front(tmp_path: Path) -> None:
    out = tmp_path / "out"
    publish(out, {"x.txt": "1"}, owns=["x.txt", "y.txt"])
    (out / "y.txt").mkdir()
    with pytest.raises(OutputConflictError, match=r"holds y.txt"):
        publish(out, {"x.txt": "2", "y.txt": "2"}, owns=["x.txt", "y.txt"])
    assert (out / "y.txt").is_dir()
    assert (out / "x.txt").read_text() == "1"


def test_a_name_too_long_is_bad_input(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"is 300 bytes long; file systems take at most 255"):
        OutputSet(tmp_path / ("x" * 300)).__enter__()


def test_an_output_folder_that_is_a_file_is_bad_input(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputFileError, match="expected an output directory, got a file"):
        OutputSet(tmp_path / "f").__enter__()


def test_a_run_in_the_working_directory_does_not_swap_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    before = tmp_path.stat().st_ino
    publish(Path(), {"x.txt": "1"}, owns=["x.txt"])
    publish(Path(), {"x.txt": "2"}, owns=["x.txt"])
    assert tmp_path.stat().st_ino == before
    assert listing(tmp_path) == {"x.txt": "2"}


def test_without_the_exchange_files_go_one_by_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(publishing, "exchange", lambda a, b: False)
    out = tmp_path / "out"
    publish(out, {"x.txt": "1", "y.txt": "1"}, owns=["x.txt", "y.txt"])
    publish(out, {"x.txt": "2"}, owns=["x.txt", "y.txt"])
    assert listing(out) == {"x.txt": "2"}
    assert not siblings(out)


def test_two_processes_one_folder(tmp_path: Path) -> None:
    """Two runs started together: one publishes, the other is refused; never a mix."""
    script = (
        "import sys, time\n"
        "from hallsnap.io.atomic import OutputSet\n"
        "with OutputSet(sys.argv[1], owns=['a.txt', 'b.txt']) as out:\n"
        "    out.path('a.txt').write_text(sys.argv[2])\n"
        "    time.sleep(0.5)\n"
        "    out.path('b.txt').write_text(sys.argv[2])\n"
    )
    out = tmp_path / "out"
    runs = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(out), tag], stderr=subprocess.PIPE, text=True
        )
        for tag in ("one", "two")
    ]
    done = [(r.returncode, r.communicate(timeout=60)[1]) for r in runs]
    done = [(r.returncode, err) for r, (_, err) in zip(runs, done, strict=True)]
    codes = sorted(c for c, _ in done)
    assert codes == [0, 1], done
    assert any("another hallsnap run is writing there" in err for _, err in done)
    files = listing(out)
    assert files["a.txt"] == files["b.txt"] in ("one", "two")


def test_check_readable_refuses_special_files_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    start = time.perf_counter()
    with pytest.raises(InputFileError, match=r"expected a map file, got a FIFO"):
        check_readable(fifo, "map")
    assert time.perf_counter() - start < 5
    with pytest.raises(InputFileError, match="got a character device"):
        check_readable("/dev/zero", "odometry")


def test_check_readable_caps_the_size(tmp_path: Path) -> None:
    p = tmp_path / "big.json"
    p.write_bytes(b" " * 2000)
    with pytest.raises(InputFileError, match="of at most 1000 bytes, got 2000 bytes"):
        check_readable(p, "map", max_bytes=1000)


def test_open_atomic_makes_the_folder_and_leaves_nothing_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "new" / "pic.png"
    with pytest.raises(ValueError, match="boom"):
        fail_while_writing_one(target)
    assert not (tmp_path / "new").exists()
    with open_atomic(target) as f:
        f.write(b"whole")
    assert target.read_bytes() == b"whole"
    assert [p.name for p in target.parent.iterdir()] == ["pic.png"]


def test_open_atomic_removes_temporaries_of_killed_writers(tmp_path: Path) -> None:
    stale = tmp_path / f".map.json.abc{atomic.TEMP_MARK}"
    stale.write_text("{")
    with open_atomic(tmp_path / "map.json") as f:
        f.write(b"{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.json"]


def test_check_not_input(tmp_path: Path) -> None:
    p = tmp_path / "points.csv"
    p.write_text("id,x,y\n")
    with pytest.raises(OutputConflictError, match="is an input"):
        check_not_input(tmp_path / "." / "points.csv", [None, p])
    check_not_input(p, [p], force=True)
    check_not_input(tmp_path / "map.json", [p])
