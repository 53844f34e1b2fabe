"""Output folders and their commit journal: a folder holds the old set or the new one, a
journal renames only this package's temporaries inside its own folder, one run owns a folder
with everything inside and above it, and a run leaves no lock or empty folder behind."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lizard_mj import outputs, ownership
from lizard_mj.errors import LizardInputError


def _staged(folder: Path, files: dict[str, str]) -> None:
    """Stage ``files`` and journal their commit as a run killed just after the journal would."""
    real = outputs.recover
    outputs.recover = lambda f: None  # the kill: the journal is on disk, nothing renamed yet
    try:
        s = outputs.OutputSet(folder)
        for name, text in files.items():
            s.write_text(name, text)
        s.commit(last=["a.json"])
    finally:
        outputs.recover = real


def _tree(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): p.read_text()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ownership.LOCK_NAME
    }


def test_a_journal_rolls_forward_from_any_working_directory(tmp_path, monkeypatch):
    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    work.mkdir()
    elsewhere.mkdir()
    monkeypatch.chdir(work)
    (work / "res").mkdir()
    (work / "res" / "a.json").write_text("old a")
    _staged(Path("res"), {"a.json": "new a", "sub/b.npz": "new b"})  # relative to work/
    doc = json.loads((work / "res" / outputs.JOURNAL_NAME).read_text())
    assert all(not os.path.isabs(n) for pair in doc["renames"] for n in pair)
    # a reader refuses the folder and renames nothing
    from lizard_mj.biomech.gait import GaitParams

    with pytest.raises(LizardInputError, match="did not finish"):
        GaitParams.from_json(work / "res" / "a.json")
    assert (work / "res" / "a.json").read_text() == "old a"
    monkeypatch.chdir(elsewhere)  # the next writer runs from another folder
    with ownership.owned_folder(work / "res"):
        pass
    assert _tree(work / "res") == {"a.json": "new a", "sub/b.npz": "new b"}


def test_a_copy_of_a_crashed_folder_is_rolled_forward_not_the_original(tmp_path):
    orig, copy = tmp_path / "orig", tmp_path / "copy"
    orig.mkdir()
    (orig / "a.json").write_text("old")
    _staged(orig, {"a.json": "new"})
    shutil.copytree(orig, copy)
    before = {p.name: p.read_text() for p in orig.iterdir()}
    outputs.recover(copy)
    assert _tree(copy) == {"a.json": "new"}
    assert {p.name: p.read_text() for p in orig.iterdir()} == before  # untouched


@pytest.mark.parametrize(
    "renames",
    [
        [["/etc/.tmp-1-passwd", "/tmp/x"]],
        [["../outside/.tmp-1-f", "../outside/f"]],
        [[".tmp-1-a.json", "b.json"]],  # not the temporary of that name
        [["notes.txt", "a.json"]],  # not a temporary of this package
        [["a/b/.tmp-1-c", "a/b/c"]],  # deeper than a result set goes
        "everything",
    ],
)
def test_a_journal_naming_anything_else_is_refused_and_renames_nothing(tmp_path, renames):
    folder, outside = tmp_path / "res", tmp_path / "outside"
    folder.mkdir()
    outside.mkdir()
    (outside / ".tmp-1-f").write_text("victim's temp")
    (folder / ".tmp-1-a.json").write_text("t")
    (folder / "notes.txt").write_text("n")
    doc = {"format": outputs.JOURNAL_FORMAT, "renames": renames}
    (folder / outputs.JOURNAL_NAME).write_text(json.dumps(doc))
    before = _tree(tmp_path)
    with pytest.raises(LizardInputError, match="not a commit journal of this package"):
        outputs.recover(folder)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("text", ["{oops", "[]", '{"renames": []}', "[" * 100000])
def test_a_malformed_journal_is_one_clear_error(tmp_path, text):
    (tmp_path / outputs.JOURNAL_NAME).write_text(text)
    with pytest.raises(LizardInputError, match="not a commit journal of this package"):
        with ownership.owned_folder(tmp_path):
            pass
    assert not (tmp_path / ownership.LOCK_NAME).exists()


_HOLD = """
import sys, time
from lizard_mj import ownership
with ownership.owned_folder(sys.argv[1]):
    print("held", flush=True)
    time.sleep(60)
