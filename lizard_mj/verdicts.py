"""The yes/no answers a ``reproduce`` report states, read back from its text.

A quick run answers the paper's questions on coarse grids and small budgets; each answer it
states must be the full study's, or say that its budget cannot settle it
(:data:`UNSETTLED`). :func:`of_report` reads the answers from a report's markdown (the full
study's is ``docs/results.md``), :func:`disagreements` lists where a quick run's differ.
"""

from __future__ import annotations

import re

from lizard_mj.report_free import QUESTION_I

#: Each question a report answers, by key: what it asks and how its answer reads.
QUESTIONS = {
    "s_shape": "Is the three-link optimum S-shaped (Fig 5)? yes / no",
    "optimum_lowers_cost": "Does the Eq 21 search find a gait below the authors' preset? "
    "lower / not lower",
    "fig10_waist_amplitude": "Does the waist's amplitude move the Fig 10 cost more than the "
    "tail's? agrees / disagrees (with the paper: it does)",
    "fig10_waist_phase": "Does the waist's phase spread the Fig 10 cost more than the tail's "
    "(the largest panel)? agrees / disagrees",
    "fig13_stride_lengthens": "Does the torque-minimising stride lengthen with the body's "
    "amplitude at a held 4 m/s (Fig 13)? yes / weakly / no / not settled",
    "free_undulation_lowers_cost": "On the free trunk, does the search with the waist and tail "
    "searched reach a lower objective (Eq 21 + w R, + w_J J^2 where the impulse is priced) than "
    "with the body held straight? yes / no",
}
#: The answer of a run whose budget cannot settle the question.
UNSETTLED = "not settled"

_ROW = r"^\| {label}[^\n]*\| (?P<v>{values}) \|[ \t]*$"
_PATTERNS = {
    "s_shape": r"^\| 3-link \(a\): S-shaped undulation \|[^|]*\|[^|]*\| (?P<v>yes|no) \|",
    "optimum_lowers_cost": r"^\| Eq 21 cost, our CMA-ES optimum [^\n]*× (?P<v>[0-9.]+) of the "
    r"authors' preset",
    "fig10_waist_amplitude": _ROW.format(
        label=re.escape("Fig 10: cost change with waist amplitude"), values="agrees|disagrees"
    ),
    "fig10_waist_phase": _ROW.format(
        label=re.escape("Fig 10: cost spread over waist phase"), values="agrees|disagrees"
    ),
    "fig13_stride_lengthens": r"\*\*Does the torque-minimising stride lengthen[^*]*\*\* "
    r"(?P<v>Yes|Weakly|No|Not settled)\b",
    "free_undulation_lowers_cost": rf"\*\*{re.escape(QUESTION_I)}\*\* (?P<v>Yes|No)\b",
}


def of_report(text: str) -> dict[str, str]:
    """The answers a report's markdown states, by :data:`QUESTIONS` key (lower case).

    A question the text does not answer is left out.
    """
    out = {}
    for key, pattern in _PATTERNS.items():
        m = re.search(pattern, text, flags=re.MULTILINE)
        if m is None:
            continue
        v = m.group("v")
        if key == "optimum_lowers_cost":
            v = "lower" if float(v) < 1.0 else "not lower"
        out[key] = v.lower()
    return out


def disagreements(quick: dict[str, str], full: dict[str, str]) -> list[str]:
    """Where a quick run's answers are not the full study's (nor :data:`UNSETTLED`).

    One line a question: every question of :data:`QUESTIONS` that the full study answers
    must be answered by the quick run, the same way or as not settled.
    """
    out = []
    for key in QUESTIONS:
        if key not in full:
            continue
        q = quick.get(key)
        if q is None:
            out.append(f"{key}: the quick run does not answer it (the full study: {full[key]})")
        elif q not in (full[key], UNSETTLED):
            out.append(f"{key}: the quick run answers {q!r}, the full study {full[key]!r}")
    return out
