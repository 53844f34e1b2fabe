"""Our Fig 10 grid against the authors' own Fig 10 data (their 15 spreadsheets).

Their repository ships the panels as ``Fig.10 i_j.xlsx`` (i the waist amplitude's place,
vertical in the paper's figure; j the tail's; 40 x 40 each, rows the waist phase, columns the
tail phase). Three things the paper leaves open are settled by the data or tried in turn:

* **the axes**: in every panel of the first row (i = 1) the cost does not change down a
  column to the last bit, and in every panel of the first column (j = 1) not along a row.
  So rows are the waist phase, columns the tail phase, and the first amplitude is zero:
  their grid is 0, a, 2a, 3a (the 0 / 0 panel, one number, is the one not shipped), against
  the 10, 20, 30, 40 deg of our ``sweep fig10`` default.
* **the phase convention**: their phase may enter as ours does (sin(wt + b)), with the opposite
  sign, with the tail turned by half a cycle (a tail amplitude of the other sign) or both;
  :data:`CONVENTIONS`, each scored.
* **the amplitudes' values**, which the files do not hold: compare a sweep made on
  ``--amplitudes 0 10 20 30`` with their places one to one.

Nothing of theirs is copied: the spreadsheets are read from the checkout the user names, with
the standard library (an .xlsx is a zip of XML).
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from lizard_mj.errors import LizardInputError

#: Their panel files, by (waist place, tail place), 1-based; (1, 1) is not shipped.
PLACES = tuple((i, j) for i in range(1, 5) for j in range(1, 5) if (i, j) != (1, 1))
RESOLUTION = 40
_NS = "{http://schemas.openxmlformats.org/spreadsheetml/2006/main}"
#: Phase conventions: name -> (waist sign, waist shift, tail sign, tail shift), shifts in
#: cycles. Their phase index k (phase 2 pi k / 40) is read as our phase sign 2 pi k / 40 +
#: 2 pi shift: the sine may run the other way (sin(wt - b)), or a joint have the other sign
#: (half a cycle), each joint on its own: 16 conventions.
CONVENTIONS = {
    (
        f"waist {'-' if sw < 0 else '+'}b{' + 180 deg' if hw else ''}, "
        f"tail {'-' if st < 0 else '+'}b{' + 180 deg' if ht else ''}"
    ): (sw, hw, st, ht)
    for sw in (1, -1)
    for hw in (0.0, 0.5)
    for st in (1, -1)
    for ht in (0.0, 0.5)
}
#: Ours (sin(wt + b), the amplitudes' signs as ours).
AS_OURS = "waist +b, tail +b"


def _cell(ref: str) -> tuple[int, int]:
    letters = re.match(r"[A-Z]+", ref).group(0)
    col = 0
    for ch in letters:
        col = col * 26 + ord(ch) - 64
    return int(ref[len(letters) :]) - 1, col - 1


def read_sheet(data: bytes) -> np.ndarray:
    """The numbers of an .xlsx file's first sheet as an array (NaN where empty)."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            root = ET.fromstring(z.read("xl/worksheets/sheet1.xml"))
    except (zipfile.BadZipFile, KeyError, ET.ParseError) as exc:
        raise LizardInputError(f"not a spreadsheet of numbers ({exc})") from None
    cells = {}
    for c in root.iter(f"{_NS}c"):
        v = c.find(f"{_NS}v")
        if v is not None and c.get("t") in (None, "n"):
            cells[_cell(c.get("r"))] = float(v.text)
    if not cells:
        raise LizardInputError("a spreadsheet with no numbers")
    out = np.full([max(k[n] for k in cells) + 1 for n in (0, 1)], np.nan)
    for (r, c), v in cells.items():
        out[r, c] = v
    return out


def read_authors_fig10(repo: Path) -> dict[tuple[int, int], np.ndarray]:
    """Their 15 panels (40 x 40, N^2 m^2) from a checkout, by (waist place, tail place)."""
    panels = {}
    for i, j in PLACES:
        path = Path(repo) / f"Fig.10 {i}_{j}.xlsx"
        if not path.is_file():
            raise LizardInputError(f"{path}: missing (is {repo} a LizardSimulation checkout?)")
        try:
            a = read_sheet(path.read_bytes())
        except LizardInputError as exc:
            raise LizardInputError(f"{path}: {exc}") from None
        if a.shape != (RESOLUTION, RESOLUTION) or not np.isfinite(a).all():
            raise LizardInputError(f"{path}: expected {RESOLUTION} x {RESOLUTION} numbers")
        panels[(i, j)] = a
    return panels


