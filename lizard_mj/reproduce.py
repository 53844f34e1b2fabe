"""``lizard-mj reproduce``: every study of the paper into one folder, then ``report.md``.

The studies are a table of stages (:data:`STAGES`) run by one loop: the three-link study
(section 2, Figs 5-6), the authors' preset on the 33-DOF model (Table 5, Fig 12), the
torque-minimising searches (Eq 21; the period as the paper had it, free, and held at the real
lizard's), the same search on the free trunk (the lizard carrying its own weight), the Fig 10
and Fig 13 sweeps, Table 5 of the Fig 13 optimum, and the dm_control ``undulate`` task's
reference policies. Each stage calls the library's own study pipeline;
:func:`lizard_mj.report.write_report` then reads what they wrote.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lizard_mj import defaults, paper
from lizard_mj.interrupts import Interrupted
from lizard_mj.outputs import write_atomic
from lizard_mj.records import command_line, to_json, versions, writable_dir
from lizard_mj.report import read_crosscheck, write_report

#: The quick run (``make run``). Fig 13 at 200 evaluations a search, half the settled budget:
#: at 60 its two passes gave opposite trends (not settled), at 200 each pass gives the full
#: study's rising stride (docs/results/verdicts_quick.json; a test holds its answers). The
#: free trunk's searches at 300: at 200 the body-searched one had not left the authors' basin
#: (f 7.29 against the straight body's 7.09, the opposite of the full study's answer); at 300
#: f 1.51 (seed 1, `lizard-mj optimize --trunk free --budget 300 --impulse-weight 100`).
QUICK = {
    "theory_variants": "a",
    "budget": 300,
    "fig10_amplitudes": (10.0, 40.0),
    "fig10_resolution": 8,
    "fig13_amplitudes": (2.0, 10.0, 20.0, 30.0, 40.0),
    "fig13_budget": 200,
    "fig13_timestep": defaults.FIG13_TIMESTEP,
    "free_budget": 300,
    "free_impulse_weight": defaults.REPRODUCE_IMPULSE_WEIGHT,
    "free_bodies": ("free", "straight"),
}
FULL = {
    "theory_variants": "all",
    "budget": 3000,
    "fig10_amplitudes": (10.0, 20.0, 30.0, 40.0),
    "fig10_resolution": 40,
    "fig13_amplitudes": tuple(float(a) for a in range(2, 41, 2)),
    "fig13_budget": defaults.FIG13_SETTLED_BUDGET,
    "fig13_timestep": defaults.FIG13_TIMESTEP,
    "free_budget": 600,
    "free_impulse_weight": defaults.REPRODUCE_IMPULSE_WEIGHT,
    "free_bodies": ("free", "straight", "authors"),
}
#: The real lizard's stride duration (s), Table 5: the held period of one search.
REAL_PERIOD_S = paper.REAL_STRIDE_DURATION_S


@dataclass
class Context:
    """What every stage of one ``reproduce`` run reads, and what the stages pass on."""

    out: Path
    quick: bool
    resume: bool
    seed: int
    backend: str
    workers: int | None
    address: str | None
    quiet: bool
    mode: dict
    command: list[str]
    results: dict = field(default_factory=dict)

    @property
    def tag(self) -> str:
        """Suffix of the sweep and Table 5 folders of a quick run."""
        return "-quick" if self.quick else ""

    def search(self, folder: str, *, polish: bool, **kw) -> None:
        """The Eq 21 search (CMA-ES from the authors' gait, 2 restarts) into ``folder``."""
        from lizard_mj.biomech.parallel import EvalSpec
        from lizard_mj.biomech.search import run_optimize

        rec = run_optimize(
            self.out / folder,
            spec=EvalSpec(),
            backend=self.backend,
            workers=self.workers,
            address=self.address,
            budget=self.mode["budget"],
            seed=self.seed,
            polish=polish,
            quiet=self.quiet,
            command=self.command,
            **kw,
        )
        if rec["interrupted"]:  # Ctrl-C: the later studies would build on a partial result
            raise Interrupted(
                f"the {folder} search stopped after {rec['evaluations']} evaluations: its best "
                f"so far is in {rec['folder']}, a finished result in {self.out / folder} is "
                "untouched; rerun reproduce to redo it"
            )

    def sweep_folder(self, name: str) -> Path:
        """Where this run's sweep ``name`` goes: its folder, or ``NAME.next`` beside a finished one.

        A run that does not resume starts the sweep over without touching a finished one in
        ``NAME``: it sweeps into ``NAME.next`` and :meth:`swap_in` puts it in place when it is
        done. A resumed run continues ``NAME.next`` when a run cut short left one.
        """
        folder = self.out / f"{name}{self.tag}"
        nxt = folder.with_name(folder.name + NEXT)
        _finish_swap(folder)
        if self.resume:
            return nxt if nxt.exists() else folder
        if nxt.exists():
            shutil.rmtree(nxt)  # a sweep cut short that this run, not resuming, starts over
        return nxt if folder.exists() else folder

    def swap_in(self, name: str, done: Path) -> None:
        """Put a finished sweep ``done`` (``NAME.next``) in the place of ``NAME``."""
        folder = self.out / f"{name}{self.tag}"
        if done == folder:
            return
        if folder.exists():
            folder.rename(folder.with_name(folder.name + OLD))
        _finish_swap(folder, done)

    def gait(self, params, preset: str | None, folder: str) -> None:
        """One gait of the 33-DOF model in full (gait.json, series, figures) into ``folder``."""
        from lizard_mj.biomech import gait, study
        from lizard_mj.biomech.model import morphology

        study.run_gait(
            params,
            preset=preset,
            morph=morphology("paper"),
            cfg=gait.GaitConfig(),
            out_dir=self.out / folder,
            command=self.command,
        )


def _theory(c: Context) -> None:
    from lizard_mj.three_link import model, study

    v = c.mode["theory_variants"]
    names = list(model.VARIANTS) if v == "all" else [v]
    study.run_variants(
        {n: model.variant(n) for n in names},
        c.out / "theory" / ("a" if c.quick else ""),
        quiet=True,
    )


def _gait(c: Context) -> None:
    from lizard_mj.biomech import gait

    c.gait(gait.preset("authors"), "authors", "gait")


def _optimize(c: Context) -> None:
    c.search("optimize", polish=True)


def _optimize_period(c: Context) -> None:
    c.search("optimize-free-period", polish=False, free_period=True)
    c.search("optimize-80ms", polish=False, period=REAL_PERIOD_S)


def _free_trunk(c: Context) -> None:
    from lizard_mj.biomech.free_search import optimize_free
    from lizard_mj.report_free import FREE_DIR

    for body in c.mode["free_bodies"]:
        optimize_free(
            c.out / FREE_DIR / body,
            body=body,
            budget=c.mode["free_budget"],
            impulse_weight=c.mode["free_impulse_weight"],
            seed=c.seed,
            workers=c.workers,
            quiet=c.quiet,
            command=c.command,
        )


def _fig10(c: Context) -> None:
    from lizard_mj.biomech import gait, sweeps
    from lizard_mj.biomech.parallel import EvalSpec, Evaluator

    folder = c.sweep_folder("fig10")
    with Evaluator(
        EvalSpec(timestep=defaults.FIG10_TIMESTEP), c.backend, c.workers, c.address
    ) as ev:
        sweeps.run_fig10(
            folder,
            ev,
            legs=gait.preset("authors"),
            amplitudes_deg=c.mode["fig10_amplitudes"],
            resolution=c.mode["fig10_resolution"],
            resume=c.resume,
            progress=not c.quiet,
            command=c.command,
        )
    c.swap_in("fig10", folder)


def _fig13(c: Context) -> None:
    from lizard_mj.biomech import gait, sweeps
    from lizard_mj.biomech.parallel import EvalSpec, Evaluator

    folder = c.sweep_folder("fig13")
    spec = EvalSpec(timestep=c.mode["fig13_timestep"])
    with Evaluator(spec, c.backend, c.workers, c.address) as ev:
        c.results["fig13"] = sweeps.run_fig13(
            folder,
            ev,
            start=gait.preset("authors"),
            amplitudes_deg=c.mode["fig13_amplitudes"],
            budget=c.mode["fig13_budget"],
            seed=c.seed,
            check_timestep=defaults.REFERENCE_TIMESTEP,
            resume=c.resume,
            progress=not c.quiet,
            command=c.command,
        )
    c.swap_in("fig13", folder)
    rows = c.results["fig13"]["rows"]
    c.results["fig13_top"] = max((r for r in rows if r["ok"]), key=lambda r: r["amplitude_deg"])


def _table5(c: Context) -> None:
    from lizard_mj.biomech import gait

    top = c.results["fig13_top"]
    params = gait.GaitParams.from_mapping({n: top[n] for n in gait.FREE_PERIOD_NAMES})
    c.gait(params, None, f"table5{c.tag}")


def _envs(c: Context) -> None:
    from lizard_mj.envs.policies import undulation_table

    (c.out / "envs").mkdir(exist_ok=True)
    table = {**undulation_table(c.seed), "versions": versions(), "command": c.command}
    write_atomic(c.out / "envs" / "undulate.json", to_json(table))


#: Suffixes of a sweep folder's successor while it is made, and of its predecessor in the swap.
NEXT, OLD = ".next", ".old"


def _finish_swap(folder: Path, done: Path | None = None) -> None:
    """Finish putting a finished sweep in place of ``folder`` (also after a kill mid-swap).

    The swap is two renames (``NAME`` to ``NAME.old``, ``NAME.next`` to ``NAME``) and the
    removal of ``NAME.old``; a kill between them leaves ``NAME.old``, from which this picks up.
    """
    old = folder.with_name(folder.name + OLD)
    nxt = done if done is not None else folder.with_name(folder.name + NEXT)
    if done is None and not old.exists():
        return
    if not folder.exists():
        nxt.rename(folder)
    if old.exists():
        shutil.rmtree(old)


def fig10_points(mode: dict) -> int:
    """The Fig 10 grid points of a mode: amplitude pairs times phase pairs."""
    return len(mode["fig10_amplitudes"]) ** 2 * mode["fig10_resolution"] ** 2


@dataclass(frozen=True)
class Stage:
    """One study of ``reproduce``: its timing key, its progress line and what it runs."""

    key: str
    title: Callable[[Context], str]
    run: Callable[[Context], None]


#: The studies in the order they run (a later stage may read an earlier one's results).
STAGES: tuple[Stage, ...] = (
    Stage("theory", lambda c: "three-link study (section 2)", _theory),
    Stage("gait", lambda c: "authors' preset on the 33-DOF model (Table 5, Fig 12)", _gait),
    Stage(
        "optimize",
        lambda c: f"CMA-ES search for the Eq 21 optimum (budget {c.mode['budget']}) + SLSQP polish",
        _optimize,
    ),
    Stage(
        "optimize_period",
        lambda c: (
            "the same search with the stride period free, and held at the real lizard's "
            f"{1e3 * REAL_PERIOD_S:g} ms (budget {c.mode['budget']} each)"
        ),
        _optimize_period,
    ),
    Stage(
        "free_trunk",
        lambda c: (
            "the lizard carrying its own weight: the Eq 21 search on the free trunk, body "
            f"{', '.join(c.mode['free_bodies'])} (budget {c.mode['free_budget']} each, the "
            f"weight's impulse priced at w_J {c.mode['free_impulse_weight']:g})"
        ),
        _free_trunk,
    ),
    Stage(
        "fig10",
        lambda c: f"Fig 10 sweep ({fig10_points(c.mode)} gaits)",
        _fig10,
    ),
    Stage(
        "fig13",
        lambda c: (
            f"Fig 13 sweep ({len(c.mode['fig13_amplitudes'])} amplitudes, legs and stride "
            "period re-optimised, up and back down)"
        ),
        _fig13,
    ),
    Stage(
        "table5",
        lambda c: (
            f"Table 5: the Fig 13 optimum at {c.results['fig13_top']['amplitude_deg']:g} deg "
            "in full"
        ),
        _table5,
    ),
    Stage(
        "envs", lambda c: "dm_control undulate task: the optimum's body sines as the policy", _envs
    ),
)


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    resume: bool = False,
    seed: int = 1,
    backend: str = "threads",
    workers: int | None = None,
    address: str | None = None,
    quiet: bool = False,
    mode: dict | None = None,
    crosscheck: Path | None = None,
) -> Path:
    """Run every study into ``out`` and write ``out/report.md``; returns its path.

    ``mode`` overrides entries of :data:`QUICK` / :data:`FULL` (grid sizes, budgets).
    ``crosscheck``: a ``crosscheck.json`` of ``lizard-mj crosscheck`` (it needs GNU Octave and
    the authors' code, so it is not run here); it is copied to ``out/crosscheck/`` and its
    table goes into the report.
    """
    out = writable_dir(Path(out))
    ctx = Context(
        out=out,
        quick=quick,
        resume=resume,
        seed=seed,
        backend=backend,
        workers=workers,
        address=address,
        quiet=quiet,
        mode={**(QUICK if quick else FULL), **(mode or {})},
        command=command_line(),
    )
    if crosscheck is not None:
        cc = read_crosscheck(Path(crosscheck))
        (out / "crosscheck").mkdir(exist_ok=True)
        write_atomic(out / "crosscheck" / "crosscheck.json", to_json(cc))
    timings: dict[str, float] = {}
    for i, stage in enumerate(STAGES, 1):
        t = time.perf_counter()
        if not quiet:
            print(f"[{i}/{len(STAGES)}] {stage.title(ctx)}", flush=True)
        stage.run(ctx)
        timings[stage.key] = time.perf_counter() - t
    return write_report(
        out,
        quick=quick,
        timings=timings,
        command=ctx.command,
        backend=backend,
        settings=ctx.mode,
    )
