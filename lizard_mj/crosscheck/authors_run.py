"""Running the authors' MATLAB code (imationzzz/LizardSimulation) under GNU Octave.

Nothing of theirs is stored in this package: :func:`run_authors` reads their ``RunLizard.m``
from the folder the user names, writes a derived script into a temporary folder (their design
vector replaced by the gait asked for, their two inverse-dynamics calls kept only inside a
window of steps, the animation left out, a ``save`` of the state appended) and runs it with
``addpath`` on their folder. Skipping the torque calls outside the window leaves the
kinematics unchanged: their torques are never fed back into the state.

What the derived script saves, per step i (their arrays, their frames): ``Q``, ``q``, ``dq``,
``d2q`` (33 x n), ``Tor`` (33 x n), ``For`` (12 x n: left-foot then right-foot force and
moment slots), ``Cont`` (1 left, -1 right, 0 flight), ``Com`` (3 x n), ``LizHeight`` (their
ground height), ``PointJ1`` .. ``PointJ20`` (3 x n joint points).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lizard_mj.errors import LizardInputError

#: Steps per period in their code (PeriodNum) and periods run (RunLizard.m).
THEIR_STEPS = 1000
THEIR_PERIODS = 4

#: Files a snapshot of the authors' repository must hold for the cross-check.
REQUIRED_FILES = (
    "RunLizard.m",
    "PosJ.m",
    "COM.m",
    "COMNq.m",
    "DynEquAndVirJ.m",
    "ConDynEquAndVirJForHind.m",
    "A1Mat.m",
    "A15Mat.m",
    "gMat.m",
)

GET_REPO = (
    "get it with 'git clone https://github.com/imationzzz/LizardSimulation' and pass that folder"
)
GET_OCTAVE = "install GNU Octave (Debian/Ubuntu: 'apt-get install octave')"

# Their design vector line, their period settings and the two torque calls.
_X_LINE = re.compile(r"^x = \[[^\]]*\];[ \t]*$", re.M)
_PERIOD = re.compile(r"^PeriodTime = [0-9.eE+-]+;[ \t]*$", re.M)
_RUNNUM = re.compile(r"^RunNum = PeriodNum\*[0-9]+;[ \t]*$", re.M)
_TORQUE_CALL = re.compile(
    r"^[ \t]*(Tor|TorFor)\(:,i\) = (DynEquAndVirJ|ConDynEquAndVirJForHind)\(.*$", re.M
)
_ANIMATION = "%% Animation"
_LOOP = "for i=1:RunNum"

#: The morphology arrays of their RunLizard.m are read from it, not typed here.
_MORPH_NAMES = (
    "bodyM",
    "lforeM",
    "rforeM",
    "lhindM",
    "rhindM",
    "bodyL",
    "lforeL",
    "rforeL",
    "lhindL",
    "rhindL",
    "bodyW",
    "lforeW",
    "rforeW",
    "lhindW",
    "rhindW",
    "bodyH",
    "lforeH",
    "rforeH",
    "lhindH",
    "rhindH",
    "shopelP",
)
#: Their matrix functions' morphology arguments, in their order.
_MORPH_ARGS = ", ".join(_MORPH_NAMES)


def _octave_command(octave: str, repo: Path, folder: str, script: str) -> list[str]:
    """Octave running ``folder/script.m`` with their repository on its path."""
    return [
        octave,
        "--no-gui",
        "--quiet",
        "--no-window-system",
        "--eval",
        f"addpath('{repo}'); cd('{folder}'); {script}",
    ]


SAVED = (
    "Q",
    "q",
    "dq",
    "d2q",
    "Tor",
    "For",
    "Cont",
    "Com",
    "LizHeight",
    "T",
    *(f"PointJ{k}" for k in range(1, 21)),
)


def check_repo(path: str | Path) -> Path:
    """The folder of a snapshot of the authors' repository, or one clear error."""
    p = Path(path).expanduser()
    if not p.exists():
        raise LizardInputError(f"`authors_repo` {p}: no such folder; {GET_REPO}")
    if not p.is_dir():
        raise LizardInputError(f"`authors_repo` {p} is a file, not a folder; {GET_REPO}")
    missing = [f for f in REQUIRED_FILES if not (p / f).is_file()]
    if missing:
        raise LizardInputError(
            f"`authors_repo` {p} is not the authors' repository (imationzzz/LizardSimulation): "
            f"no {missing[0]}; {GET_REPO}"
        )
    return p.resolve()