def axes_evidence(panels: dict) -> dict:
    """How much each panel changes along its rows and columns (relative peak-to-peak)."""
    out = {}
    for (i, j), a in panels.items():
        out[f"{i}_{j}"] = {
            "down_columns": float(np.ptp(a, axis=0).max() / a.mean()),
            "along_rows": float(np.ptp(a, axis=1).max() / a.mean()),
        }
    return out


def read_our_table(path: Path) -> list[dict]:
    """The rows of a finished ``sweep fig10`` table (``fig10.parquet``), or one clear error."""
    from lizard_mj.store import read_table

    path = Path(path)
    if not path.is_file():
        raise LizardInputError(f"`fig10` {path}: no such file (a sweep fig10's fig10.parquet)")
    try:
        rows, meta = read_table(path)
    except Exception as exc:  # pyarrow's errors for a file that is not a table
        raise LizardInputError(f"`fig10` {path}: not a parquet table ({exc})") from None
    if meta.get("sweep") != "fig10":
        raise LizardInputError(f"`fig10` {path}: not a sweep fig10 table")
    return rows


def _ours_by_panel(rows: list[dict]) -> tuple[list[float], int, dict]:
    amps = sorted({r["waist_amplitude_deg"] for r in rows})
    if sorted({r["tail_amplitude_deg"] for r in rows}) != amps or len(amps) != 4:
        raise LizardInputError("the Fig 10 table must have the same 4 waist and tail amplitudes")
    phases = sorted({round(r["waist_phase_rad"], 9) for r in rows})
    n = len(phases)
    if RESOLUTION % n:
        raise LizardInputError(f"the table's resolution {n} must divide {RESOLUTION}")
    grid = {}
    for r in rows:
        if not r.get("ok", True):
            continue
        key = (amps.index(r["waist_amplitude_deg"]) + 1, amps.index(r["tail_amplitude_deg"]) + 1)
        g = grid.setdefault(key, np.full((n, n), np.nan))
        bw = round(r["waist_phase_rad"] / (2 * math.pi) * n) % n
        bt = round(r["tail_phase_rad"] / (2 * math.pi) * n) % n
        g[bw, bt] = r["cost_eq21"]
    return amps, n, grid


