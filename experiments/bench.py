"""Benchmark of the three-link evaluation pipeline against raw ``mujoco.rollout``.

Measures, in one run and interleaved (these machines are noisy, so ratios, best of N):

* ``theory_eval_wall_s``: one evaluation of Eq (2) through ``ThreeLinkSim.evaluate``
  (controls built, rollout, torques, GRM, metrics), in a batch of ``--batch``;
* ``rollout_wall_s``: raw ``mujoco.rollout.rollout`` of the same model, steps, batch and
  threads, controls precomputed (the floor: MuJoCo's own stepping);
* ``python_loop_wall_s``: the same steps with ``mj_step`` in a Python loop, one evaluation;
* ``slsqp_wall_s``: one SLSQP optimisation of variant (a) with the default four starts.

and for the 33-DOF biomechanical model:

* ``gait_eval_wall_s``: one gait evaluation, ``GaitSim.run`` of the authors' preset: plan,
  4 periods forward in chunked rollouts with touch-downs, and ``mj_inverse`` of the last period;
* ``rollout_wall_s`` (top level): one raw ``mujoco.rollout`` call of the same model, initial
  state and open-loop controls (servo targets, stance switches, anchors) for the same steps.

and for the gait search and sweeps, in one run on the same points:

* ``evals_per_s``: gait evaluations per second (``Evaluator.map`` of Fig 10 grid points at
  the sweep's time step) for each backend: serial, threads, processes, ray (if installed),
  every core as a worker;
* ``raw_rollout_evals_per_s``: the same number of steps per evaluation as one threaded raw
  ``mujoco.rollout`` call over a batch (every core) of the authors' gait, controls
  precomputed: the floor, timed after each of a backend's timings and the best of those
  beside the best backend kept; ``search_ratio_vs_rollout`` = raw / best backend;
* ``search_overhead_same_steps``: on one core, a serial pass over the same points against
  its own time inside ``mujoco.rollout`` (the very steps it takes, not the authors' gait's):
  what the pipeline adds to MuJoCo's stepping, with ``search_eval_ms_serial`` and
  ``search_rollout_ms_serial``;
* ``fig10_projected_s``: the full Fig 10 grid (4 x 4 panels x 40 x 40) as ``sweep fig10``
  runs it (each panel row a chain of warm starts), projected from rows spread over the grid
  on the fastest local backend (not Ray, whose own processes share one machine's cores),
  with ``fig10_steps_per_point`` and ``fig10_floor_s`` (those steps at raw rollout speed);
  ``fig10_cold_projected_s`` every point from rest at the best backend's rate, and
  ``fig10_projected_s_at_1e-5`` from rest at the model's own step (threads);
* ``cmaes_to_1pct_s``: wall time until a default ``lizard-mj optimize`` search (budget 3000,
  threads) first comes within 1 % of the cost it ends with;
* ``cmaes_free_period_to_1pct_s``: the same for ``lizard-mj optimize --free-period`` (ten
  parameters), on the fastest local backend of this run (target <= 2 min on 2 cores);
* ``fig13_free_period_sweep_projected_s``: the whole default ``lizard-mj sweep fig13`` (period
  free, 20 amplitudes, up and back down, ``defaults.FIG13["budget"]`` evaluations each, at
  its step ``defaults.FIG13_TIMESTEP``) on that backend, projected from its first three
  searches, and ``fig13_settled_sweep_projected_s`` the same at the settled budget
  (``defaults.FIG13_SETTLED_BUDGET``, the default too; target <= 10 min); with ``--full-fig13``
  the default sweep is timed whole instead, as ``fig13_free_period_sweep_s``;
  ``fig13_default_floor_s`` and ``fig13_settled_floor_s`` are those sweeps' evaluations at
  ``fig13_steps_per_evaluation`` steps each (the mean of seeded period-free candidates) at
  raw rollout speed on every core: what no pipeline around MuJoCo can beat at that step.

and for the dm_control environments (``envs``), each task:

* ``env_steps_per_s``: control steps (0.5 ms, 50 physics steps) per second through
  ``Environment.step`` with random actions, observations and reward included;
* ``physics_ratio_vs_mj_step``: ``Physics.step(50)`` (servo inputs, rollouts split at contact
  switches, touch-downs) against raw ``mj_step(m, d, 50)`` on the same model and state.

Writes ``bench.json`` in the repository root (ignored by git) and ``docs/performance.md`` (the
table of this run), and prints the ratios.

Usage: python experiments/bench.py [--batch N] [--repeats N] [--threads N] [--out FILE]
       [--only-gait | --only-search | --only-envs] [--points N] [--skip-cmaes]
       [--skip-fig13 | --full-fig13] [--doc FILE] [--doc-only]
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
from lizard_mj.errors import LizardInputError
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
    m = gs.model  # the run left the body plane at this gait's hip height
    d = mujoco.MjData(m)

    def raw() -> None:
        rollout.rollout(m, d, init[None], control[None], control_spec=bsim.CONTROL_SPEC)

    def ours() -> None:
        gs.forget_plans()  # a fresh gait's plan: the same gait again would reuse its legs'
        gs.run(params)

    raw()
    raw_s = ours_s = float("inf")
    for _ in range(repeats):  # interleaved, best of each
        raw_s = min(raw_s, best_of(raw, 1))
        ours_s = min(ours_s, best_of(ours, 1))
    gs.set_phase((False, False))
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


def _bench_task(task: str, repeats: int, steps: int) -> dict:
    from lizard_mj import envs

    e = envs.load(task, task_kwargs={"random": 0})
    spec = e.action_spec()
    acts = np.random.default_rng(0).uniform(spec.minimum, spec.maximum, (steps, *spec.shape))
    ph = e.physics
    m, d = ph.model.ptr, ph.data.ptr

    def episode() -> None:
        e.task.random.seed(0)  # the same episode every time
        e.reset()
        for a in acts:
            e.step(a)

    def physics() -> None:
        for _ in range(steps):
            ph.step(50)

    def raw() -> None:
        for _ in range(steps):
            mujoco.mj_step(m, d, 50)

    episode()
    env_s = phys_s = raw_s = float("inf")
    for _ in range(repeats):  # interleaved, best of each; the same start state for both
        env_s = min(env_s, best_of(episode, 1))
        e.task.random.seed(0)
        e.reset()
        saved = ph.get_state()
        phys_s = min(phys_s, best_of(physics, 1))
        ph.set_state(saved)
        raw_s = min(raw_s, best_of(raw, 1))
    return {
        "env_steps_per_s": steps / env_s,
        "physics_us_per_control_step": 1e6 * phys_s / steps,
        "mj_step_us_per_control_step": 1e6 * raw_s / steps,
        "physics_ratio_vs_mj_step": phys_s / raw_s,
    }


def bench_envs(repeats: int, steps: int = 200) -> dict:
    """Control steps per second of each dm_control task, and its physics against mj_step."""
    from lizard_mj import envs

    out = {}
    for task in envs.TASKS:
        r = out[task] = _bench_task(task, repeats, steps)
        print(
            f"  {task:9s} {r['env_steps_per_s']:7.0f} control steps/s; physics "
            f"{r['physics_us_per_control_step']:.0f} us vs mj_step "
            f"{r['mj_step_us_per_control_step']:.0f} us per 50 steps "
            f"({r['physics_ratio_vs_mj_step']:.2f}x)"
        )
    return {"envs": out}


def bench_training(repeats: int = 2, steps: int = 4096) -> dict:
    """Environment steps per second inside the PPO trainer against the bare Gymnasium env.

    Both step ``undulate`` with the same start; the trainer's steps include its policy
    inference, rollout buffer and gradient updates (``steps`` is two PPO rollouts).
    """
    try:
        import torch

        from lizard_mj.envs.gym_face import make_env
        from lizard_mj.learn import algorithms
        from lizard_mj.learn.trainer import make_venv
    except ImportError as exc:
        print(f"  skipped: the rl extra is not installed ({exc})")
        return {}
    torch.set_num_threads(1)
    env = make_env("undulate")
    zero = np.zeros(env.action_space.shape, dtype=np.float32)

    def bare() -> None:
        env.reset(seed=0)
        for _ in range(steps):
            if any(env.step(zero)[2:4]):
                env.reset(seed=0)

    model = algorithms.make("ppo", make_venv("undulate"), seed=0)

    def trainer() -> None:
        model.learn(steps, reset_num_timesteps=False)

    sac = algorithms.make("sac", make_venv("undulate"), 0)
    sac_steps = 1200
    sac.learn(algorithms.HYPERPARAMETERS["sac"]["learning_starts"])  # past its random start

    def sac_trainer() -> None:
        sac.learn(sac_steps, reset_num_timesteps=False)

    env_s = train_s = float("inf")
    for _ in range(repeats):  # interleaved, best of each
        env_s = min(env_s, best_of(bare, 1))
        train_s = min(train_s, best_of(trainer, 1))
    sac_rate = sac_steps / best_of(sac_trainer, 1)
    r = {
        "env_steps_per_s": steps / env_s,
        "ppo_steps_per_s": steps / train_s,
        "ppo_ratio_vs_env": env_s / train_s,
        "sac_steps_per_s": sac_rate,
        "sac_ratio_vs_env": sac_rate * env_s / steps,
    }
    print(
        f"  undulate: bare env {r['env_steps_per_s']:.0f} steps/s, inside PPO "
        f"{r['ppo_steps_per_s']:.0f} steps/s ({r['ppo_ratio_vs_env']:.2f} of the bare rate), "
        f"inside SAC {r['sac_steps_per_s']:.0f} steps/s ({r['sac_ratio_vs_env']:.2f})"
    )
    return {"training": {"undulate": r}}


def bench_free(repeats: int) -> dict:
    """Time the free-trunk gait run against a raw rollout of the same model and steps."""
    from lizard_mj.biomech.free import FreeSim

    sim = FreeSim()
    params = bgait.preset("authors")
    plan, k0, qpos0, qvel0 = sim.start_state(params)
    sim.run_from(plan, k0, qpos0, qvel0, params)  # warm up, record the inputs
    init, control = sim.last_inputs
    m, d = sim.model, mujoco.MjData(sim.model)
    spec = int(mujoco.mjtState.mjSTATE_CTRL)

    def raw() -> None:
        rollout.rollout(m, d, init[None], control[None], control_spec=spec)

    def free_part() -> None:
        sim.run_from(plan, k0, qpos0, qvel0, params)

    def whole() -> None:
        sim.rail.forget_plans()  # a fresh gait's plan, as in bench_gait
        sim.run(params)

    raw()
    raw_s = part_s = whole_s = float("inf")
    for _ in range(repeats):  # interleaved, best of each
        raw_s = min(raw_s, best_of(raw, 1))
        part_s = min(part_s, best_of(free_part, 1))
        whole_s = min(whole_s, best_of(whole, 1))
    n = len(control)
    import tempfile

    from lizard_mj.biomech.free_search import optimize_free

    with tempfile.TemporaryDirectory() as tmp:  # the default search: its time to within 1 %
        search = optimize_free(Path(tmp) / "opt", quiet=True, command=["bench"])
    print(f"free-trunk gait run ({n} steps, 4 periods, contacts)")
    print(f"  ours            {1e3 * part_s:8.2f} ms   ratio {part_s / raw_s:.2f}x")
    print(f"  with its start  {1e3 * whole_s:8.2f} ms   ratio {whole_s / raw_s:.2f}x")
    print(f"  raw rollout     {1e3 * raw_s:8.2f} ms")
    print(
        f"free-trunk CMA-ES (budget {search['budget']}, {search['workers']} processes): within "
        f"1 % of its final f {search['objective']:.4g} after {search['cmaes_time_to_1pct_s']:.1f}"
        f" s of {search['wall_s']:.1f} s"
    )
    return {
        "free_cmaes_to_1pct_s": search["cmaes_time_to_1pct_s"],
        "free_cmaes_wall_s": search["wall_s"],
        "free_cmaes_budget": search["budget"],
        "free_gait_wall_s": part_s,
        "free_gait_with_start_wall_s": whole_s,
        "free_rollout_wall_s": raw_s,
        "free_gait_ratio_vs_rollout": part_s / raw_s,
        "free_gait_with_start_ratio_vs_rollout": whole_s / raw_s,
        "free_steps": n,
    }


def write_performance(res: dict, path: Path) -> None:
    """docs/performance.md: the table of this run's numbers (never typed by hand)."""
    rows = []

    def add(what: str, value, unit: str) -> None:
        if value is not None:
            rows.append(f"| {what} | {value:.4g} | {unit} |")

    tl = res.get("three_link", {})
    add("three-link evaluation, ours", tl.get("theory_eval_wall_s", 0) * 1e3 or None, "ms")
    add("three-link: ours / raw mujoco.rollout", tl.get("theory_ratio_vs_rollout"), "x")
    add(
        "three-link: raw rollout vs Python mj_step loop",
        tl.get("rollout_speedup_vs_python_loop"),
        "x faster",
    )
    add("three-link SLSQP, 4 starts", tl.get("slsqp_wall_s"), "s")
    add(
        "33-DOF gait run (4 periods + mj_inverse)",
        (res.get("gait_eval_wall_s") or 0) * 1e3 or None,
        "ms",
    )
    add("33-DOF gait: ours / raw mujoco.rollout", res.get("gait_ratio_vs_rollout"), "x")
    add(
        "free-trunk gait run (4 periods, contacts)",
        (res.get("free_gait_wall_s") or 0) * 1e3 or None,
        "ms",
    )
    add(
        "free-trunk gait: ours / raw mujoco.rollout (`free_gait_ratio_vs_rollout`)",
        res.get("free_gait_ratio_vs_rollout"),
        "x",
    )
    add(
        "free-trunk gait with its start (the rail's three periods before it) / raw rollout",
        res.get("free_gait_with_start_ratio_vs_rollout"),
        "x",
    )
    add(
        f"free-trunk CMA-ES (budget {res.get('free_cmaes_budget')}) to within 1 % "
        "(`free_cmaes_to_1pct_s`)",
        res.get("free_cmaes_to_1pct_s"),
        "s",
    )
    for b, v in (res.get("evals_per_s") or {}).items():
        add(f"gait evaluations, backend {b}", v, "per s")
    add("gait evaluations: raw rollout / best backend", res.get("search_ratio_vs_rollout"), "x")
    add(
        "gait evaluations on one core / their own steps in mujoco.rollout "
        "(`search_overhead_same_steps`)",
        res.get("search_overhead_same_steps"),
        "x",
    )
    add(
        "Fig 10 full grid as `sweep fig10` runs it (warm-started rows), projected "
        f"from {res.get('fig10_rows_timed')} rows on {res.get('fig10_projected_backend')} "
        "(`fig10_projected_s`)",
        res.get("fig10_projected_s"),
        "s",
    )
    add(
        "Fig 10 full grid, warm-started, at raw rollout speed (the floor)",
        res.get("fig10_floor_s"),
        "s",
    )
    add(
        "steps per warm-started Fig 10 point (mean over a row)",
        res.get("fig10_steps_per_point"),
        "steps",
    )
    add(
        "Fig 10 full grid, every point from rest (`--no-warm-start`), projected",
        res.get("fig10_cold_projected_s"),
        "s",
    )
    raw_rate = res.get("raw_rollout_evals_per_s")
    add(
        "Fig 10 full grid from rest at raw rollout speed (its floor)",
        res["fig10_points"] / raw_rate if raw_rate and res.get("fig10_points") else None,
        "s",
    )
    add(
        "steps per Fig 10 evaluation from rest (mean)",
        res.get("search_steps_per_evaluation"),
        "steps",
    )
    add("Fig 10 full grid at 1e-5 s, projected", res.get("fig10_projected_s_at_1e-5"), "s")
    add("CMA-ES (budget 3000) to within 1 %", res.get("cmaes_to_1pct_s"), "s")
    add(
        f"CMA-ES with the period free (budget 3000, {res.get('cmaes_free_period_backend')}) "
        "to within 1 % (`cmaes_free_period_to_1pct_s`)",
        res.get("cmaes_free_period_to_1pct_s"),
        "s",
    )
    f13 = "Fig 13 sweep, period free, 20 amplitudes x 2 passes x {} evaluations"
    f13 += f" at {res.get('fig13_timestep_s', 1e-5):g} s ({res.get('fig13_free_period_backend')})"
    timed = res.get("fig13_projection_searches_timed")
    add(f13.format(res.get("fig13_default_budget", 200)), res.get("fig13_free_period_sweep_s"), "s")
    # the default budget may be the settled one: one row then, under both keys
    same = res.get("fig13_default_budget") == res.get("fig13_settled_budget")
    keys = ["fig13_free_period_sweep_projected_s", "fig13_settled_sweep_projected_s"]
    budgets = [res.get("fig13_default_budget"), res.get("fig13_settled_budget")]
    groups = (
        [(keys, budgets[0])] if same else [([k], b) for k, b in zip(keys, budgets, strict=True)]
    )
    for names, budget in groups:
        add(
            f13.format(budget)
            + f", projected from its first {timed} searches ("
            + ", ".join(f"`{k}`" for k in names)
            + ")",
            res.get(names[0]),
            "s",
        )
    add(
        "steps per period-free evaluation (mean of "
        f"{FIG13_STEP_SAMPLES} seeded candidates about the authors' gait)",
        res.get("fig13_steps_per_evaluation"),
        "steps",
    )
    for which in ("default",) if same else ("default", "settled"):
        add(
            f13.format(res.get(f"fig13_{which}_budget"))
            + " at those steps and raw rollout speed on every core (an estimate of its floor: "
            "the sweep's own candidates, near its optima, may take fewer steps)",
            res.get(f"fig13_{which}_floor_s"),
            "s",
        )
    for task, r in (res.get("envs") or {}).items():
        add(f"env `{task}`: control steps (0.5 ms)", r["env_steps_per_s"], "per s")
        add(f"env `{task}`: Physics.step(50) / raw mj_step(50)", r["physics_ratio_vs_mj_step"], "x")
    for task, r in (res.get("training") or {}).items():
        add(f"`{task}` (Gymnasium): bare env steps", r["env_steps_per_s"], "per s")
        add(f"`{task}`: env steps inside the PPO trainer", r["ppo_steps_per_s"], "per s")
        add(f"`{task}`: PPO trainer / bare env step rate", r["ppo_ratio_vs_env"], "x")
        add(
            f"`{task}`: env steps inside the SAC trainer (1 update a step)",
            r.get("sac_steps_per_s"),
            "per s",
        )
        add(f"`{task}`: SAC trainer / bare env step rate", r.get("sac_ratio_vs_env"), "x")
    v = res.get("three_link", {}).get("versions") or versions()
    text = "\n".join(
        [
            "# Performance",
            "",
            "Written by `make bench` (`experiments/bench.py`); every number is from one run on "
            "the machine below. Timings are best-of-N and interleaved with their baselines, so "
            "read the ratios: absolute times move with the machine's load.",
            "",
            f"Machine: {res.get('cpu', cpu_name())}, {res.get('cores', os.cpu_count())} cores; "
            + ", ".join(f"{k} {x}" for k, x in v.items())
            + ".",
            "",
            "| quantity | value | unit |",
            "|---|---|---|",
            *rows,
            "",
            *_floor_note(res),
        ]
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _floor_note(res: dict) -> list[str]:
    """What bounds the Fig 10 grid at this accuracy, in this run's numbers."""
    raw, pts = res.get("raw_rollout_evals_per_s"), res.get("fig10_points")
    floor = res.get("fig10_floor_s")
    if not (raw and pts and floor and res.get("fig10_projected_s")):
        return []
    return [
        f"The Fig 10 grid's floor at its step ({res.get('search_timestep_s', 0):g} s) is "
        f"{floor:.0f} s: {pts} points of {res.get('fig10_steps_per_point'):.0f} steps each "
        "(a row's first point runs from rest, its second two windows, the rest one window "
        "from the state their neighbours predict; [evaluation_window.md]"
        "(evaluation_window.md)) at raw `mujoco.rollout` speed on every core, with nothing of "
        f"ours around them; the pipeline's {res['fig10_projected_s']:.0f} s is "
        f"{res['fig10_projected_s'] / floor:.2f} times it. From rest every point needs "
        f"{res.get('search_steps_per_evaluation')} steps ({pts / raw:.0f} s at raw speed, "
        f"{res.get('fig10_cold_projected_s', 0):.0f} s through the pipeline).",
        "",
    ]


#: Timings of each backend's batch and of the raw floor, the best kept (the same for both).
SEARCH_REPEATS = 3


def bench_search(
    points: int, skip_cmaes: bool, skip_fig13: bool = False, full_fig13: bool = False
) -> dict:
    """Evaluations per second per backend, raw rollout floor, Fig 10 and CMA-ES projections."""
    import importlib.util

    from lizard_mj.biomech import optimize as opt
    from lizard_mj.biomech import sweeps
    from lizard_mj.biomech.model import compile_model
    from lizard_mj.biomech.parallel import BACKENDS, EvalSpec, Evaluator
    from lizard_mj.defaults import FIG10_TIMESTEP

    cores = os.cpu_count() or 1
    grid = sweeps.fig10_points(sweeps.FIG10_AMPLITUDES_DEG, sweeps.FIG10_RESOLUTION)
    pick = [grid[i] for i in np.linspace(0, len(grid) - 1, points).astype(int)]
    base = bgait.preset("authors").vector()
    xs = [sweeps.fig10_vector(base, p) for p in pick]
    spec = EvalSpec(timestep=FIG10_TIMESTEP)
    # The raw floor: the same steps per evaluation as one threaded rollout call.
    gs = spec.build()
    n_steps = []  # an evaluation's steps: from its start until two windows agree
    for x in xs[:8]:
        try:
            n_steps.append(gs.evaluate(bgait.GaitParams.from_vector(x))["steps"])
        except LizardInputError:  # a grid point that cannot run has no steps
            pass
    nstep = int(np.mean(n_steps))
    gs.run(bgait.preset("authors"))
    init, control = gs.last_inputs
    m = gs.model  # the run left the body plane at this gait's hip height
    nb = 4 * cores
    datas = [mujoco.MjData(m) for _ in range(cores)]
    inits = np.repeat(init[None], nb, axis=0)
    ctrl = np.repeat(control[None, :nstep], nb, axis=0)
    raw_best: dict[str, float] = {}  # the floor's best timing beside each backend's
    rates: dict[str, float] = {}
    with rollout.Rollout(nthread=cores) as r:

        def raw() -> float:  # one timing of the floor's batch
            t = time.perf_counter()
            r.rollout(m, datas, inits, ctrl, control_spec=bsim.CONTROL_SPEC)
            return time.perf_counter() - t

        raw()
        for backend in BACKENDS:
            if backend == "ray" and importlib.util.find_spec("ray") is None:
                continue
            with Evaluator(spec, backend, None if backend != "serial" else 1) as ev:
                ev.map(xs[: 2 * ev.workers])  # every worker builds its simulator
                best_s = raw_s = float("inf")
                for _ in range(SEARCH_REPEATS):  # best of N each, interleaved with the floor's
                    t = time.perf_counter()
                    ev.map(xs)
                    best_s = min(best_s, time.perf_counter() - t)
                    raw_s = min(raw_s, raw())
                rates[backend], raw_best[backend] = len(xs) / best_s, raw_s
            print(f"  {backend:10s} {rates[backend]:7.1f} evaluations/s")
    best = max(rates, key=rates.get)
    raw_rate = nb / raw_best[best]  # timed beside the best backend: the same machine state
    out_same = same_steps_overhead(gs, xs)
    gs.set_phase((False, False))
    n_fig10 = len(grid)
    out = {
        "evals_per_s": rates,
        "evals_per_s_best_backend": best,
        "search_timestep_s": FIG10_TIMESTEP,
        "search_steps_per_evaluation": nstep,
        "raw_rollout_evals_per_s": raw_rate,
        "search_ratio_vs_rollout": raw_rate / rates[best],
        "fig10_points": n_fig10,
        "fig10_cold_projected_s": n_fig10 / rates[best],
        **out_same,
    }
    print(
        f"  raw rollout {raw_rate:7.1f} evaluations/s ({nstep} steps each, {cores} threads): "
        f"ours ({best}) is {raw_rate / rates[best]:.2f}x slower"
    )
    with Evaluator(EvalSpec(), "threads") as ev:
        ev.map(xs[:4])
        t = time.perf_counter()
        ev.map(xs)
        rate_1e5 = len(xs) / (time.perf_counter() - t)
    out["fig10_projected_s_at_1e-5"] = n_fig10 / rate_1e5
    # The period-free search and sweep, and the warm-started Fig 10 rows, run on the fastest
    # local backend of this run: Ray's own processes share the cores of one machine
    fast = max((b for b in rates if b != "ray"), key=rates.get)
    out.update(bench_fig10_chains(spec, fast, base, grid, raw_rate * nstep))
    out["fig10_projected_backend"] = fast
    print(
        f"  Fig 10 ({n_fig10} gaits) projected: {out['fig10_projected_s']:.0f} s at "
        f"{FIG10_TIMESTEP:g} s ({fast}, warm-started rows; from rest "
        f"{out['fig10_cold_projected_s']:.0f} s); {out['fig10_projected_s_at_1e-5']:.0f} s at "
        "1e-5 s from rest"
    )
    if not skip_cmaes:
        bounds = opt.param_bounds(compile_model())
        with Evaluator(EvalSpec(), "threads") as ev:
            res = opt.cmaes(ev, bgait.preset("authors").vector(), bounds=bounds, budget=3000)
        t1 = opt.time_to_within(res.history, res.f, 0.01)
        out.update(
            cmaes_to_1pct_s=t1,
            cmaes_wall_s=res.wall_s,
            cmaes_final_f=res.f,
            cmaes_evaluations=res.evaluations,
        )
        print(
            f"  CMA-ES (budget 3000, threads): within 1 % of its final f {res.f:.4g} after "
            f"{t1:.1f} s of {res.wall_s:.1f} s"
        )
        x0 = bgait.preset("authors").with_period(bgait.GaitConfig().period).vector()
        with Evaluator(EvalSpec(), fast) as ev:
            ev.map([x0] * ev.workers)  # start the workers outside the timing
            res = opt.cmaes(
                ev, x0, bounds=opt.param_bounds(compile_model(), period=True), budget=3000
            )
        t1 = opt.time_to_within(res.history, res.f, 0.01)
        out.update(
            cmaes_free_period_to_1pct_s=t1,
            cmaes_free_period_wall_s=res.wall_s,
            cmaes_free_period_final_f=res.f,
            cmaes_free_period_s=float(res.x[-1]),
            cmaes_free_period_backend=fast,
        )
        print(
            f"  CMA-ES with the period free (budget 3000, {fast}): within 1 % of its final "
            f"f {res.f:.4g} (T = {1e3 * res.x[-1]:.1f} ms) after {t1:.1f} s of "
            f"{res.wall_s:.1f} s"
        )
    if not skip_fig13:
        out.update(bench_fig13(fast, full_fig13, raw_rate * nstep))
    return out


def same_steps_overhead(gs, xs: list) -> dict:
    """One core: ``gs``'s evaluations of ``xs`` against MuJoCo's stepping of their own steps.

    The raw floor above steps the authors' gait for as many steps as an evaluation takes; the
    grid's gaits cost another amount a step. Here every ``mujoco.rollout`` call of a serial
    pass over ``xs`` is timed within the pass (best of :data:`SEARCH_REPEATS` passes), so
    ``search_overhead_same_steps`` = a pass's wall time over its time inside those calls:
    what the pipeline adds (plan, contact switches, window checks, Python) to exactly the
    steps MuJoCo takes for it.
    """
    from lizard_mj.biomech import forward

    params = [bgait.GaitParams.from_vector(x) for x in xs]
    inside = [0.0]
    plain = forward.rollout.rollout

    def timed(*args, **kwargs):
        t = time.perf_counter()
        try:
            return plain(*args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t

    def one_pass() -> None:
        for p in params:
            try:
                gs.evaluate(p)
            except LizardInputError:
                pass

    one_pass()  # warm up
    best = (float("inf"), 1.0)
    forward.rollout.rollout = timed
    try:
        for _ in range(SEARCH_REPEATS):
            inside[0] = 0.0
            t = time.perf_counter()
            one_pass()
            wall = time.perf_counter() - t
            best = min(best, (wall, inside[0]))
    finally:
        forward.rollout.rollout = plain
    wall, mj = best
    print(
        f"  one core, the same steps: {1e3 * wall / len(xs):.2f} ms an evaluation, "
        f"{1e3 * mj / len(xs):.2f} ms of it in mujoco.rollout (ratio {wall / mj:.2f})"
    )
    return {
        "search_overhead_same_steps": wall / mj,
        "search_eval_ms_serial": 1e3 * wall / len(xs),
        "search_rollout_ms_serial": 1e3 * mj / len(xs),
    }


#: Panel rows of the grid a projected Fig 10 sweep times (per core), spread over the grid.
FIG10_TIMED_ROWS_PER_CORE = 4


def bench_fig10_chains(spec, backend: str, base, grid: list, raw_steps_per_s: float) -> dict:
    """The Fig 10 sweep as ``sweep fig10`` runs it (warm-started rows), projected from rows.

    Rows spread over the grid, each a chain of its tail phases, on ``backend``; the steps a
    point takes (one row in this process) and the floor: those steps at raw rollout speed.
    """
    from lizard_mj.biomech import sweep_checks, sweeps
    from lizard_mj.biomech.parallel import Evaluator
    from lizard_mj.biomech.warm import Chain

    res = sweeps.FIG10_RESOLUTION
    cores = os.cpu_count() or 1
    rows = sweep_checks.spread(sweeps.fig10_rows(grid, res), FIG10_TIMED_ROWS_PER_CORE * cores)
    xs = [sweeps.fig10_vector(base, p) for a, b in rows for p in grid[a:b]]
    chains = [(i * res, (i + 1) * res) for i in range(len(rows))]
    with Evaluator(spec, backend) as ev:
        ev.map(xs[: 2 * ev.workers])  # every worker builds its simulator
        t = time.perf_counter()
        got = list(ev.imap(xs, chains=chains))
        rate = len(got) / (time.perf_counter() - t)
    gs, chain, steps = spec.build(), Chain(), []
    for x in xs[:res]:
        steps.append(gs.evaluate(bgait.GaitParams.from_vector(x), chain)["steps"])
    mean = float(np.mean(steps))
    return {
        "fig10_projected_s": len(grid) / rate,
        "fig10_rows_timed": len(rows),
        "fig10_steps_per_point": mean,
        "fig10_floor_s": len(grid) * mean / raw_steps_per_s,
    }


#: Amplitudes (deg) of the timed part of a projected Fig 13 sweep: its first searches.
FIG13_TIMED_AMPLITUDES = (2.0, 4.0, 6.0)


def _fig13(backend: str, amplitudes, budget: int, passes: int | None) -> tuple[float, dict]:
    """Wall time (s) and summary of a period-free Fig 13 sweep on ``backend``."""
    import tempfile

    from lizard_mj import defaults
    from lizard_mj.biomech import sweeps
    from lizard_mj.biomech.parallel import EvalSpec, Evaluator

    spec = EvalSpec(timestep=defaults.FIG13_TIMESTEP)  # the sweep's own step
    with tempfile.TemporaryDirectory() as tmp, Evaluator(spec, backend) as ev:
        ev.map([bgait.preset("authors").vector()] * ev.workers)  # workers up before timing
        t = time.perf_counter()
        summary = sweeps.run_fig13(
            Path(tmp) / "fig13",
            ev,
            start=bgait.preset("authors"),
            amplitudes_deg=amplitudes,
            budget=budget,
            passes=passes,
            progress=False,
            command=["bench"],
        )
        return time.perf_counter() - t, summary


#: Seeded candidates about the authors' gait (sigma 3 % of each bound's span) whose steps give
#: a period-free evaluation's mean, for the Fig 13 sweep's floor.
FIG13_STEP_SAMPLES = 24


def period_free_steps(samples: int = FIG13_STEP_SAMPLES) -> float:
    """Mean steps of a period-free evaluation, over seeded candidates about the authors' gait."""
    from lizard_mj import defaults
    from lizard_mj.biomech import optimize as opt
    from lizard_mj.biomech.model import compile_model
    from lizard_mj.biomech.parallel import EvalSpec

    gs = EvalSpec(timestep=defaults.FIG13_TIMESTEP).build()
    x0 = bgait.preset("authors").with_period(bgait.GaitConfig().period).vector()
    lo, hi = opt.param_bounds(compile_model(), period=True)
    rng = np.random.default_rng(0)
    steps = []
    for _ in range(samples):
        x = np.clip(x0 + 0.03 * (hi - lo) * rng.standard_normal(len(x0)), lo, hi)
        try:
            steps.append(gs.evaluate(bgait.GaitParams.from_vector(x))["steps"])
        except LizardInputError:
            pass
    return float(np.mean(steps))


def bench_fig13(backend: str, full: bool, raw_steps_per_s: float | None = None) -> dict:
    """The period-free Fig 13 sweep: timed whole (``full``) or projected from its first searches.

    A sweep is a chain of CMA-ES searches (20 amplitudes, up and back down), each warm-started
    from the one before, so its time is the number of searches times the time of one. The
    projection times the first :data:`FIG13_TIMED_AMPLITUDES` searches (one pass) at the
    sweep's default budget and at the settled budget, and scales each to 20 x 2 searches.
    """
    from lizard_mj import defaults, paper

    n_full = 2 * len(paper.FIG13_AMPLITUDES_DEG)
    out: dict = {"fig13_free_period_backend": backend, "fig13_timestep_s": defaults.FIG13_TIMESTEP}
    budgets = {"default": defaults.FIG13["budget"], "settled": defaults.FIG13_SETTLED_BUDGET}
    if full:
        wall, s13 = _fig13(backend, paper.FIG13_AMPLITUDES_DEG, budgets["default"], None)
        out["fig13_free_period_sweep_s"] = wall
        rho = s13["trend"]["stride_length_mm"]["rho"]
        print(
            f"  Fig 13 with the period free (20 amplitudes x 2 passes x {budgets['default']}, "
            f"{backend}): {wall:.0f} s; stride vs amplitude Spearman rho {rho:+.2f}"
        )
    timed: dict[int, float] = {}  # budget -> wall (s): the default may be the settled one
    for which, budget in budgets.items():
        if full and which == "default":
            continue
        if budget not in timed:
            timed[budget] = _fig13(backend, FIG13_TIMED_AMPLITUDES, budget, 1)[0]
        wall = timed[budget]
        per = wall / len(FIG13_TIMED_AMPLITUDES)
        key = (
            "fig13_free_period_sweep_projected_s"
            if which == "default"
            else ("fig13_settled_sweep_projected_s")
        )
        out[key] = per * n_full
        out[f"fig13_{which}_budget"] = budget
        print(
            f"  Fig 13 with the period free, {budget} evaluations a search ({backend}): "
            f"{per:.1f} s a search over the first {len(FIG13_TIMED_AMPLITUDES)}, "
            f"{per * n_full:.0f} s projected for {n_full} searches"
        )
    out["fig13_projection_searches_timed"] = len(FIG13_TIMED_AMPLITUDES)
    if raw_steps_per_s:  # the floor: every evaluation's steps at raw rollout speed
        steps = period_free_steps()
        out["fig13_steps_per_evaluation"] = steps
        for which, budget in budgets.items():
            out[f"fig13_{which}_floor_s"] = n_full * budget * steps / raw_steps_per_s
    return out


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
    p.add_argument(
        "--only-search",
        action="store_true",
        help="time the search engine (backends, Fig 10, CMA-ES) only",
    )
    p.add_argument(
        "--points", type=int, default=64, help="Fig 10 grid points per backend timing (default 64)"
    )
    p.add_argument("--skip-cmaes", action="store_true", help="skip the CMA-ES timings")
    p.add_argument(
        "--skip-fig13", action="store_true", help="skip the period-free Fig 13 sweep timing"
    )
    p.add_argument(
        "--full-fig13",
        action="store_true",
        help="time the whole default Fig 13 sweep (7-14 min on 2 cores) instead of projecting it",
    )
    p.add_argument(
        "--only-envs",
        action="store_true",
        help="time the dm_control tasks and the trainer's throughput only",
    )
    p.add_argument(
        "--doc",
        type=Path,
        default=ROOT / "docs" / "performance.md",
        help="performance table to write (default docs/performance.md)",
    )
    p.add_argument(
        "--doc-only",
        action="store_true",
        help="rewrite the performance table from the JSON file (--out) without timing anything",
    )
    args = p.parse_args()
    previous = json.loads(args.out.read_text()) if args.out.is_file() else {}
    if args.doc_only:
        write_performance(previous, args.doc)
        print(f"wrote {args.doc} from {args.out}")
        return
    if not (args.only_gait or args.only_search):
        print("dm_control environments")
        previous.update(bench_envs(max(3, args.repeats // 3)))
        print("training throughput (PPO, one environment, one PyTorch thread)")
        previous.pop("training", None)  # an earlier run's never passes for this run's
        previous.update(bench_training())
        args.out.write_text(json.dumps(previous, indent=2))
    if args.only_envs:
        write_performance(previous, args.doc)
        print(f"wrote {args.out} and {args.doc}")
        return
    if not args.only_gait:
        print("gait search engine (Fig 10 grid points)")
        if not args.skip_fig13:  # an earlier run's Fig 13 keys never pass for this run's
            for key in [k for k in previous if k.startswith("fig13_")]:
                del previous[key]
        previous.update(
            bench_search(args.points, args.skip_cmaes, args.skip_fig13, args.full_fig13)
        )
        args.out.write_text(json.dumps(previous, indent=2))
    if args.only_search:
        print(f"wrote {args.out}")
        return
    previous.update(bench_gait(args.repeats))
    previous.update(bench_free(max(3, args.repeats // 3)))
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
    write_performance(previous, args.doc)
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
    print(f"wrote {args.out} and {args.doc}")


if __name__ == "__main__":
    main()
