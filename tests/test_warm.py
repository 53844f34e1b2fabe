"""Warm-started evaluations along a chain of neighbouring gaits (lizard_mj.biomech.warm).

The mirror takes the plan at one foot's touch-down to the plan half a period later; a chain
of Fig 10 points started warm gives the costs of the same points run from rest within
``warm.COST_TOL``, in about half the steps; results do not depend on the backend.
"""

from __future__ import annotations

import numpy as np
import pytest

from lizard_mj.biomech import gait as bgait
from lizard_mj.biomech import sweeps, warm
from lizard_mj.biomech.parallel import EvalSpec, Evaluator, evaluate_chain, evaluate_point

SPEC = EvalSpec(timestep=2e-5)
AUTHORS = bgait.preset("authors").vector()


@pytest.fixture(scope="module")
def sim():
    return SPEC.build()


def _row(resolution: int, panel: tuple[float, float], waist_k: int, n: int) -> list:
    """The first ``n`` points of one Fig 10 panel row (a waist phase, tail phases in order)."""
    pts = sweeps.fig10_points(list(dict.fromkeys(panel)), resolution)
    aw, at = panel
    row = [
        p
        for p in pts
        if p["waist_amplitude_deg"] == aw
        and p["tail_amplitude_deg"] == at
        and np.isclose(p["waist_phase_rad"], 2 * np.pi * waist_k / resolution)
    ]
    return [sweeps.fig10_vector(AUTHORS, p) for p in row[:n]]


def test_the_mirror_maps_the_plan_half_a_period_on(sim):
    dev = sim._dev
    assert dev.mirror is not None
    perm, _sign = dev.mirror
    assert sorted(perm.tolist()) == list(range(sim.model.nv))
    plan = sim.plan(bgait.preset("authors"))
    n, h = len(plan.stance), len(plan.stance) // 2
    zero = np.zeros(1 + 2 * sim.model.nq)
    worst = 0.0
    for k in (0, 137, 700):
        a = dev.state(zero, plan.q[k], plan.qd[k])
        b = dev.state(zero, plan.q[(k + h) % n], plan.qd[(k + h) % n])
        worst = max(worst, np.abs(dev.mirrored(a)[dev.hq] - b[dev.hq]).max())
    assert worst < 1e-9  # the plan's left leg is its right one mirrored, half a period on


def test_a_warm_chain_keeps_the_cold_costs_in_half_the_steps(sim):
    xs = _row(40, (20.0, 40.0), 5, 7)
    chain = warm.Chain()
    warm_runs = [sim.evaluate(bgait.GaitParams.from_vector(x), chain) for x in xs]
    cold_runs = [sim.evaluate(bgait.GaitParams.from_vector(x)) for x in xs]
    rel = [w["cost_eq21"] / c["cost_eq21"] - 1 for w, c in zip(warm_runs, cold_runs, strict=True)]
    assert max(abs(r) for r in rel) < warm.COST_TOL
    assert warm_runs[0]["warm"] == 0.0 and warm_runs[0]["steps"] == cold_runs[0]["steps"]
    one_window = [w["steps"] for w in warm_runs[2:]]
    assert all(w["warm"] == 1.0 for w in warm_runs[1:])
    assert max(one_window) * 2 <= min(c["steps"] for c in cold_runs[2:])
    for w, c in zip(warm_runs, cold_runs, strict=True):  # the speed too
        assert abs(w["speed_m_s"] / c["speed_m_s"] - 1) < 1e-3


def test_a_coarse_chain_is_caught_by_the_periodicity_check(sim):
    """At 8 phases a row the guess is far off: the runs go on to settled windows."""
    xs = _row(8, (40.0, 40.0), 1, 4)
    chain = warm.Chain()
    runs = [sim.evaluate(bgait.GaitParams.from_vector(x), chain) for x in xs]
    cold = [sim.evaluate(bgait.GaitParams.from_vector(x)) for x in xs]
    unit = sim.n_period // 2
    assert all(r["steps"] >= 2 * unit for r in runs)
    rel = [r["cost_eq21"] / c["cost_eq21"] - 1 for r, c in zip(runs, cold, strict=True)]
    assert max(abs(v) for v in rel) < warm.COST_TOL


def test_chains_do_not_depend_on_the_backend(sim):
    xs = _row(40, (10.0, 10.0), 0, 4) + _row(40, (10.0, 10.0), 1, 4)
    chains = [(0, 4), (4, 8)]
    serial = [evaluate_chain(sim, xs[a:b]) for a, b in chains]
    threaded = [None] * len(xs)
    with Evaluator(SPEC, "threads", 2) as ev:
        for i, r in ev.imap(xs, chains=chains):
            threaded[i] = r
    assert serial[0] + serial[1] == threaded
    assert threaded[4] == evaluate_point(SPEC.build(), xs[4])  # a chain's first runs cold


def test_a_failed_point_restarts_the_chain_cold(sim):
    xs = _row(40, (20.0, 20.0), 3, 5)
    bad = xs[2].copy()
    bad[0] = 3.0  # a 172 deg waist amplitude: refused
    got = evaluate_chain(sim, [xs[0], xs[1], bad, xs[3], xs[4]])
    assert [r["ok"] for r in got] == [True, True, False, True, True]
    assert "waist_amplitude" in got[2]["error"]
    assert got[3] == evaluate_point(SPEC.build(), xs[3])  # after the failure: from rest


def test_the_same_motion_at_another_phase_gets_the_same_numbers(sim):
    """A zero tail amplitude makes a row one gait: every point is the cold run's, exactly."""
    xs = _row(8, (20.0, 0.0), 2, 8)
    got = evaluate_chain(sim, xs)
    cold = evaluate_point(SPEC.build(), xs[5])
    assert all(r == cold for r in got)
