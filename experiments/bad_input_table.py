"""Every command against bad input: each case must stop with exit status 2 and one line.

Runs ``lizard-mj`` in a child process for each case (bad flags, bad parameter files, bad model
and reference folders, a folder another run holds, ...) and checks: exit status 2, exactly
one line on stderr, starting ``lizard-mj: error:``, no traceback, nothing left behind in an
output folder the run created. Writes the table (case, command, exit status, the line the
user sees) as markdown; exits 1 if any case fails the check (the tests run it).

Usage: python experiments/bad_input_table.py [--doc docs/bad_inputs.md] [--jobs N]
"""

from __future__ import annotations

import argparse
import fcntl
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _files(tmp: Path) -> dict[str, Path]:
    """The bad files the cases read."""
    f = {}
    f["dir"] = tmp / "a_folder.json"
    f["dir"].mkdir()
    f["latin1"] = tmp / "latin1.json"
    f["latin1"].write_bytes(b'{"waist_phase": "\xff\xfe"}')
    f["bigint"] = tmp / "bigint.json"
    f["bigint"].write_text('{"waist_amplitude": ' + "9" * 5000 + "}")
    f["fakerepo"] = tmp / "LizardSimulation"  # their file names, none of their code
    f["fakerepo"].mkdir()
    from lizard_mj.crosscheck.authors_run import REQUIRED_FILES

    for name in REQUIRED_FILES:
        (f["fakerepo"] / name).write_text("% not theirs\n")
    f["badjson"] = tmp / "bad.json"
    f["badjson"].write_text("{waist_amplitude: 1")
    import json

    good = {
        "waist_amplitude": 0.3,
        "waist_phase": 1.4,
        "tail_amplitude": -0.7,
        "tail_phase": 3.3,
        "hip_z_amplitude": 0.38,
        "hip_z_offset": -0.15,
        "hip_x_amplitude": 0.14,
        "hip_y_amplitude": -0.54,
        "knee_amplitude": -0.31,
    }
    for name, change in (
        ("unknown", {"wiast_amplitude": 0.1}),
        ("hugephase", {"waist_phase": 1e308}),
        ("bigamp", {"tail_amplitude": 2.0}),
        ("string", {"knee_amplitude": "x"}),
        ("longperiod", {"period_s": 0.5}),
        ("textperiod", {"period_s": "80ms"}),
        ("nanvalue", None),
    ):
        path = tmp / f"{name}.json"
        if change is None:
            path.write_text(json.dumps(good).replace("0.3,", "NaN,", 1))
        else:
            path.write_text(json.dumps({**good, **change}))
        f[name] = path
    f["badmjcf"] = tmp / "mjcf"
    f["badmjcf"].mkdir()
    for p in (ROOT / "mjcf").glob("*.xml"):
        (f["badmjcf"] / p.name).write_text(p.read_text())
    (f["badmjcf"] / "lizard.xml").write_text("<mujoco><worldbody><body name=")
    f["badref"] = tmp / "reference"
    f["badref"].mkdir()
    shared = ROOT.parent / "shared" / "reference"
    for name in (
        "fig4a_grf_x.csv",
        "fig4b_grf_y.csv",
        "fig6a_waist_angle.csv",
        "fig6b_tail_angle.csv",
    ):
        src = shared / name
        text = src.read_text() if src.is_file() else "t,v,w\n0,0,0\n1,1,1\n"
        (f["badref"] / name).write_text(text)
    (f["badref"] / "fig6a_waist_angle.csv").write_text("phase,real,model\n0,1,x\n1,2,3\n")
    f["nanref"] = tmp / "nanref"
    f["nanref"].mkdir()
    for p in f["badref"].iterdir():
        (f["nanref"] / p.name).write_text(p.read_text())
    (f["nanref"] / "fig6a_waist_angle.csv").write_text("phase,real,model\n0,1,2\n1,nan,3\n2,3,4\n")
    # a sweep folder whose meta is gone, and one whose meta is not JSON
    f["nometa"] = tmp / "nometa"
    (f["nometa"] / "fig10.parts").mkdir(parents=True)
    (f["nometa"] / "fig10.parts" / "part-000001-1.parquet").write_bytes(b"PAR1")
    f["badmeta"] = tmp / "badmeta"
    f["badmeta"].mkdir()
    (f["badmeta"] / "fig10.meta.json").write_text("{oops")
    f["held"] = tmp / "held"
    f["held"].mkdir()
    # a key twice, nesting past the parser, a device, a pipe, a file too large to be ours
    f["dupkey"] = tmp / "dupkey.json"
    f["dupkey"].write_text(json.dumps(good)[:-1] + ', "waist_amplitude": 0.5}')
    f["deep"] = tmp / "deep.json"
    f["deep"].write_text("[" * 100000 + "]" * 100000)
    f["fifo"] = tmp / "fifo.json"
    os.mkfifo(f["fifo"])
    f["huge"] = tmp / "huge.json"
    with open(f["huge"], "wb") as h:
        h.truncate(17 << 20)  # sparse: 17 MiB on paper, nothing on disk
    # folders whose commit journal a reader must not execute and a writer must refuse
    from lizard_mj.outputs import JOURNAL_FORMAT, JOURNAL_NAME

    f["pending"] = tmp / "pending"
    f["pending"].mkdir()
    (f["pending"] / "gait.json").write_text(json.dumps({"params": good}))
    (f["pending"] / ".tmp-1-gait.json").write_text(json.dumps({"params": good}))
    (f["pending"] / JOURNAL_NAME).write_text(
        json.dumps({"format": JOURNAL_FORMAT, "renames": [[".tmp-1-gait.json", "gait.json"]]})
    )
    f["crafted"] = tmp / "crafted"
    f["crafted"].mkdir()
    (f["crafted"] / JOURNAL_NAME).write_text(
        json.dumps({"format": JOURNAL_FORMAT, "renames": [[str(f["dupkey"]), str(tmp / "x")]]})
    )
    f["badjournal"] = tmp / "badjournal"
    f["badjournal"].mkdir()
    (f["badjournal"] / JOURNAL_NAME).write_text("{half a journ")
    # model folders that lack a joint, a site the stance weld needs, a body, a servo's joint
    for key, file, old, new in (
        ("nojoint", "lizard.xml", 'joint name="hind_left_knee"', 'joint name="hind_left_knie"'),
        ("nosite", "lizard.xml", 'site name="hind_left_anchor"', 'site name="hind_left_ankor"'),
        ("nobody", "lizard.xml", 'body name="hind_left_tibia"', 'body name="hind_left_tibio"'),
        ("nothreelink", "three_link.xml", 'joint name="waist"', 'joint name="wiast"'),
    ):
        f[key] = tmp / key
        f[key].mkdir()
        for p in (ROOT / "mjcf").glob("*.xml"):
            text = p.read_text()
            if p.name == file:
                assert old in text, (file, old)
                text = text.replace(old, new, 1)
            (f[key] / p.name).write_text(text)
    return f


