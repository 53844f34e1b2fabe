"""Benchmark of the three-link evaluation pipeline against raw ``mujoco.rollout``.

Measures, in one run and interleaved (these machines are noisy, so ratios, best of N):

* ``theory_eval_wall_s``: one evaluation of Eq (2) through ``ThreeLinkSim.evaluate``
  (controls built, rollout, torques, GRM, metrics), in a batch of ``--batch``;
* ``rollout_wall_s``: raw ``mujoco.rollout.rollout`` of the same model, steps, batch and
  threads, controls precomputed (the floor: MuJoCo's own stepping);
* ``python_loop_wall_s``: the same steps with ``mj_step`` in a Python loop, one evaluation;
* ``slsqp_wall_s``: one SLSQP optimisation of variant (a) with the default four starts.

and for the 33-DOF biomechanical model (issue 3):

* ``gait_eval_wall_s``: one gait evaluation, ``GaitSim.run`` of the authors' preset: plan,
  4 periods forward in chunked rollouts with touch-downs, and ``mj_inverse`` of the last period;
* ``rollout_wall_s`` (top level): one raw ``mujoco.rollout`` call of the same model, initial
  state and open-loop controls (servo targets, stance switches, anchors) for the same steps.

Writes ``bench.json`` in the repository root (ignored by git) and prints the ratios.

Usage: python experiments/bench.py [--batch N] [--repeats N] [--threads N] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from lizard_mj.biomech import gait as bgait
from lizard_mj.biomech import sim as bsim
from lizard_mj.records import versions
from lizard_mj.three_link.optimize import optimize
from lizard_mj.three_link.sim import CONTROL_SPEC, ThreeLinkSim

ROOT = Path(__file__).resolve().parent.parent


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bench_gait(repeats: int) -> dict:
    """Time one 33-DOF gait evaluation against a raw rollout of the same steps (one run)."""
    gs = bsim.GaitSim()
    params = bgait.preset("authors")
    gs.run(params)  # warm up, and record the inputs the raw rollout replays
    init, control = gs.last_inputs
    m = gs.model
    m.body_pos[gs.root][2] = gs.plan(params).hip_height
    d = mujoco.MjData(m)

    def raw() -> None:
        rollout.rollout(m, d, init[None], control[None], control_spec=bsim.CONTROL_SPEC)

    def ours() -> None:
        gs.run(params)

    raw()
    raw_s = ours_s = float("inf")
    for _ in range(repeats):  # interleaved, best of each
        raw_s = min(raw_s, best_of(raw, 1))
        ours_s = min(ours_s, best_of(ours, 1))
    gs._set_phase((False, False))
    print(f"33-DOF gait evaluation ({gs.nstep} {gs.integrator} steps, 4 periods + inverse)")
    print(f"  ours           {1e3 * ours_s:8.2f} ms / evaluation")
    print(f"  raw rollout    {1e3 * raw_s:8.2f} ms / evaluation   ratio {ours_s / raw_s:.2f}x")
    return {
        "gait_eval_wall_s": ours_s,
        "rollout_wall_s": raw_s,
        "gait_ratio_vs_rollout": ours_s / raw_s,
        "steps": gs.nstep,
        "timestep_s": gs.dt,
        "integrator": gs.integrator,
        "mujoco_version": mujoco.__version__,
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
    }


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--batch", type=int, default=8, help="evaluations per batch (default 8)")
    p.add_argument("--repeats", type=int, default=15, help="timing repeats, best kept (default 15)")
    p.add_argument("--threads", type=int, default=None, help="rollout threads (default: all cores)")
    p.add_argument("--out", type=Path, default=ROOT / "bench.json", help="output JSON file")
    p.add_argument("--skip-slsqp", action="store_true", help="skip the SLSQP timing")
    p.add_argument("--only-gait", action="store_true", help="time the 33-DOF gait only")
    args = p.parse_args()
    previous = json.loads(args.out.read_text()) if args.out.is_file() else {}
    previous.update(bench_gait(args.repeats))
    args.out.write_text(json.dumps(previous, indent=2))
    if args.only_gait:
        print(f"wrote {args.out}")
        return

    sim = ThreeLinkSim(nthread=args.threads)
    m = sim.model
    rng = np.random.default_rng(0)
    X = np.column_stack(
        [
            rng.uniform(0.1, 0.6, args.batch),
            rng.uniform(-np.pi, np.pi, args.batch),
            rng.uniform(0.1, 0.6, args.batch),
            rng.uniform(-np.pi, np.pi, args.batch),
        ]
    )
    init = np.stack([sim.initial_state(x) for x in X])
    ctrl = np.stack([sim.controls(x) for x in X])
    datas = sim.datas[: min(len(sim.datas), args.batch)]

    def raw() -> None:
        rollout.rollout(m, datas, init, ctrl, control_spec=CONTROL_SPEC, nstep=sim.nstep)

    def ours() -> None:
        sim.evaluate(X)

    def loop() -> None:
        d = datas[0]
        mujoco.mj_setState(m, d, init[0], int(mujoco.mjtState.mjSTATE_FULLPHYSICS))
        u = ctrl[0]
        for k in range(sim.nstep):
            d.ctrl[:] = u[k, : m.nu]
            d.xfrc_applied[:] = u[k, m.nu :].reshape(-1, 6)
            mujoco.mj_step(m, d)

    ours(), raw()  # warm up
    raw_s = ours_s = float("inf")
    for _ in range(args.repeats):  # interleaved, best of each
        raw_s = min(raw_s, best_of(raw, 1) / args.batch)
        ours_s = min(ours_s, best_of(ours, 1) / args.batch)
    t_loop = best_of(loop, max(1, args.repeats // 2))

    result = {
        "model": "three_link (variant a)",
        "integrator": "RK4",
        "steps": sim.nstep,
        "timestep_s": sim.dt,
        "batch": args.batch,
        "threads": len(datas),
        "theory_eval_wall_s": ours_s,
        "rollout_wall_s": raw_s,
        "theory_ratio_vs_rollout": ours_s / raw_s,
        "python_loop_wall_s": t_loop,
        "rollout_speedup_vs_python_loop": t_loop / raw_s,
        "us_per_step_rollout": 1e6 * raw_s / sim.nstep,
        "mujoco_version": mujoco.__version__,
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "versions": versions(),
    }
    if not args.skip_slsqp:
        t = time.perf_counter()
        res = optimize(ThreeLinkSim(nthread=args.threads))
        result["slsqp_wall_s"] = time.perf_counter() - t
        result["slsqp_simulations"] = res.nfev

    previous.update({"three_link": result})
    args.out.write_text(json.dumps(previous, indent=2))
    print(
        f"three-link evaluation ({sim.nstep} RK4 steps, batch {args.batch}, {len(datas)} threads)"
    )
    print(f"  ours           {1e3 * ours_s:8.2f} ms / evaluation")
    print(f"  raw rollout    {1e3 * raw_s:8.2f} ms / evaluation   ratio {ours_s / raw_s:.2f}x")
    print(
        f"  python mj_step {1e3 * t_loop:8.2f} ms / evaluation   "
        f"rollout is {t_loop / raw_s:.1f}x faster"
    )
    if "slsqp_wall_s" in result:
        print(f"  SLSQP, 4 starts: {result['slsqp_wall_s']:.1f} s ({res.nfev} simulations)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