"""


@pytest.fixture
def holder():
    """Start a process that owns a folder until the test ends."""
    procs = []

    def hold(folder: Path) -> subprocess.Popen:
        p = subprocess.Popen(
            [sys.executable, "-c", _HOLD, str(folder)], stdout=subprocess.PIPE, text=True
        )
        assert p.stdout.readline().strip() == "held"
        procs.append(p)
        return p

    yield hold
    for p in procs:
        p.kill()
        p.wait()


def test_a_folder_inside_or_above_a_held_one_is_refused(tmp_path, holder):
    top = tmp_path / "opt"
    (top / "gait").mkdir(parents=True)
    staged = top / "gait" / f"{outputs.TMP_PREFIX}999999-series.npz"
    p = holder(top)
    staged.write_text("a running search's staged file")
    with pytest.raises(LizardInputError, match=f"pid {p.pid}"):
        with ownership.owned_folder(top / "gait"):
            pass
    with pytest.raises(LizardInputError, match=f"pid {p.pid}"):
        with ownership.owned_file(top / "gait" / "run.mp4"):
            pass
    assert staged.exists()  # nothing of the holder's removed
    p.kill()
    p.wait()
    other = tmp_path / "other"
    q = holder(other / "gait")  # now the inner folder is held: the outer one is refused
    with pytest.raises(LizardInputError, match=f"pid {q.pid}"):
        with ownership.owned_folder(other):
            pass


def test_one_run_may_nest_its_own_outputs_and_leaves_no_lock(tmp_path):
    with (
        ownership.owned_folder(tmp_path / "out"),
        ownership.owned_folder(tmp_path / "out" / "docs"),
    ):
        with ownership.owned_file(tmp_path / "out" / "run.mp4"):
            assert (tmp_path / "out" / ownership.LOCK_NAME).exists()
    assert not list(tmp_path.rglob("*.lock"))


def test_a_failed_run_leaves_no_folder_it_made(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError), ownership.owned_folder(out):
        with outputs.OutputSet(out) as s:
            s.write_text("gait/gait.json", "x")
            raise RuntimeError("the disk filled")
    assert not (tmp_path / "a").exists()


def test_stale_temporaries_of_a_live_writer_stay(tmp_path):
    live = tmp_path / f"{outputs.TMP_PREFIX}{os.getppid()}-gait.json"
    dead = tmp_path / f"{outputs.TMP_PREFIX}{2**22 + 12345}-gait.json"
    for p in (live, dead):
        p.write_text("x")
    ownership.remove_stale(tmp_path)
    assert live.exists() and not dead.exists()


def test_a_new_commit_first_finishes_the_journal_a_killed_run_left(tmp_path):
    (tmp_path / "a.json").write_text("old a")
    _staged(tmp_path, {"a.json": "killed run's a", "b.npz": "killed run's b"})
    s = outputs.OutputSet(tmp_path)
    s.write_text("a.json", "new a")
    s.commit(last=["a.json"])
    assert _tree(tmp_path) == {"a.json": "new a", "b.npz": "killed run's b"}


def test_a_journal_whose_sub_folder_went_away_is_finished_for_the_rest(tmp_path):
    _staged(tmp_path, {"a.json": "new a", "gait/b.npz": "new b"})
    shutil.rmtree(tmp_path / "gait")  # the user removed it after the kill
    outputs.recover(tmp_path)
    assert _tree(tmp_path) == {"a.json": "new a"}
    assert not (tmp_path / outputs.JOURNAL_NAME).exists()


def test_a_swallowed_sigterm_still_stops_at_the_next_stop_check():
    """SIGTERM raised inside a library's bare ``except:`` (pycma has several) is not lost:
    the next stop check between batches raises it again."""
    from lizard_mj import interrupts

    interrupts.forget_termination()
    try:
        try:
            interrupts.on_sigterm(15, None)
        except:  # noqa: E722 - what a library may do with it
            pass
        with pytest.raises(interrupts.Terminated):
            interrupts.requested()
    finally:
        interrupts.forget_termination()
    assert interrupts.requested() is False