def cases(f: dict[str, Path], tmp: Path) -> list[tuple[str, list[str], dict]]:
    """(what, argv after lizard-mj, extra environment) for every bad input."""
    o = str(tmp / "out")  # an output folder no case should leave behind
    no_check = ["--no-integrator-check", "--no-figures", "--quiet"]
    ev = ["--evaluate", "28", "-3.12", "28", "3.12"]
    return [
        ("unknown three-link variant", ["theory", "--variant", "z", "--out", o], {}),
        ("zero length", ["theory", "--lengths", "0", "42", "84", "--out", o], {}),
        ("negative mass", ["theory", "--masses", "-1", "4", "2", "--out", o], {}),
        ("NaN amplitude", ["theory", "--evaluate", "nan", "0", "0", "0", "--out", o], {}),
        ("infinite amplitude", ["theory", "--evaluate", "1e400", "0", "0", "0", "--out", o], {}),
        ("unknown integrator", ["theory", "--integrator", "leapfrog", "--out", o], {}),
        ("step that does not divide Tp", ["theory", *ev, "--timestep", "7e-4", "--out", o], {}),
        ("negative warm-up", ["theory", "--warmup-periods", "-1", "--out", o], {}),
        ("zero threads", ["theory", "--threads", "0", "--out", o], {}),
        ("100000 threads", ["theory", "--threads", "100000", "--out", o], {}),
        ("video not .mp4", ["theory", *ev, *no_check, "--video", "x.avi", "--out", o], {}),
        (
            "video folder missing",
            ["theory", *ev, *no_check, "--video", str(tmp / "nowhere" / "x.mp4"), "--out", o],
            {},
        ),
        ("bad --grm-max", ["theory", "--grm-max", "lots", "--out", o], {}),
        (
            "malformed reference CSV",
            ["theory", *ev, *no_check, "--out", o],
            {"LIZARD_MJ_REFERENCE": str(f["badref"])},
        ),
        (
            "NaN in a reference CSV",
            ["theory", *ev, *no_check, "--out", o],
            {"LIZARD_MJ_REFERENCE": str(f["nanref"])},
        ),
        (
            "output under a file",
            ["gait", "--preset", "authors", "--out", str(f["latin1"] / "sub")],
            {},
        ),
        ("unknown preset", ["gait", "--preset", "fastest", "--out", o], {}),
        ("trunk of another kind", ["gait", "--trunk", "hover", "--out", o], {}),
        (
            "free trunk, mu 0",
            ["gait", "--preset", "authors", "--trunk", "free", "--mu", "0", "--out", o],
            {},
        ),
        ("free trunk, mu NaN", ["gait", "--trunk", "free", "--mu", "nan", "--out", o], {}),
        (
            "free trunk, contact time constant 0.02 s",
            [
                "gait",
                "--preset",
                "authors",
                "--trunk",
                "free",
                "--contact-timeconst",
                "0.02",
                "--out",
                o,
            ],
            {},
        ),
        (
            "free trunk, residuals 2",
            ["gait", "--preset", "authors", "--trunk", "free", "--residuals", "2", "--out", o],
            {},
        ),
        (
            "free trunk, stance stiffness 0",
            [
                "gait",
                "--preset",
                "authors",
                "--trunk",
                "free",
                "--stance-stiffness",
                "0",
                "--out",
                o,
            ],
            {},
        ),
        (
            "free trunk, stance depth 2 mm",
            [
                "gait",
                "--preset",
                "authors",
                "--trunk",
                "free",
                "--stance-depth",
                "2e-3",
                "--out",
                o,
            ],
            {},
        ),
        (
            "free trunk, sweep phase 4 rad",
            [
                "gait",
                "--preset",
                "authors",
                "--trunk",
                "free",
                "--stance-sweep-phase",
                "4",
                "--out",
                o,
            ],
            {},
        ),
        (
            "rail gait given a stance depth",
            ["gait", "--preset", "authors", "--stance-depth", "1e-4", "--out", o],
            {},
        ),
        (
            "rail search given a free yaw",
            ["optimize", "--free-yaw", "--out", o],
            {},
        ),
        (
            "free trunk, a gait that falls over",
            ["gait", "--preset", "optimum", "--trunk", "free", "--residuals", "0", "--out", o],
            {},
        ),
        (
            "free-trunk search, negative residual weight",
            ["optimize", "--trunk", "free", "--residual-weight", "-1", "--out", o],
            {},
        ),
        (
            "free-trunk search, impulse weight NaN",
            ["optimize", "--trunk", "free", "--impulse-weight", "nan", "--out", o],
            {},
        ),
        (
            "rail search given --impulse-weight",
            ["optimize", "--impulse-weight", "10", "--out", o],
            {},
        ),
        (
            "free-trunk search with --polish",
            ["optimize", "--trunk", "free", "--polish", "--out", o],
            {},
        ),
        ("rail sweep given --mu", ["sweep", "fig10", "--mu", "2", "--out", o], {}),
        (
            "free-trunk sweep, mu 0",
            ["sweep", "fig10", "--trunk", "free", "--mu", "0", "--out", o],
            {},
        ),
        (
            "free-trunk sweep, a connect stance",
            ["sweep", "fig10", "--trunk", "free", "--stance", "connect", "--out", o],
            {},
        ),
        (
            "free-trunk fig13 given --no-warm-start",
            ["sweep", "fig13", "--trunk", "free", "--no-warm-start", "--out", o],
            {},
        ),
        (
            "crosscheck --no-gaits without --fig10",
            ["crosscheck", "--authors-repo", str(f["fakerepo"]), "--no-gaits", "--out", o],
            {},
        ),
        (
            "crosscheck --fig10 not a table",
            [
                "crosscheck",
                "--authors-repo",
                str(f["fakerepo"]),
                "--no-gaits",
                "--fig10",
                str(f["badjson"]),
                "--out",
                o,
            ],
            {},
        ),
        ("params file missing", ["gait", "--params", str(tmp / "none.json"), "--out", o], {}),
        ("params file is a folder", ["gait", "--params", str(f["dir"]), "--out", o], {}),
        ("params file not UTF-8", ["gait", "--params", str(f["latin1"]), "--out", o], {}),
        ("5000-digit integer", ["gait", "--params", str(f["bigint"]), "--out", o], {}),
        ("params file not JSON", ["gait", "--params", str(f["badjson"]), "--out", o], {}),
        ("unknown gait parameter", ["gait", "--params", str(f["unknown"]), "--out", o], {}),
        ("phase 1e308 rad", ["gait", "--params", str(f["hugephase"]), "--out", o], {}),
        ("amplitude over 90 deg", ["gait", "--params", str(f["bigamp"]), "--out", o], {}),
        ("parameter not a number", ["gait", "--params", str(f["string"]), "--out", o], {}),
        ("NaN parameter", ["gait", "--params", str(f["nanvalue"]), "--out", o], {}),
        (
            "period 500 ms in a params file",
            ["gait", "--params", str(f["longperiod"]), "--out", o],
            {},
        ),
        ("period not a number", ["gait", "--params", str(f["textperiod"]), "--out", o], {}),
        ("gait period 500 ms", ["gait", "--preset", "authors", "--period", "0.5", "--out", o], {}),
        ("held period 10 ms", ["optimize", "--period", "0.01", "--out", o], {}),
        ("held period NaN", ["optimize", "--period", "nan", "--out", o], {}),
        (
            "period both held and free",
            ["optimize", "--period", "0.08", "--free-period", "--out", o],
            {},
        ),
        ("fig13 passes 3", ["sweep", "fig13", "--passes", "3", "--out", o], {}),
        ("fig10 given --fixed-period", ["sweep", "fig10", "--fixed-period", "--out", o], {}),
        (
            "unknown morphology",
            ["gait", "--preset", "authors", "--morphology", "gecko", "--out", o],
            {},
        ),
        ("zero time step", ["gait", "--preset", "authors", "--timestep", "0", "--out", o], {}),
        ("one period", ["gait", "--preset", "authors", "--periods", "1", "--out", o], {}),
        (
            "RK4 on the 33-DOF model",
            ["gait", "--preset", "authors", "--integrator", "RK4", "--out", o],
            {},
        ),
        (
            "model folder missing",
            ["gait", "--preset", "authors", "--out", o],
            {"LIZARD_MJ_MJCF": str(tmp / "no_models")},
        ),
        (
            "model folder broken",
            ["gait", "--preset", "authors", "--out", o],
            {"LIZARD_MJ_MJCF": str(f["badmjcf"])},
        ),
        (
            "folder held by another run",
            ["gait", "--preset", "authors", "--out", str(f["held"])],
            {},
        ),
        ("budget below one generation", ["optimize", "--budget", "5", "--out", o], {}),
        ("negative seed", ["optimize", "--seed", "-1", "--out", o], {}),
        ("seed 2^32", ["optimize", "--seed", "4294967296", "--out", o], {}),
        ("seed 0 (pycma: from the clock)", ["optimize", "--seed", "0", "--out", o], {}),
        ("negative restarts", ["optimize", "--restarts", "-1", "--out", o], {}),
        ("sigma0 over one box", ["optimize", "--sigma0", "2", "--out", o], {}),
        ("NaN speed", ["optimize", "--speed", "nan", "--out", o], {}),
        ("zero workers", ["optimize", "--workers", "0", "--out", o], {}),
        ("10000 workers", ["optimize", "--workers", "10000", "--out", o], {}),
        (
            "Ray head not answering",
            ["optimize", "--backend", "ray", "--address", "ray://127.0.0.1:9", "--out", o],
            {},
        ),
        (
            "malformed Ray address",
            ["optimize", "--backend", "ray", "--address", "nohost", "--out", o],
            {},
        ),
        ("address without Ray", ["optimize", "--address", "127.0.0.1:9", "--out", o], {}),
        ("fig10 given --speed", ["sweep", "fig10", "--speed", "3", "--out", o], {}),
        ("fig10 given --budget", ["sweep", "fig10", "--budget", "1", "--out", o], {}),
        ("fig13 given --resolution", ["sweep", "fig13", "--resolution", "4", "--out", o], {}),
        ("fig13 given --no-warm-start", ["sweep", "fig13", "--no-warm-start", "--out", o], {}),
        ("NaN --flush-every", ["sweep", "fig10", "--flush-every", "nan", "--out", o], {}),
        ("negative --flush-every", ["sweep", "fig10", "--flush-every", "-1", "--out", o], {}),
        ("amplitude 70 deg", ["sweep", "fig10", "--amplitudes", "70", "--out", o], {}),
        ("fig13 budget below one generation", ["sweep", "fig13", "--budget", "5", "--out", o], {}),
        ("resume without meta", ["sweep", "fig10", "--resume", "--out", str(f["nometa"])], {}),
        (
            "resume with corrupt meta",
            ["sweep", "fig10", "--resume", "--out", str(f["badmeta"])],
            {},
        ),
        ("video not .mp4", ["render", "--preset", "authors", "--out", str(tmp / "x.avi")], {}),
        (
            "video folder missing",
            ["render", "--preset", "authors", "--out", str(tmp / "nowhere" / "x.mp4")],
            {},
        ),
        (
            "zero width",
            ["render", "--preset", "authors", "--width", "0", "--out", str(tmp / "w.mp4")],
            {},
        ),
        (
            "unknown camera",
            ["render", "--preset", "authors", "--camera", "fish", "--out", str(tmp / "c.mp4")],
            {},
        ),
        (
            "zero fps",
            ["render", "--preset", "authors", "--fps", "0", "--out", str(tmp / "f.mp4")],
            {},
        ),
        (
            "render params a folder",
            ["render", "--params", str(f["dir"]), "--out", str(tmp / "p.mp4")],
            {},
        ),
        ("train task unknown", ["train", "--task", "fly", "--out", o], {}),
        ("train steps 0", ["train", "--steps", "0", "--out", o], {}),
        ("train seed negative", ["train", "--seed", "-1", "--out", o], {}),
        ("evaluate a folder that is no policy", ["evaluate", "--policy", str(f["dir"])], {}),
        ("evaluate episodes 0", ["evaluate", "--policy", str(f["dir"]), "--episodes", "0"], {}),
        (
            "render a folder that is no policy",
            ["render", "--policy", str(f["dir"]), "--out", str(tmp / "pol.mp4")],
            {},
        ),
        ("reproduce seed 0", ["reproduce", "--seed", "0", "--out", o], {}),
        (
            "cross-check file missing",
            ["reproduce", "--crosscheck", str(tmp / "none.json"), "--out", o],
            {},
        ),
        (
            "cross-check file not JSON",
            ["reproduce", "--crosscheck", str(f["badjson"]), "--out", o],
            {},
        ),
        (
            "unknown stance contact",
            ["gait", "--preset", "authors", "--stance", "glue", "--out", o],
            {},
        ),
        ("reproduce zero workers", ["reproduce", "--workers", "0", "--out", o], {}),
        ("unknown command", ["swim", "--out", o], {}),
        ("a key given twice", ["gait", "--params", str(f["dupkey"]), "--out", o], {}),
        ("params nested 100000 deep", ["gait", "--params", str(f["deep"]), "--out", o], {}),
        ("params from a device", ["gait", "--params", "/dev/zero", "--out", o], {}),
        ("params from a pipe", ["gait", "--params", str(f["fifo"]), "--out", o], {}),
        ("params file of 17 MiB", ["gait", "--params", str(f["huge"]), "--out", o], {}),
        (
            "cross-check file with a key twice",
            ["reproduce", "--crosscheck", str(f["dupkey"]), "--out", o],
            {},
        ),
        (
            "params beside an unfinished commit",
            ["gait", "--params", str(f["pending"] / "gait.json"), "--out", o],
            {},
        ),
        (
            "journal naming files elsewhere",
            ["gait", "--preset", "authors", "--out", str(f["crafted"])],
            {},
        ),
        ("malformed journal", ["gait", "--preset", "authors", "--out", str(f["badjournal"])], {}),
        (
            "time step 1e-9 s (559 GiB of arrays)",
            ["gait", "--preset", "authors", "--timestep", "1e-9", "--out", o],
            {},
        ),
        ("three-link step 1e-12 s", ["theory", "--timestep", "1e-12", "--out", o], {}),
        (
            "model folder lacks a joint",
            ["gait", "--preset", "authors", "--out", o],
            {"LIZARD_MJ_MJCF": str(f["nojoint"])},
        ),
        (
            "model folder lacks a stance site",
            ["gait", "--preset", "authors", "--out", o],
            {"LIZARD_MJ_MJCF": str(f["nosite"])},
        ),
        (
            "model folder lacks a body",
            ["optimize", "--budget", "10", "--out", o],
            {"LIZARD_MJ_MJCF": str(f["nobody"])},
        ),
        (
            "three-link model lacks a joint",
            ["theory", *ev, *no_check, "--out", o],
            {"LIZARD_MJ_MJCF": str(f["nothreelink"])},
        ),
        (
            "video of 360,000 frames of 4096 x 4096",
            [
                "render",
                "--preset",
                "authors",
                "--width",
                "4096",
                "--height",
                "4096",
                "--periods",
                "50",
                "--slowdown",
                "1000",
                "--fps",
                "240",
                "--out",
                str(tmp / "big.mp4"),
            ],
            {},
        ),
        (
            "three-link video too large",
            [
                "theory",
                *ev,
                *no_check,
                "--video",
                str(tmp / "big.mp4"),
                "--width",
                "4096",
                "--height",
                "4096",
                "--slowdown",
                "1000",
                "--fps",
                "240",
                "--out",
                o,
            ],
            {},
        ),
        ("--docs the same as --out", ["reproduce", "--docs", o, "--out", o], {}),
        (
            "output inside a held folder",
            ["gait", "--preset", "authors", "--out", str(f["held"] / "gait")],
            {},
        ),
        (
            "video inside a held folder",
            ["render", "--preset", "authors", "--out", str(f["held"] / "run.mp4")],
            {},
        ),
    ]


