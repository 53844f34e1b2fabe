"""Reference policies for the dm_control tasks, and an episode runner that measures them.

:func:`sine_policy` drives ``undulate`` with a gait's own waist and tail sines,
a_i sin(2 pi t / T + b_i): with the legs of the same gait it should run as the gait model
does. :func:`undulation_table` compares the optimum's body motion with a straight body and the
authors' body motion on the same legs (``lizard-mj reproduce`` reports it).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from lizard_mj import paper
from lizard_mj.biomech.gait import GaitParams, preset


def sine_policy(p: GaitParams, period: float = paper.GAIT_PERIOD) -> Callable[[float], np.ndarray]:
    """Waist and tail targets (rad) of gait ``p`` at time ``t`` (s)."""
    w = 2 * math.pi / period

    def act(t: float) -> np.ndarray:
        return np.array(
            [
                p.waist_amplitude * math.sin(w * t + p.waist_phase),
                p.tail_amplitude * math.sin(w * t + p.tail_phase),
            ]
        )

    return act


def episode(
    policy: Callable[[float], np.ndarray], seed: int = 0, gait: GaitParams | None = None
) -> dict:
    """One ``undulate`` episode under ``policy`` (targets at each control step's end).

    Returns:
        ``return`` (sum of rewards), ``steps``, and after the first stride (the start
        transient): ``speed_m_s`` (mean forward centre-of-mass speed) and ``mean_sq_torque``
        (mean of Σ τ² over q4..q33, N² m², the integrand of Eq 21).
    """
    from lizard_mj import envs

    kw = {"random": seed} if gait is None else {"random": seed, "gait": gait}
    env = envs.load("undulate", task_kwargs=kw)
    ts = env.reset()
    ret, speeds, sq = 0.0, [], []
    dt = env.control_timestep()
    while not ts.last():
        ts = env.step(policy(env.physics.data.time + dt))
        ret += ts.reward
        speeds.append(env.physics.forward_speed())
        sq.append(env.physics.squared_torque())
    skip = int(paper.GAIT_PERIOD / dt)
    return {
        "return": ret,
        "steps": len(sq),
        "speed_m_s": float(np.mean(speeds[skip:])),
        "mean_sq_torque": float(np.mean(sq[skip:])),
    }


def undulation_table(seed: int = 0) -> dict:
    """The ``undulate`` task on the ``optimum`` legs with three body motions.

    Returns:
        ``rows``: policy name -> :func:`episode` result for the optimum's own sines, a straight
        body (waist = tail = 0) and the authors' body sines; ``seed``.
    """
    opt, authors = preset("optimum"), preset("authors")
    straight = GaitParams.from_mapping(
        {**opt.as_dict(), "waist_amplitude": 0.0, "tail_amplitude": 0.0}
    )
    rows = {
        name: episode(sine_policy(p), seed)
        for name, p in (
            ("the optimum's own sines", opt),
            ("straight body (0, 0)", straight),
            ("the authors' body sines", authors),
        )
    }
    return {"seed": seed, "rows": rows}