def find_octave() -> str:
    """Path of the ``octave-cli`` (or ``octave``) program, or one clear error."""
    env = os.environ.get("LIZARD_MJ_OCTAVE")
    for cand in ([env] if env else []) + ["octave-cli", "octave"]:
        exe = shutil.which(cand)
        if exe:
            return exe
    raise LizardInputError(f"GNU Octave not found (octave-cli on PATH); {GET_OCTAVE}")


def derived_script(
    source: str, x: np.ndarray, *, periods: int, window: tuple[int, int], out_mat: str
) -> str:
    """Their RunLizard.m, made into the cross-check's run (see the module docstring).

    Args:
        source: Text of their RunLizard.m.
        x: Design vector (Table 4 order, rad).
        periods: Periods to run (theirs: 4).
        window: First and last step (1-based, inclusive) whose torques are computed.
        out_mat: Where the script saves its arrays (MAT v7).
    """
    for pat, what in (
        (_X_LINE, "design vector 'x = [...]'"),
        (_RUNNUM, "'RunNum = ...'"),
        (_PERIOD, "'PeriodTime = ...'"),
    ):
        if len(pat.findall(source)) != 1:
            raise LizardInputError(
                f"the authors' RunLizard.m has no single {what} line: not the published "
                f"version of imationzzz/LizardSimulation; {GET_REPO}"
            )
    if source.count(_ANIMATION) != 1 or source.count(_LOOP) != 1:
        raise LizardInputError(f"the authors' RunLizard.m is not the published version; {GET_REPO}")
    if len(_TORQUE_CALL.findall(source)) < 3:
        raise LizardInputError(f"the authors' RunLizard.m has no torque calls; {GET_REPO}")
    vec = "; ".join(repr(float(v)) for v in x)
    s = _X_LINE.sub(lambda _: f"x = [{vec}];", source)
    s = _RUNNUM.sub(lambda _: f"RunNum = PeriodNum*{int(periods)};", s)
    s = _TORQUE_CALL.sub(lambda m: f"if (i >= XC_W0) && (i <= XC_W1)\n{m.group(0)}\nend", s)
    s = s.replace(
        _LOOP,
        f"{_LOOP}\n    if mod(i, 200) == 0, printf('XC_STEP %d\\n', i); fflush(stdout); end",
        1,
    )
    s = s.split(_ANIMATION)[0]
    head = f"XC_W0 = {int(window[0])}; XC_W1 = {int(window[1])};\n"
    names = "', '".join(SAVED)
    tail = f"\nsave('-v7', '{out_mat}', '{names}');\nprintf('XC_DONE\\n');\n"
    return head + s + tail


@dataclass
class AuthorsRun:
    """Arrays of one run of the authors' code (their frames; steps along the last axis)."""

    arrays: dict[str, np.ndarray]
    x: np.ndarray
    periods: int
    window: tuple[int, int]
    seconds: float
    octave: str

    @property
    def points(self) -> np.ndarray:
        """Joint points J1..J20, shape (n, 20, 3) (m, their world frame)."""
        return np.stack([self.arrays[f"PointJ{k}"].T for k in range(1, 21)], axis=1)


def run_authors(
    repo: Path,
    x,
    *,
    periods: int = 4,
    window: tuple[int, int] = (0, -1),
    timeout: float = 3600.0,
    progress=None,
) -> AuthorsRun:
    """Run the authors' code for a gait under Octave and read its arrays back.

    Args:
        repo: Folder of their repository (:func:`check_repo`).
        x: Design vector (Table 4 order, rad).
        periods: Periods to run (their 4 by default; 1,000 steps each).
        window: (first, last) 1-based steps whose torques their code computes (about a
            second a step); (0, -1) for none.
        timeout: Seconds before the run is stopped.
        progress: Called with the step reached (their loop prints every 200 steps).

    Raises:
        LizardInputError: Octave missing, not their repository, or their code failing for
            this gait (its last line of output quoted).
    """
    import scipy.io

    repo = check_repo(repo)
    octave = find_octave()
    source = (repo / "RunLizard.m").read_text(encoding="utf-8", errors="replace")
    with tempfile.TemporaryDirectory(prefix="lizard-mj-octave-") as tmp:
        out_mat = os.path.join(tmp, "authors_run.mat")
        script = derived_script(
            source, np.asarray(x, float), periods=periods, window=window, out_mat=out_mat
        )
        (Path(tmp) / "lizard_xc_run.m").write_text(script, encoding="utf-8")
        cmd = _octave_command(octave, repo, tmp, "lizard_xc_run")
        t0 = time.perf_counter()
        lines: list[str] = []
        env = {**os.environ, "OCTAVE_HISTFILE": os.devnull}
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp, env=env
        )
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                lines.append(line.rstrip())
                if line.startswith("XC_STEP") and progress is not None:
                    progress(int(line.split()[1]))
                if time.perf_counter() - t0 > timeout:
                    proc.kill()
                    raise LizardInputError(f"the authors' code ran past {timeout:g} s; stopped")
            proc.wait()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        seconds = time.perf_counter() - t0
        if "XC_DONE" not in lines or not os.path.exists(out_mat):
            errs = [ln for ln in lines if ln.startswith("error:")] or lines[-1:] or ["no output"]
            raise LizardInputError(
                f"the authors' code failed for this gait under Octave: {errs[0][:200]}"
            )
        raw = scipy.io.loadmat(out_mat)
    arrays = {k: np.asarray(raw[k], dtype=float) for k in SAVED}
    arrays["Cont"] = arrays["Cont"].ravel()
    arrays["T"] = arrays["T"].ravel()
    arrays["LizHeight"] = arrays["LizHeight"].ravel()
    for k, v in arrays.items():
        if not np.all(np.isfinite(v)):
            raise LizardInputError(f"the authors' code gave non-finite {k} for this gait")
    return AuthorsRun(
        arrays=arrays,
        x=np.asarray(x, float),
        periods=periods,
        window=tuple(window),
        seconds=seconds,
        octave=octave,
    )


