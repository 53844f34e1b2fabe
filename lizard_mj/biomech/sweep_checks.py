"""A sweep's own error, measured: some of its rows run again another way, and the differences.

A sweep that takes a shortcut states what it costs in its summary. :func:`warm_start_check`
runs rows that started warm (:mod:`.warm`) again from rest; :func:`timestep_check` runs rows
again at a finer step (``defaults.REFERENCE_TIMESTEP``, the model's own).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from lizard_mj.biomech import warm
from lizard_mj.biomech.parallel import Evaluator


def spread(items: Sequence, k: int) -> list:
    """``k`` of ``items`` evenly spread from the first to the last (all of them if fewer)."""
    return [items[i] for i in np.linspace(0, len(items) - 1, min(k, len(items))).astype(int)]


def warm_start_check(
    rows: list[dict], evaluator: Evaluator, vector: Callable[[dict], list], k: int
) -> dict:
    """Re-run ``k`` evenly spread runnable rows from rest; relative cost differences.

    ``vector`` gives a row's gait vector.
    """
    pick = spread([r for r in rows if r["ok"]], k)
    if not pick:
        return {}
    ref = evaluator.map([vector(r) for r in pick])
    rel = np.array(
        [r["cost_eq21"] / q["cost_eq21"] - 1.0 for r, q in zip(pick, ref, strict=True) if q["ok"]]
    )
    if not rel.size:
        return {}
    return {
        "points": int(rel.size),
        "rel_diff_max_abs": float(np.abs(rel).max()),
        "rel_diff_mean": float(rel.mean()),
        "tolerance": warm.COST_TOL,
    }


def timestep_check(
    rows: list[dict], evaluator: Evaluator, vector: Callable[[dict], list], timestep: float, k: int
) -> dict:
    """Re-run ``k`` evenly spread runnable rows at ``timestep``; relative cost differences.

    ``vector`` gives a row's gait vector; the speed's differences come with the cost's.
    """
    from dataclasses import replace

    from scipy.stats import spearmanr

    pick = spread([r for r in rows if r["ok"]], k)
    if not pick or evaluator.spec.timestep == timestep:
        return {}
    spec = replace(evaluator.spec, timestep=timestep)
    with Evaluator(
        spec, evaluator.backend if evaluator.backend != "ray" else "threads", evaluator.workers
    ) as ev:
        ref = ev.map([vector(r) for r in pick])
    done = [(r, q) for r, q in zip(pick, ref, strict=True) if q["ok"]]
    if len(done) < 2:
        return {}
    a, b = np.array([(r["cost_eq21"], q["cost_eq21"]) for r, q in done]).T
    rel = a / b - 1.0
    speed = np.array([r["speed_m_s"] / q["speed_m_s"] - 1.0 for r, q in done])
    return {
        "reference_timestep_s": timestep,
        "sweep_timestep_s": evaluator.spec.timestep,
        "points": len(done),
        "rel_diff_mean": float(rel.mean()),
        "rel_diff_min": float(rel.min()),
        "rel_diff_max": float(rel.max()),
        "spearman": float(spearmanr(a, b)[0]),
        "speed_rel_diff_max_abs": float(np.abs(speed).max()),
    }