def run_case(case, tmp: Path, root: Path) -> dict:
    what, argv, env = case
    r = subprocess.run(
        [sys.executable, "-m", "lizard_mj.cli", *argv],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=300,
        cwd=tmp,
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    left = (tmp / "out").exists()
    ok = (
        r.returncode == 2
        and len(lines) == 1
        and lines[0].startswith("lizard-mj: error:")
        and "Traceback" not in r.stderr
        and not left
    )
    return {
        "case": what,
        "command": "lizard-mj "
        + " ".join(a if len(a) < 40 else a[:18] + "…" + a[-18:] for a in argv).replace(
            str(root), "TMP"
        ),
        "exit": r.returncode,
        "line": (lines[0] if len(lines) == 1 else r.stderr.strip()).replace(str(root), "TMP"),
        "ok": ok,
        "left_output": left,
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--doc", type=Path, default=None, help="write the table as markdown here")
    ap.add_argument("--jobs", type=int, default=4, help="cases run at once (default 4)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        files = _files(tmp)
        # Another run "holds" this folder: the lock, with our pid in it, for the whole table.
        fd = os.open(files["held"] / ".lizard-mj.lock", os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, f"{os.getpid()}\n".encode())
        all_cases = cases(files, tmp)
        # each case gets its own working folder so that "out" is never shared
        work = []
        for i, _ in enumerate(all_cases):
            d = tmp / f"case{i:02d}"
            d.mkdir()
            work.append(d)
        with ThreadPoolExecutor(args.jobs) as pool:
            rows = list(
                pool.map(
                    lambda cw: run_case(
                        (
                            cw[0][0],
                            [a.replace(str(tmp / "out"), str(cw[1] / "out")) for a in cw[0][1]],
                            cw[0][2],
                        ),
                        cw[1],
                        tmp,
                    ),
                    zip(all_cases, work, strict=True),
                )
            )
        os.close(fd)
        # nothing the cases did may have moved a file or left a lock behind
        problems = []
        if (tmp / "x").exists() or not files["dupkey"].exists():
            problems.append("a journal naming files elsewhere renamed one")
        if not (files["pending"] / ".tmp-1-gait.json").exists():
            problems.append("reading a parameter file executed its folder's journal")
        held = files["held"] / ".lizard-mj.lock"
        problems += [f"left a lock: {q}" for q in tmp.rglob("*.lock") if q != held]
    bad = [r for r in rows if not r["ok"]]
    table = ["| case | command | exit | what the user sees |", "|---|---|---|---|"]
    for r in rows:
        line = r["line"].replace("|", "\\|")
        table.append(f"| {r['case']} | `{r['command'].replace('|', '/')}` | {r['exit']} | {line} |")
    text = "\n".join(
        [
            "# Bad input: one line and exit status 2",
            "",
            "Written by `python experiments/bad_input_table.py --doc docs/bad_inputs.md`: "
            f"{len(rows)} cases, {len(rows) - len(bad)} stop with exit status 2 and one line, "
            "no traceback, no output folder or lock file left behind and no file moved. TMP is "
            "the script's temporary folder.",
            "",
            *table,
            "",
        ]
    )
    if args.doc:
        args.doc.write_text(text)
    for r in bad:
        print(f"FAILED: {r['case']}: exit {r['exit']}, left output {r['left_output']}: {r['line']}")
    for problem in problems:
        print(f"FAILED: {problem}")
    print(f"{len(rows)} cases, {len(bad)} failed")
    return 1 if bad or problems else 0


if __name__ == "__main__":
    sys.exit(main())
