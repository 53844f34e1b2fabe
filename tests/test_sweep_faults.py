"""Faults of the sweeps' result tables: lost or corrupt meta and parts, parts of other
settings or copied, a full disk, Ctrl-C mid-sweep beside finished results. Finished points are
never lost, and a table never holds a point twice or one of other settings."""

from __future__ import annotations

import subprocess
import sys

import pyarrow.parquet as pq
import pytest
from faults_helpers import cli as _cli
from faults_helpers import interrupt_when as _interrupt_when
from faults_helpers import tree_bytes as _bytes

from lizard_mj import outputs

pytestmark = pytest.mark.slow


def _fig10_argv(out, resolution: int = 3) -> list:
    """A small Fig 10 sweep: one 10 deg panel of resolution^2 points, every point flushed."""
    return [
        "sweep",
        "fig10",
        "--resolution",
        resolution,
        "--amplitudes",
        10,
        "--backend",
        "serial",
        "--flush-every",
        0,
        "--out",
        out,
    ]


def _sweep(out, *extra, env=None, check=True):
    return _cli(*_fig10_argv(out), "--quiet", *extra, env=env, check=check)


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
    _cli(*_fig10_argv(other, resolution=2), "--quiet")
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
    argv = [*map(str, _fig10_argv(out)), "--quiet"]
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


def _fig13_argv(out, amplitudes=(2, 4), budget: int = 10) -> list:
    """A small Fig 13 sweep: one pass up ``amplitudes`` (deg), ``budget`` evaluations each."""
    return [
        "sweep",
        "fig13",
        "--amplitudes",
        *amplitudes,
        "--budget",
        budget,
        "--passes",
        1,
        "--backend",
        "serial",
        "--out",
        out,
    ]


def test_ctrl_c_in_a_sweep_keeps_its_points_and_every_finished_result(tmp_path):
    """Ctrl-C in fig10 mid-grid, in fig13 mid-search and before its first generation, each
    into a folder that holds the other's finished result: exit 130 and one line naming where
    the finished points are; the finished files byte for byte; a resume finishes the table."""
    out = tmp_path / "s"
    _cli(*_fig13_argv(out), "--quiet")
    fig13 = _bytes(out)
    rc, err = _interrupt_when(
        out,
        r"fig10: +\d+%.*\| +([3-9]|[1-2]\d)/36",
        *_fig10_argv(out, resolution=6),
    )
    assert rc == 130 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lizard-mj: interrupted: ") and "--resume" in last, err
    assert str(out / "fig10.parts") in last
    after = _bytes(out)
    assert {k: after[k] for k in fig13} == fig13  # every finished fig13 file as it was
    assert not (out / "fig10.parquet").exists() and not (out / "fig10_summary.json").exists()
    _cli(*_fig10_argv(out, resolution=6), "--quiet", "--resume")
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
        argv = _fig13_argv(other, amplitudes=(2, 4, 6), budget=60)
        rc, err = _interrupt_when(other, pattern, *argv)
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