def _their_index(convention: str, n: int):
    """Where our n x n phases sit in their 40 x 40 panel under a convention (an ``ix_``).

    Our phase 2 pi k / n is their index (sign k 40 / n + shift 40) mod 40, each joint.
    """
    sw, hw, st, ht = CONVENTIONS[convention]
    k = np.arange(n) * (RESOLUTION // n)
    iw = (sw * k + round(hw * RESOLUTION)) % RESOLUTION
    it = (st * k + round(ht * RESOLUTION)) % RESOLUTION
    return np.ix_(iw, it)


def _spread(a: np.ndarray) -> float:
    """A panel's spread: its largest over its least value, less one."""
    return float(np.nanmax(a) / np.nanmin(a) - 1.0)


def compare(rows: list[dict], panels: dict) -> dict:
    """Our Fig 10 table (``sweep fig10`` rows) against their panels, per phase convention.

    For each convention: the Spearman rho of every panel (ours against theirs at the same
    phases; a panel that is constant in one axis on their side is compared along the other),
    their mean; and once for the table: the waist's dominance (the spread, max / min - 1, of
    the largest-waist smallest-tail panel over that of the smallest-waist largest-tail one),
    and the largest panel's spread, ours beside theirs.
    """
    amps, n, ours = _ours_by_panel(rows)
    if n % 2:
        raise LizardInputError(f"the table's resolution must be even (half a cycle), got {n}")
    step = RESOLUTION // n
    conventions = {}
    for name in CONVENTIONS:
        rhos = {}
        index = _their_index(name, n)
        for place, theirs in panels.items():
            mine = ours.get(place)
            if mine is None:
                continue
            t = theirs[index]
            ok = np.isfinite(mine)
            rho = spearmanr(mine[ok], t[ok]).statistic if np.ptp(t[ok]) > 0 else math.nan
            rhos[f"{place[0]}_{place[1]}"] = float(rho)
        vals = [v for v in rhos.values() if math.isfinite(v)]
        conventions[name] = {"per_panel_rho": rhos, "mean_rho": float(np.mean(vals))}
    best = max(conventions, key=lambda c: conventions[c]["mean_rho"])

    def dominance(grid: dict) -> float:
        return _spread(grid[(4, 1)]) / _spread(grid[(1, 4)])

    # theirs at the phases we sampled (the same set under every convention for an even n),
    # and at all of their own
    sampled = {p: a[::step, ::step] for p, a in panels.items()}
    return {
        "our_amplitudes_deg": amps,
        "our_resolution": n,
        "conventions": conventions,
        "best_convention": best,
        "waist_dominance": {
            "ours": dominance(ours),
            "theirs": dominance(sampled),
            "theirs_all_phases": dominance(panels),
        },
        "largest_panel_spread": {
            "ours": _spread(ours[(4, 4)]),
            "theirs": _spread(sampled[(4, 4)]),
            "theirs_all_phases": _spread(panels[(4, 4)]),
        },
        "panel_spread": {
            f"{i}_{j}": {"ours": _spread(ours[(i, j)]), "theirs": _spread(sampled[(i, j)])}
            for i, j in PLACES
            if (i, j) in ours
        },
        "axes_evidence": axes_evidence(panels),
    }


def markdown(result: dict, table: str) -> str:
    """The Fig 10 section of ``crosscheck.md``."""
    best = result["best_convention"]
    conv = result["conventions"]
    ours = conv[AS_OURS]
    amps = ", ".join(f"{a:g}" for a in result["our_amplitudes_deg"])
    ev = result["axes_evidence"]
    first_row = max(ev[f"1_{j}"]["down_columns"] for j in (2, 3, 4))
    first_col = max(ev[f"{i}_1"]["along_rows"] for i in (2, 3, 4))
    lines = [
        "## Fig 10 against the authors' own data",
        "",
        f"Our table: `{table}` (amplitudes {amps} deg, {result['our_resolution']} phases an "
        "axis), against their 15 spreadsheets `Fig.10 i_j.xlsx` at the same phases. In their "
        f"first-row panels the cost changes down a column by at most {first_row:.1e} of its "
        f"mean, in their first-column panels along a row by at most {first_col:.1e}: rows are "
        "the waist phase, columns the tail's, and their first amplitude is zero.",
        "",
        "| phase convention (their b read as) | mean per-panel Spearman rho |",
        "|---|---|",
    ]
    for name, c in sorted(conv.items(), key=lambda kv: -kv[1]["mean_rho"]):
        mark = " (best)" if name == best else (" (ours)" if name == AS_OURS else "")
        lines.append(f"| {name}{mark} | {c['mean_rho']:+.3f} |")
    b = conv[best]["per_panel_rho"]
    lines += [
        "",
        f"Per panel under `{best}` (waist place _ tail place): "
        + ", ".join(f"{k} {v:+.2f}" for k, v in b.items())
        + f"; as ours: mean {ours['mean_rho']:+.3f}.",
        "",
        "| | ours | theirs |",
        "|---|---|---|",
        f"| waist dominance (spread of panel 4_1 over 1_4) | "
        f"{result['waist_dominance']['ours']:.2f} | {result['waist_dominance']['theirs']:.2f} |",
        f"| spread of the largest panel 4_4 (max / min - 1) | "
        f"{result['largest_panel_spread']['ours']:.2f} | "
        f"{result['largest_panel_spread']['theirs']:.2f} |",
        "",
        "A phase convention only relabels a panel's phases: it moves no panel's extremes. So the "
        "spreads and the dominance above are those of every convention, and no phase "
        "convention of this model gives theirs: our largest panel spreads "
        f"{result['largest_panel_spread']['ours'] / result['largest_panel_spread']['theirs']:.0f}"
        " times as much as theirs. The order of the landscape is another matter: read as "
        f"`{best}`, theirs ranks the phases as ours does (mean rho "
        f"{conv[best]['mean_rho']:+.2f}).",
        "",
    ]
    return "\n".join(lines)


def figure(rows: list[dict], panels: dict, result: dict, path: Path) -> None:
    """Three panels of ours beside theirs (read by the best convention), each min-max scaled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, n, ours = _ours_by_panel(rows)
    index = _their_index(result["best_convention"], n)
    places = [(4, 1), (1, 4), (4, 4)]
    fig, axes = plt.subplots(2, 3, figsize=(10, 6.4))
    for c, place in enumerate(places):
        for r, (who, a) in enumerate((("ours", ours[place]), ("theirs", panels[place][index]))):
            ax = axes[r, c]
            im = ax.imshow(a, origin="lower", extent=(0, 360, 0, 360), cmap="viridis")
            ax.set_title(f"{who}: panel {place[0]}_{place[1]}", fontsize=9)
            ax.set_xlabel("tail phase (deg, ours)")
            ax.set_ylabel("waist phase (deg, ours)")
            fig.colorbar(im, ax=ax, shrink=0.8, label="Eq 21 (N$^2$ m$^2$)")
    fig.suptitle(f"Fig 10: ours and the authors' data read as {result['best_convention']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
