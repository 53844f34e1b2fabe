"""Faults, not inputs: kills mid-write, two runs into one folder or a folder inside it,
Ctrl-C and SIGTERM in a search, workers that outlive their parent. A folder holds the old
result set or the new one, never a mix; finished work is never lost (sweeps:
tests/test_sweep_faults.py)."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from faults_helpers import cli as _cli
from faults_helpers import hashes as _hashes
from faults_helpers import interrupt_when as _interrupt_when
from faults_helpers import start, start_until
from faults_helpers import tree_bytes as _bytes

from lizard_mj import outputs, ownership

pytestmark = pytest.mark.slow

GAIT_SET = ("gait.json", "series.npz", "fig12_tiptoe.png", "torques.png")


#: Run the CLI in a child that SIGKILLs itself just before its k-th os.replace: a kill at
#: each step of a commit (the journal, then each file, the describing JSON last).
_KILL_AT_REPLACE = """
import os, signal, sys
k = int(sys.argv[1]); n = [0]
real = os.replace
def replace(a, b):
    n[0] += 1
    if n[0] == k:
        os.kill(os.getpid(), signal.SIGKILL)
    return real(a, b)
os.replace = replace
from lizard_mj.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _killed_at(k: int, *argv) -> int:
    r = subprocess.run(
        [sys.executable, "-c", _KILL_AT_REPLACE, str(k), *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    return r.returncode


@pytest.fixture(scope="module")
def gait_sets(tmp_path_factory):
    """The authors' and the optimum's gait sets, each written once cleanly."""
    base = tmp_path_factory.mktemp("gait_sets")
    for preset in ("authors", "optimum"):
        _cli("gait", "--preset", preset, "--out", base / preset, "--quiet")
    return {p: _hashes(base / p, GAIT_SET) for p in ("authors", "optimum")}


@pytest.mark.parametrize("k", [1, 2, 5])  # 1: the journal, 2: the first file, 5: gait.json
def test_gait_killed_at_each_step_of_its_commit_leaves_old_or_new(tmp_path, gait_sets, k):
    out = tmp_path / "run"
    _cli("gait", "--preset", "authors", "--out", out, "--quiet")
    rc = _killed_at(k, "gait", "--preset", "optimum", "--out", out, "--quiet")
    assert rc == -signal.SIGKILL
    outputs.recover(out)  # what the next run into the folder does first
    now = _hashes(out, GAIT_SET)
    assert now in (gait_sets["authors"], gait_sets["optimum"]), (k, now)
    # k = 1 is the journal itself: the kill came before the commit, the old set stands
    assert (now == gait_sets["authors"]) == (k == 1)
    # the next run into the folder clears what the killed one left
    _cli("gait", "--preset", "authors", "--out", out, "--quiet", "--no-figures")
    assert not [p for p in out.rglob("*") if p.name.startswith(outputs.TMP_PREFIX)]


def test_gait_killed_from_outside_at_random_times(tmp_path, gait_sets):
    out = tmp_path / "run"
    _cli("gait", "--preset", "authors", "--out", out, "--quiet")
    for delay in (1.2, 2.6):
        p = start("gait", "--preset", "optimum", "--out", out, "--quiet")
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        outputs.recover(out)
        assert _hashes(out, GAIT_SET) in (gait_sets["authors"], gait_sets["optimum"]), delay


def test_optimize_killed_mid_commit_never_mixes_runs(tmp_path):
    out = tmp_path / "opt"
    args = ("optimize", "--budget", "10", "--restarts", "0", "--backend", "serial", "--quiet")
    _cli(*args, "--seed", "1", "--out", out)
    names = ["optimum.json", "convergence.png", *(f"gait/{n}" for n in GAIT_SET)]
    old = _hashes(out, names)
    finished = tmp_path / "finished"  # the old run's folder as it left it, byte for byte
    shutil.copytree(out, finished)
    ref = tmp_path / "ref"
    _cli(*args, "--seed", "2", "--out", ref)
    new = _hashes(ref, names)
    assert old != new
    for k in (1, 3, 7):  # before the commit, inside it, at its last rename (optimum.json)
        rc = _killed_at(k, *args, "--seed", "2", "--out", out)
        assert rc == -signal.SIGKILL
        outputs.recover(out)
        assert _hashes(out, names) in (old, new), k
        rec = json.loads((out / "optimum.json").read_text())
        gait = json.loads((out / "gait" / "gait.json").read_text())
        assert rec["params"] == gait["params"]  # optimum.json describes this gait/
        shutil.rmtree(out)  # back to the old set for the next kill
        shutil.copytree(finished, out)


def test_ctrl_c_during_optimize_keeps_the_finished_result_byte_for_byte(tmp_path):
    """Ctrl-C mid-search: the finished optimum.json and gait/ stay byte for byte, the best so
    far goes to OUT/interrupted/ with one line on stderr, exit 130; Ctrl-C before the first
    generation returns writes nothing and says so."""
    out = tmp_path / "opt"
    args = ("optimize", "--restarts", "0", "--backend", "serial")
    _cli(*args, "--budget", "10", "--quiet", "--out", out)
    before = _bytes(out)
    assert {"optimum.json", "gait/gait.json", "gait/series.npz"} <= set(before)
    # mid-search: once CMA-ES has evaluated two generations
    rc, err = _interrupt_when(
        out,
        r"cma-es:.*\| *(2\d|[3-9]\d|\d{3,})/5000",
        *args,
        "--budget",
        "5000",
        "--seed",
        "2",
        "--out",
        out,
    )
    assert rc == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lizard-mj: interrupted after") and "Traceback" not in err, err
    assert str(out / "interrupted") in last
    assert {k: v for k, v in _bytes(out).items() if not k.startswith("interrupted/")} == before
    partial = json.loads((out / "interrupted" / "optimum.json").read_text())
    assert partial["interrupted"] is True and partial["evaluations"] < 5000
    gait = json.loads((out / "interrupted" / "gait" / "gait.json").read_text())
    assert partial["params"] == gait["params"]
    # before the first generation: nothing new anywhere
    snapshot = _bytes(out)
    rc, err = _interrupt_when(out, r"cma-es: +0%", *args, "--budget", "5000", "--out", out)
    assert rc == 130 and "Traceback" not in err and "budget too small" not in err, err
    assert err.strip().splitlines()[-1].startswith("lizard-mj: interrupted"), err
    assert _bytes(out) == snapshot
    # in the SLSQP polish after a finished CMA-ES run: the same rule
    rc, err = _interrupt_when(out, r"slsqp", *args, "--budget", "10", "--polish", "--out", out)
    assert rc == 130 and "Traceback" not in err, err
    assert str(out / "interrupted") in err.strip().splitlines()[-1], err
    assert {k: v for k, v in _bytes(out).items() if not k.startswith("interrupted/")} == before
    partial = json.loads((out / "interrupted" / "optimum.json").read_text())
    assert partial["interrupted"] is True and partial["polish"]["interrupted"] is True


def test_render_killed_before_its_rename_keeps_the_old_video(tmp_path):
    video = tmp_path / "run.mp4"
    args = (
        "render",
        "--periods",
        "1",
        "--width",
        "64",
        "--height",
        "48",
        "--fps",
        "10",
        "--quiet",
        "--out",
        video,
    )
    _cli(*args[:-2], "--preset", "authors", *args[-2:])
    old = video.read_bytes()
    rc = _killed_at(1, *args[:-2], "--preset", "optimum", *args[-2:])
    assert rc == -signal.SIGKILL and video.read_bytes() == old
    _cli(*args[:-2], "--preset", "optimum", *args[-2:])
    assert video.read_bytes() != old
    assert not list(tmp_path.glob(f"{outputs.TMP_PREFIX}*"))


def test_two_runs_into_one_folder_one_refused_the_other_intact(tmp_path, gait_sets):
    out = tmp_path / "run"
    first = start("gait", "--preset", "optimum", "--out", out, "--quiet")
    lock = out / ownership.LOCK_NAME
    for _ in range(600):  # until the first run holds the folder
        if lock.exists() and lock.read_text().strip() == str(first.pid):
            break
        time.sleep(0.01)
    second = _cli("gait", "--preset", "authors", "--out", out, "--quiet", check=False)
    assert first.wait() == 0
    assert second.returncode == 2
    err = second.stderr.strip().splitlines()
    assert len(err) == 1 and f"pid {first.pid}" in err[0] and "in use" in err[0]
    assert _hashes(out, GAIT_SET) == gait_sets["optimum"]


def test_owning_a_folder_removes_only_our_stale_temporaries(tmp_path):
    (tmp_path / "gait").mkdir()
    dead = 4194305  # past Linux's largest pid_max (2^22): no process has it
    ours = [tmp_path / f".tmp-{dead}-gait.json", tmp_path / "gait" / f".tmp-{dead}-series.npz"]
    theirs = [tmp_path / ".tmp-notes", tmp_path / ".tmp-x-y", tmp_path / "a" / "b" / ".tmp-1-z"]
    for p in ours + theirs:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x")
    with ownership.owned_folder(tmp_path):
        pass
    assert not any(p.exists() for p in ours) and all(p.exists() for p in theirs)


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    kids = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.add(int(d.name))
    return kids


def _gone(pids: set[int], timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(Path(f"/proc/{p}").exists() for p in pids):
            return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_process_workers_die_with_their_parent(tmp_path, sig):
    out = tmp_path / "opt"
    argv = ["optimize", "--backend", "processes", "--workers", "2", "--restarts", "0"]
    # the workers are up once the search's bar shows
    proc = start_until(b"cma-es", *argv, "--budget", "5000", "--out", out)
    kids = _children(proc.pid)
    assert len(kids) >= 2
    proc.send_signal(sig)
    rc = proc.wait(timeout=120)
    rest = proc.stderr.read().decode()
    proc.stderr.close()
    assert _gone(kids), "workers outlived their parent"
    if sig == signal.SIGTERM:
        assert rc == 143, rest
        assert rest.strip().splitlines()[-1].startswith("lizard-mj: terminated"), rest
        assert not list(out.rglob(f"{outputs.TMP_PREFIX}*")) and not list(out.rglob("*.lock"))


def test_a_run_into_a_sub_folder_of_a_running_search_is_refused(tmp_path):
    out = tmp_path / "opt"
    search = ("optimize", "--backend", "serial", "--restarts", "0", "--budget", "5000")
    proc = start_until(b"cma-es", *search, "--out", out)
    for argv in (
        ["gait", "--preset", "authors", "--quiet", "--out", out / "gait"],
        ["gait", "--preset", "authors", "--quiet", "--out", out / "interrupted" / "gait"],
        ["render", "--preset", "authors", "--periods", "1", "--out", out / "x.mp4"],
    ):
        r = _cli(*argv, check=False)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1, r.stderr
        assert f"pid {proc.pid}" in lines[0] and "in use" in lines[0]
    assert not (out / "gait").exists() and not (out / "interrupted").exists()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=300) == 130
    proc.stderr.close()