def octave_matrices(repo: Path, postures: np.ndarray, morph: dict) -> dict[str, np.ndarray]:
    """Their joint-space inertia A (sum of A1Mat..A15Mat) and gravity vector g at postures.

    Args:
        repo: Their repository folder.
        postures: Joint vectors in their convention, shape (k, 33).
        morph: Their RunLizard.m arrays ``bodyM``, ``lforeM``, ... (as lists).

    Returns:
        ``A`` (k, 33, 33) and ``g`` (k, 33).
    """
    import scipy.io

    repo = check_repo(repo)
    octave = find_octave()
    with tempfile.TemporaryDirectory(prefix="lizard-mj-octave-") as tmp:
        inp = os.path.join(tmp, "postures.mat")
        out = os.path.join(tmp, "matrices.mat")
        scipy.io.savemat(inp, {"P": np.asarray(postures, float), **morph})
        mats = " + ".join(
            f"A{k}Mat(virJ, bodyJ, lforeJ, rforeJ, lhindJ, rhindJ, {_MORPH_ARGS})"
            for k in range(1, 16)
        )
        script = f"""load('{inp}');
k = size(P, 1); A = zeros(k, 33, 33); g = zeros(k, 33);
for n = 1:k
  p = P(n, :);
  virJ = p(1:3); bodyJ = p(4:5); lforeJ = p(6:12); rforeJ = p(13:19);
  lhindJ = p(20:26); rhindJ = p(27:33);
  A(n, :, :) = {mats};
  g(n, :) = gMat(virJ, bodyJ, lforeJ, rforeJ, lhindJ, rhindJ, {_MORPH_ARGS});
end
save('-v7', '{out}', 'A', 'g');
printf('XC_DONE\\n');
"""
        (Path(tmp) / "lizard_xc_mats.m").write_text(script, encoding="utf-8")
        res = subprocess.run(
            _octave_command(octave, repo, tmp, "lizard_xc_mats"),
            capture_output=True,
            text=True,
            cwd=tmp,
            timeout=600,
        )
        if "XC_DONE" not in res.stdout or not os.path.exists(out):
            err = (res.stderr or res.stdout).strip().splitlines() or ["no output"]
            raise LizardInputError(
                f"the authors' inertia matrices failed under Octave: {err[0][:200]}"
            )
        raw = scipy.io.loadmat(out)
    return {
        "A": np.asarray(raw["A"], float).reshape(-1, 33, 33),
        "g": np.asarray(raw["g"], float).reshape(-1, 33),
    }


def read_morphology(repo: Path) -> dict[str, list[float]]:
    """The morphology arrays their RunLizard.m sets (the first, uncommented assignment each).

    Values are in SI units (their ``[..]*0.001`` applied).
    """
    source = (check_repo(repo) / "RunLizard.m").read_text(encoding="utf-8", errors="replace")
    out: dict[str, list[float]] = {}
    for name in _MORPH_NAMES:
        m = re.search(rf"^{name} = \[([^\]]*)\]\*0\.001;", source, re.M)
        if not m:
            raise LizardInputError(f"the authors' RunLizard.m sets no {name}; {GET_REPO}")
        out[name] = [float(v) * 1e-3 for v in m.group(1).split()]
    return out
