"""Faults, not inputs: kills mid-write, two runs into one folder, lost or corrupt sweep files,
a full disk. A folder holds the old result set or the new one, never a mix; finished work is
never lost; a result never claims settings it was not made with."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lizard_mj import outputs

pytestmark = pytest.mark.slow

GAIT_SET = ("gait.json", "series.npz", "fig12_tiptoe.png", "torques.png")


def _cli(*argv, env=None, check=True):
    r = subprocess.run(
        [sys.executable, "-m", "lizard_mj.cli", *map(str, argv)],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=600,
    )
    if check and r.returncode != 0:
        raise AssertionError(r.stderr)
    return r


def _stable(o):
    """A result JSON without what depends on when and where it ran (times, command line)."""
    if isinstance(o, dict):
        return {
            k: _stable(v)
            for k, v in o.items()
            if k != "command"
            and "wall" not in k
            and not k.startswith("t_")
            and k != "cmaes_time_to_1pct_s"
        }
    if isinstance(o, list):
        return [_stable(v) for v in o]
    return o


def _hashes(folder: Path, names) -> dict[str, str | None]:
    """Each file's fingerprint: its bytes, or for JSON its content less times and paths."""
    out = {}
    for n in names:
        p = folder / n
        if not p.exists():
            out[n] = None
        elif p.suffix == ".json":
            out[n] = json.dumps(_stable(json.loads(p.read_text())), sort_keys=True)
        else:
            out[n] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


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
    outputs.recover(out)  # what every reader and the next run do first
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
        p = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "lizard_mj.cli",
                "gait",
                "--preset",
                "optimum",
                "--out",
                str(out),
                "--quiet",
            ]
        )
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
        _cli(*args, "--seed", "1", "--out", out)  # back to the old set for the next kill


def _bytes(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (but the lock) by relative path: its bytes' sha256."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != outputs.LOCK_NAME
    }


