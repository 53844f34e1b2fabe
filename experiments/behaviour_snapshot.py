"""Snapshot of what the main commands compute, to show that a refactoring changes nothing.

Runs ``theory --variant a``, ``gait --preset authors``, a seeded 80-evaluation ``optimize``, a
``sweep fig10 --resolution 4`` and 300 seeded steps of each dm_control task, and writes one
JSON with every number they produce (wall times, versions, paths and command lines left out,
floats written with ``repr`` so that equal files mean bit-identical results). Run it before
and after a change and compare the two files (``cmp`` or ``diff``).

Usage: python experiments/behaviour_snapshot.py OUT.json [--work DIR] [--parts a,b,...]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import tempfile
from pathlib import Path

import numpy as np

#: Keys whose values depend on the machine or the run, not on the physics.
VOLATILE = ("wall", "time_to", "versions", "command", "path", "table", "threads", "workers")
PARTS = ("theory", "gait", "optimize", "fig10", "envs")


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items() if not any(s in k for s in VOLATILE)}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, float):
        return repr(v) if not math.isfinite(v) else v
    return v


def _cli(argv: list[str]) -> None:
    from lizard_mj.cli import main

    rc = main(argv)
    if rc != 0:
        raise SystemExit(f"lizard-mj {' '.join(argv)} exited {rc}")


def _arrays(path: Path) -> dict:
    with np.load(path) as z:
        return {
            k: hashlib.sha256(np.ascontiguousarray(z[k]).tobytes()).hexdigest()
            for k in sorted(z.files)
        }


def theory(work: Path) -> dict:
    _cli(["theory", "--variant", "a", "--quiet", "--no-figures", "--out", str(work / "th")])
    rec = json.loads((work / "th" / "theory.json").read_text())
    return {"theory.json": _clean(rec), "series.npz": _arrays(work / "th" / "series.npz")}


def gait(work: Path) -> dict:
    _cli(["gait", "--preset", "authors", "--quiet", "--no-figures", "--out", str(work / "g")])
    rec = json.loads((work / "g" / "gait.json").read_text())
    return {"gait.json": _clean(rec), "series.npz": _arrays(work / "g" / "series.npz")}


def optimize(work: Path) -> dict:
    _cli(
        [
            "optimize",
            "--budget",
            "80",
            "--seed",
            "3",
            "--quiet",
            "--backend",
            "serial",
            "--out",
            str(work / "o"),
        ]
    )
    rec = json.loads((work / "o" / "optimum.json").read_text())
    return {"optimum.json": _clean(rec)}


def fig10(work: Path) -> dict:
    import pyarrow.parquet as pq

    _cli(
        [
            "sweep",
            "fig10",
            "--resolution",
            "4",
            "--quiet",
            "--backend",
            "serial",
            "--out",
            str(work / "f"),
        ]
    )
    rows = pq.read_table(work / "f" / "fig10.parquet").to_pylist()
    summary = json.loads((work / "f" / "fig10_summary.json").read_text())
    return {"rows": _clean(rows), "summary": _clean(summary)}


def envs(work: Path) -> dict:
    from lizard_mj import envs as suite

    out = {}
    for task in ("run", "undulate"):
        env = suite.load(task, task_kwargs={"random": 0})
        rng = np.random.RandomState(7)
        spec = env.action_spec()
        ts = env.reset()
        rewards, h = [], hashlib.sha256()
        for _ in range(300):
            a = rng.uniform(spec.minimum, spec.maximum)
            ts = env.step(a)
            rewards.append(float(ts.reward))
            for k in sorted(ts.observation):
                h.update(np.ascontiguousarray(ts.observation[k]).tobytes())
            if ts.last():
                ts = env.reset()
        out[task] = {
            "rewards": rewards,
            "observations_sha256": h.hexdigest(),
            "qpos": env.physics.data.qpos.tolist(),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("out", type=Path, help="JSON file to write")
    ap.add_argument("--work", type=Path, default=None, help="scratch folder (default: a temp one)")
    ap.add_argument(
        "--parts", default=",".join(PARTS), help="comma-separated subset of " + ", ".join(PARTS)
    )
    args = ap.parse_args()
    parts = args.parts.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        snap = {}
        for name in parts:
            print(f"[snapshot] {name}", flush=True)
            snap[name] = globals()[name](work)
    args.out.write_text(json.dumps(snap, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
