"""Does learning find the undulation? Seeds of ``train`` on ``undulate`` beside the references.

:func:`evaluate_policy` is ``lizard-mj evaluate``. :func:`run_study` (``make learn``) trains
one policy a seed (a seed folder whose ``train.json`` has the same settings is kept, not
retrained), evaluates each on the same episodes as the three reference policies of
:mod:`lizard_mj.envs.policies`, fits the learned waist and tail motion as sines and compares
it with the CMA-ES optimum's sines and the three-link model's S-shape; it writes
``learning.json`` and ``learning_curves.png`` and, with ``docs``, the learning section of
``docs/results.md`` (:mod:`.section`).
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from lizard_mj import paper
from lizard_mj.errors import LizardInputError
from lizard_mj.learn import motion, section
from lizard_mj.learn import policy as policy_mod
from lizard_mj.learn.trainer import CURVE_FILE, TrainSettings, plot_curves, read_curve
from lizard_mj.outputs import OutputSet, write_atomic
from lizard_mj.records import versions

#: Seeds of the episodes every policy is measured on (none is a training seed's episode).
EVAL_SEED0 = 2000


def _stats(xs: list[float]) -> tuple[float, float]:
    a = np.asarray(xs, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else math.nan


_MEASURES = ("return", "speed_m_s", "mean_sq_torque", "median_sq_torque", "first_stride_sq_torque")


def _summary(rows: list[dict]) -> dict:
    out = {}
    for k in _MEASURES:
        out[f"{k}_mean"], out[f"{k}_sd"] = _stats([r[k] for r in rows])
    return out


def _episodes(act, task: str, episodes: int, seed: int) -> tuple[list[dict], dict]:
    """Episodes ``seed``.. of ``act``, and the waist and tail sine fit over all of them."""
    rows, t, w, tl = [], [], [], []
    for k in range(episodes):
        r = policy_mod.episode(act, task, seed + k, record=True)
        s, skip = r.pop("series"), r.pop("skip")
        t.append(s["t"][skip:])
        w.append(s["waist"][skip:])
        tl.append(s["tail"][skip:])
        rows.append({"seed": seed + k, **r})
    fit = motion.fit(
        np.concatenate(t),
        {"waist": np.concatenate(w), "tail": np.concatenate(tl)},
        paper.GAIT_PERIOD,
    )
    return rows, fit


def evaluate_policy(folder: Path, episodes: int = 3, seed: int = 0) -> dict:
    """``lizard-mj evaluate``: a policy folder's episodes, their summary and its motion fit.

    Returns:
        ``task``, ``algo``, ``episodes`` (one row each: ``seed``, ``return``, ``speed_m_s``,
        ``mean_sq_torque``, ``steps``, ``terminated``), ``summary`` (mean and SD), ``motion``
        (:func:`motion.fit` over the episodes after their first stride) and, on ``undulate``,
        ``optimum_motion`` (the ``optimum`` preset's own sines).
    """
    from lizard_mj.biomech.gait import preset

    pol = policy_mod.load(folder)
    rows, fit = _episodes(lambda obs, t: pol.act(obs), pol.task, episodes, seed)
    res = {
        "policy": str(folder),
        "task": pol.task,
        "algo": pol.record["settings"]["algo"],
        "episodes": rows,
        "summary": _summary(rows),
        "motion": fit,
        "versions": versions(),
    }
    if pol.task == "undulate":
        res["optimum_motion"] = motion.of_gait(preset("optimum"), paper.GAIT_PERIOD)
    return res


#: Standard deviations (rad) of the white target noise :func:`exploration_noise` measures.
NOISE_STDS = (0.0, 0.003, 0.01, 0.03, 0.1)


def exploration_noise(seed: int = EVAL_SEED0, stds: tuple[float, ...] = NOISE_STDS) -> list[dict]:
    """A straight body (zero targets) plus white Gaussian target noise, one episode each.

    What a Gaussian policy's exploration costs on ``undulate``: its servos follow the rate of
    the target path, so noise from one 0.5 ms step to the next is torque.
    """
    rows = []
    for std in stds:
        rng = np.random.default_rng(seed)
        r = policy_mod.episode(
            lambda obs, t, std=std, rng=rng: rng.normal(0.0, std, 2), "undulate", seed
        )
        rows.append({"std_rad": std, **r})
    return rows


def _trained(folder: Path, settings: TrainSettings) -> policy_mod.Policy | None:
    """The finished policy in ``folder`` if ``settings`` and today's trainer made it, else None."""
    from lizard_mj.learn.algorithms import HYPERPARAMETERS

    try:
        pol = policy_mod.load(folder)
    except LizardInputError:
        return None
    same = (
        pol.record.get("settings") == asdict(settings)
        and pol.record.get("hyperparameters") == HYPERPARAMETERS[settings.algo]
    )
    return pol if same else None


def run_study(
    out: Path,
    docs: Path | None = None,
    seeds: tuple[int, ...] = (0, 1, 2),
    settings: TrainSettings | None = None,
    episodes: int = 3,
    theory_json: Path | None = None,
    progress: bool = True,
    noise_stds: tuple[float, ...] = NOISE_STDS,
) -> dict:
    """Train (or keep) one policy a seed into ``out/seed-K``, compare, write the section."""
    from lizard_mj.learn.trainer import train

    base = (settings or TrainSettings()).validate()
    if base.task != "undulate":
        raise LizardInputError("the learning study is on the undulate task")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for s in seeds:
        st = replace(base, seed=s)
        folder = out / f"seed-{s}"
        pol = _trained(folder, st)
        if pol is None:
            if progress:
                print(f"training seed {s} ({st.steps} steps) into {folder}", file=sys.stderr)
            train(st, folder, progress=progress)
            pol = policy_mod.load(folder)
        rows, fit = _episodes(
            lambda obs, t, pol=pol: pol.act(obs), "undulate", episodes, EVAL_SEED0
        )
        runs.append(
            {
                "seed": s,
                "folder": str(folder),
                "wall_s": pol.record["wall_s"],
                "train_steps_per_s": pol.record["train_steps_per_s"],
                "episodes": rows,
                "summary": _summary(rows),
                "motion": fit,
                "curve": read_curve(folder / CURVE_FILE),
            }
        )
    refs = {}
    for key, act in policy_mod.reference_acts().items():
        rows, fit = _episodes(act, "undulate", episodes, EVAL_SEED0)
        refs[key] = {"episodes": rows, "summary": _summary(rows), "motion": fit}
    res = {
        "settings": asdict(base),
        "hyperparameters": pol.record["hyperparameters"],
        "seeds": list(seeds),
        "evaluation_seeds": [EVAL_SEED0 + k for k in range(episodes)],
        "runs": runs,
        "learned": _summary([{k: r["summary"][f"{k}_mean"] for k in _MEASURES} for r in runs]),
        "references": refs,
        "three_link": _three_link(theory_json),
        "exploration_noise": exploration_noise(stds=noise_stds),
        "versions": versions(),
    }
    res["verdict"] = verdict(res)
    with OutputSet(out) as files:
        plot_curves(
            {f"seed {r['seed']}": r["curve"] for r in runs},
            {
                policy_mod.REFERENCES[k]: {
                    "return": r["summary"]["return_mean"],
                    "mean_sq_torque": r["summary"]["mean_sq_torque_mean"],
                }
                for k, r in refs.items()
            },
            files.path("learning_curves.png"),
            f"undulate, {base.algo.upper()}: deterministic evaluation",
        )
        files.write_json("learning.json", res)
        files.commit(last=["learning.json"])
    if docs is not None:
        write_section(res, out / "learning_curves.png", Path(docs))
    return res


def _three_link(theory_json: Path | None) -> dict | None:
    """The three-link variant (a) optimum in this chain's angles (from a file, or run here)."""
    if theory_json is not None:
        from lizard_mj.jsonfile import read_json

        rec = read_json(theory_json, "--theory")
    else:
        from lizard_mj.three_link.model import variant
        from lizard_mj.three_link.study import run_theory

        rec = run_theory("a", variant("a"), check_integrators=False, figures=False)
    return motion.three_link_as_chain(rec)


def verdict(res: dict) -> dict:
    """Whether the learned policies undulate as an S and how much of the torque saving they get.

    ``torque_share``: the learned mean Σ τ² saving over the straight body as a share of the
    optimum sines' saving (1: all of it); ``s_shaped``: every seed's body is an S more than
    half the time.
    """
    refs = res["references"]
    straight = refs["straight_body"]["summary"]["mean_sq_torque_mean"]
    best = refs["optimum_sines"]["summary"]["mean_sq_torque_mean"]
    learned = [r["summary"]["mean_sq_torque_mean"] for r in res["runs"]]
    shares = [(straight - x) / (straight - best) for x in learned]
    return {
        "torque_share": [float(s) for s in shares],
        "s_shaped": all(r["motion"]["s_shape_fraction"] > 0.5 for r in res["runs"]),
        "s_shape_fraction": [r["motion"]["s_shape_fraction"] for r in res["runs"]],
        "return_above_straight": [
            r["summary"]["return_mean"] - refs["straight_body"]["summary"]["return_mean"]
            for r in res["runs"]
        ],
    }


def _pm(mean: float, sd: float, fmt: str) -> str:
    return f"{mean:{fmt}} ± {sd:{fmt}}" if math.isfinite(sd) else f"{mean:{fmt}}"


def section_markdown(res: dict, figure: str) -> str:
    """The learning section of ``docs/results.md`` from :func:`run_study`'s record."""
    st, runs, refs, v = res["settings"], res["runs"], res["references"], res["verdict"]
    n = len(runs)
    walls = [r["wall_s"] for r in runs]
    lines = [
        f"## Learning to undulate: {st['algo'].upper()} on the `undulate` task",
        "",
        f"{n} seeds ({', '.join(str(s) for s in res['seeds'])}), {st['steps']:,} environment "
        f"steps each (0.5 ms; {st['steps'] // 600} episodes of 600), one environment, "
        f"{st['threads']} PyTorch thread; training took {min(walls) / 60:.1f}-"
        f"{max(walls) / 60:.1f} min a seed "
        f"({min(r['train_steps_per_s'] for r in runs):.0f}-"
        f"{max(r['train_steps_per_s'] for r in runs):.0f} steps/s inside the trainer). Every "
        f"policy below is measured on the same {len(res['evaluation_seeds'])} episodes (seeds "
        f"{res['evaluation_seeds'][0]}-{res['evaluation_seeds'][-1]}), the deterministic "
        "action; speed and Σ τ² after the first stride. Learned rows: mean ± SD over the "
        "seeds of each seed's episode mean.",
        "",
        "| waist and tail policy | return | speed (m/s) | mean Σ τ² (N² m²) | median Σ τ² "
        "(N² m²) | mean Σ τ² of the first stride (N² m²) |",
        "|---|---|---|---|---|---|",
    ]
    ls = res["learned"]
    lines.append(
        f"| learned ({st['algo'].upper()}, {n} seeds) "
        f"| {_pm(ls['return_mean'], ls['return_sd'], '.1f')} "
        f"| {_pm(ls['speed_m_s_mean'], ls['speed_m_s_sd'], '.3f')} "
        f"| {_pm(ls['mean_sq_torque_mean'], ls['mean_sq_torque_sd'], '.4g')} "
        f"| {_pm(ls['median_sq_torque_mean'], ls['median_sq_torque_sd'], '.4g')} "
        f"| {_pm(ls['first_stride_sq_torque_mean'], ls['first_stride_sq_torque_sd'], '.4g')} |"
    )
    for key, r in refs.items():
        s = r["summary"]
        lines.append(
            f"| {policy_mod.REFERENCES[key]} | {s['return_mean']:.1f} | {s['speed_m_s_mean']:.3f} "
            f"| {s['mean_sq_torque_mean']:.4g} | {s['median_sq_torque_mean']:.4g} "
            f"| {s['first_stride_sq_torque_mean']:.4g} |"
        )
    lines += [
        "",
        "The waist and tail motion fitted as A sin(2πt/T + b) after the first stride, phase b "
        "against the pelvis yaw sine; the 33-DOF chain's angles (posterior body relative to the "
        "anterior, tail relative to the posterior), so the body is an S when waist and tail "
        "have opposite signs. The three-link row is its variant (a) optimum mapped onto these "
        "angles (waist phase + π).",
        "",
        "| motion | waist (deg) | waist phase (rad) | tail (deg) | tail phase (rad) | S-shaped "
        "| sine fit rms waist / tail (deg) |",
        "|---|---|---|---|---|---|---|",
    ]

    def row(label: str, m: dict) -> str:
        rms = (
            f"{m['waist_fit_rms_deg']:.1f} / {m['tail_fit_rms_deg']:.1f}"
            if "waist_fit_rms_deg" in m
            else "-"
        )
        return (
            f"| {label} | {m['waist_amplitude_deg']:.1f} | {m['waist_phase_rad']:+.2f} "
            f"| {m['tail_amplitude_deg']:.1f} | {m['tail_phase_rad']:+.2f} "
            f"| {100 * m['s_shape_fraction']:.0f} % | {rms} |"
        )

    for r in runs:
        lines.append(row(f"learned, seed {r['seed']}", r["motion"]))
    lines.append(row("CMA-ES optimum's sines (`optimum`)", refs["optimum_sines"]["motion"]))
    if res.get("three_link"):
        lines.append(row("three-link optimum, variant (a)", res["three_link"]))
    shares = v["torque_share"]
    lines += ["", _verdict_text(v, shares), "", _return_text(res), ""]
    lines += [f"![Learning curves, undulate]({figure})", ""]
    lines += [
        "**What exploration costs here.** A straight body's targets plus white Gaussian noise, "
        "one episode each (the servos follow the rate of the target path, so step-to-step "
        f"noise is torque); the trainer's Gaussian starts at "
        f"{math.exp(res['hyperparameters']['policy_kwargs']['log_std_init']):.2g} rad:",
        "",
        "| noise SD (rad) | return | mean Σ τ² (N² m²) |",
        "|---|---|---|",
        *(
            f"| {r['std_rad']:g} | {r['return']:.1f} | {r['mean_sq_torque']:.4g} |"
            for r in res["exploration_noise"]
        ),
        "",
    ]
    return "\n".join(lines)


def _verdict_text(v: dict, shares: list[float]) -> str:
    got = ", ".join(f"{100 * s:.0f} %" for s in shares)
    fr = ", ".join(f"{100 * f:.0f} %" for f in v["s_shape_fraction"])
    if v["s_shaped"] and min(shares) > 0.5:
        head = "**Did learning find the undulation? Yes.**"
    elif max(shares) > 0:
        head = "**Did learning find the undulation? Not within this budget.**"
    else:
        head = "**Did learning find the undulation? No.**"
    return (
        f"{head} Of the torque the optimum's sines save against a straight body, the learned "
        f"policies save {got} (seed by seed); their bodies are S-shaped {fr} of the time "
        "(the optimum's sines: see the table). Where a share is below 100 % the policy stopped "
        "short of the torque-minimising sines; a negative share costs more than a straight body."
    )


def _return_text(res: dict) -> str:
    """Where the learned return comes from: the reward's shape against Eq 21's integrand."""
    st = res["references"]["straight_body"]["summary"]
    gains = ", ".join(f"{g:+.1f}" for g in res["verdict"]["return_above_straight"])
    rows = []
    for r in res["runs"]:
        s = r["summary"]
        rows.append(
            f"seed {r['seed']}: median {s['median_sq_torque_mean']:.3g}, mean "
            f"{s['mean_sq_torque_mean']:.3g}"
        )
    return (
        f"Against the straight body the learned returns differ by {gains} (seed by seed). A "
        "step's reward is exp(−Σ τ² / 0.4 N² m²) times the speed term, which saturates on a "
        "torque spike: a policy that lowers the typical step's torque at the price of rare "
        "spikes earns return while the mean Σ τ², Eq 21's integrand, grows. Straight body: "
        f"median {st['median_sq_torque_mean']:.3g}, mean {st['mean_sq_torque_mean']:.3g} N² m²; "
        + "; ".join(rows)
        + ". The first stride (the start transient, counted by the reward, not by the means "
        "above) is in the last column."
    )


def write_section(res: dict, figure_src: Path, docs: Path) -> Path:
    """Copy the curves to ``docs/results/`` and splice the section into ``docs/results.md``."""
    import shutil

    figs = docs / "results"
    figs.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(figure_src, figs / "learning_curves.png")
    page = docs / "results.md"
    text = page.read_text() if page.is_file() else "# Results\n"
    body = section_markdown(res, "results/learning_curves.png")
    write_atomic(page, section.splice(text, body))
    return page