def _interrupt_when(out: Path, pattern: str, *argv, timeout: float = 120.0):
    """Start ``lizard-mj`` and send it SIGINT once its stderr matches ``pattern``."""
    import re
    import threading

    proc = subprocess.Popen(
        [sys.executable, "-m", "lizard_mj.cli", *map(str, argv)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    err: list[str] = []
    fd = proc.stderr.fileno()  # os.read returns what is there: tqdm writes without newlines
    chunks = iter(lambda: os.read(fd, 4096), b"")
    reader = threading.Thread(target=lambda: err.extend(c.decode(errors="replace") for c in chunks))
    reader.start()
    deadline = time.monotonic() + timeout
    while not re.search(pattern, "".join(err)) and time.monotonic() < deadline:
        assert proc.poll() is None, "".join(err)
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=600)
    reader.join()
    proc.stderr.close()
    return rc, "".join(err)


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
    rc, err = _interrupt_when(out, r"cma-es:.*\| *(2\d|[3-9]\d|\d{3,})/5000", *args,
                              "--budget", "5000", "--seed", "2", "--out", out)  # fmt: skip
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
    first = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lizard_mj.cli",
            "gait",
            "--preset",
            "optimum",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    lock = out / outputs.LOCK_NAME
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


def _sweep(out, *extra, env=None, check=True):
    return _cli(
        "sweep",
        "fig10",
        "--resolution",
        "3",
        "--amplitudes",
        "10",
        "--backend",
        "serial",
        "--quiet",
        "--flush-every",
        "0",
        "--out",
        out,
        *extra,
        env=env,
        check=check,
    )


@pytest.fixture(scope="module")
def clean_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "clean"
    _sweep(out)
    return pq.read_table(out / "fig10.parquet").to_pylist()


def test_resume_without_meta_is_refused(tmp_path, clean_sweep):
    out = tmp_path / "s"
    _sweep(out)
    (out / "fig10.meta.json").unlink()
    r = _sweep(out, "--resume", check=False)
    assert r.returncode == 2 and "fig10.meta.json is missing" in r.stderr
    (out / "fig10.meta.json").write_text("{not json")
    r = _sweep(out, "--resume", check=False)
    assert r.returncode == 2 and "not readable" in r.stderr


def test_a_part_of_other_settings_is_refused(tmp_path):
    out, other = tmp_path / "s", tmp_path / "o"
    _sweep(out)
    _cli(
        "sweep",
        "fig10",
        "--resolution",
        "2",
        "--amplitudes",
        "10",
        "--backend",
        "serial",
        "--quiet",
        "--flush-every",
        "0",
        "--out",
        other,
    )
    stray = next((other / "fig10.parts").glob("part-*.parquet"))
    stray.rename(out / "fig10.parts" / "part-999999-1.parquet")
    r = _sweep(out, "--resume", check=False)
    assert r.returncode == 2 and "made with other settings" in r.stderr


def test_a_corrupt_part_is_reported_and_recomputed(tmp_path, clean_sweep):
    out = tmp_path / "s"
    _sweep(out)
    parts = sorted((out / "fig10.parts").glob("part-*.parquet"))
    parts[1].write_bytes(parts[1].read_bytes()[:20])  # a truncated file
    (out / "fig10.parquet").unlink()
    r = _sweep(out, "--resume")
    assert "is corrupt" in r.stderr and "computed again" in r.stderr
    assert pq.read_table(out / "fig10.parquet").to_pylist() == clean_sweep


#: A sweep whose disk fills after ``n`` parts: pyarrow's writes fail with ENOSPC.
_FULL_DISK = """
import errno, sys
import pyarrow.parquet as pq
n = int(sys.argv[1]); count = [0]
real = pq.write_table
def write_table(*a, **k):
    count[0] += 1
    if count[0] > n:
        raise OSError(errno.ENOSPC, "No space left on device")
    return real(*a, **k)
pq.write_table = write_table
from lizard_mj.cli import main
sys.exit(main(sys.argv[2:]))
"""


def test_a_full_disk_loses_no_finished_point(tmp_path, clean_sweep):
    out = tmp_path / "s"
    argv = [
        "sweep",
        "fig10",
        "--resolution",
        "3",
        "--amplitudes",
        "10",
        "--backend",
        "serial",
        "--quiet",
        "--flush-every",
        "0",
        "--out",
        str(out),
    ]
    r = subprocess.run(
        [sys.executable, "-c", _FULL_DISK, "4", *argv], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "no space left" in err[0], r.stderr
    kept = sorted((out / "fig10.parts").glob("part-*.parquet"))
    assert len(kept) == 4  # every point finished before the disk filled is on disk
    assert not list(out.rglob("*.lock")) and not list(out.rglob(f"{outputs.TMP_PREFIX}*"))
    r = _sweep(out, "--resume")
    assert pq.read_table(out / "fig10.parquet").to_pylist() == clean_sweep


def test_owning_a_folder_removes_only_our_stale_temporaries(tmp_path):
    (tmp_path / "gait").mkdir()
    ours = [tmp_path / ".tmp-123-gait.json", tmp_path / "gait" / ".tmp-9-series.npz"]
    theirs = [tmp_path / ".tmp-notes", tmp_path / ".tmp-x-y", tmp_path / "a" / "b" / ".tmp-1-z"]
    for p in ours + theirs:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x")
    with outputs.owned_folder(tmp_path):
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
    proc = subprocess.Popen(
        [sys.executable, "-m", "lizard_mj.cli", *argv, "--budget", "5000", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    err = b""
    while b"cma-es" not in err:  # the workers are up once the search's bar shows
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, err.decode()
        err += chunk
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
    proc = subprocess.Popen(
        [sys.executable, "-m", "lizard_mj.cli", "optimize", "--backend", "serial",
         "--restarts", "0", "--budget", "5000", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    err = b""
    while b"cma-es" not in err:
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, err.decode()
        err += chunk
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


def _fig13(out, *extra, check=True):
    return _cli(
        "sweep", "fig13", "--amplitudes", "2", "4", "--budget", "10", "--passes", "1",
        "--backend", "serial", "--quiet", "--out", out, *extra, check=check,
    )  # fmt: skip


def test_ctrl_c_in_a_sweep_keeps_its_points_and_every_finished_result(tmp_path):
    """Ctrl-C in fig10 mid-grid, in fig13 mid-search and before its first generation, each
    into a folder that holds the other's finished result: exit 130 and one line naming where
    the finished points are; the finished files byte for byte; a resume finishes the table."""
    out = tmp_path / "s"
    _fig13(out)
    fig13 = _bytes(out)
    rc, err = _interrupt_when(
        out, r"fig10: +\d+%.*\| +([3-9]|[1-2]\d)/36",
        "sweep", "fig10", "--resolution", "6", "--amplitudes", "10", "--backend", "serial",
        "--flush-every", "0", "--out", out,
    )  # fmt: skip
    assert rc == 130 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lizard-mj: interrupted: ") and "--resume" in last, err
    assert str(out / "fig10.parts") in last
    after = _bytes(out)
    assert {k: after[k] for k in fig13} == fig13  # every finished fig13 file as it was
    assert not (out / "fig10.parquet").exists() and not (out / "fig10_summary.json").exists()
    grid = ("--resolution", "6", "--amplitudes", "10", "--backend", "serial", "--quiet")
    _cli("sweep", "fig10", *grid, "--resume", "--out", out)
    rows = pq.read_table(out / "fig10.parquet").to_pylist()
    assert sorted(r["index"] for r in rows) == list(range(36))
    after = _bytes(out)
    assert {k: after[k] for k in fig13} == fig13
    # fig13 cut short, mid-search and before its first generation, beside a finished fig10
    fig10 = {k: v for k, v in after.items() if k.startswith("fig10")}
    for pattern in (r"fig13: +\d+%.*\| +(1[5-9]|[2-9]\d)/180", r"fig13: +0%"):
        other = tmp_path / f"o{len(pattern)}"
        other.mkdir()
        for name in fig10:
            (other / name).parent.mkdir(parents=True, exist_ok=True)
            (other / name).write_bytes((out / name).read_bytes())
        rc, err = _interrupt_when(
            other, pattern, "sweep", "fig13", "--amplitudes", "2", "4", "6", "--budget", "60",
            "--passes", "1", "--backend", "serial", "--out", other,
        )  # fmt: skip
        assert rc == 130 and "Traceback" not in err and "budget too small" not in err, err
        last = err.strip().splitlines()[-1]
        assert last.startswith("lizard-mj: interrupted: ") and "amplitude searches" in last
        assert {k: v for k, v in _bytes(other).items() if k.startswith("fig10")} == fig10
        assert not (other / "fig13_summary.json").exists()


def test_a_copied_part_is_refused_or_ignored_never_a_duplicate_row(tmp_path, clean_sweep):
    out = tmp_path / "s"
    _sweep(out)
    table = (out / "fig10.parquet").read_bytes()
    first = next(iter(sorted((out / "fig10.parts").glob("part-*.parquet"))))
    copy = out / "fig10.parts" / "part-000100-1.parquet"  # a copy under a part's name
    copy.write_bytes(first.read_bytes())
    r = _sweep(out, "--resume", check=False)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "grid index" in lines[0], r.stderr
    assert copy.name in lines[0] and (out / "fig10.parquet").read_bytes() == table
    copy.rename(out / "fig10.parts" / f"{first.stem} (copy).parquet")  # not a part's name
    (out / "fig10.parts" / "part-x-notes.parquet").write_text("not a part")
    _sweep(out, "--resume")
    assert pq.read_table(out / "fig10.parquet").to_pylist() == clean_sweep
