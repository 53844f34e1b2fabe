"""Install size and time of the learning extra, against a JAX-based trainer: docs/learning.md.

Each candidate goes into a fresh virtual environment with pip's cache off (so every wheel is
fetched and unpacked), timed; its size is the environment's site-packages, split by the
largest packages. The ``rl`` candidate installs the versions requirements.lock pins.

Usage: python experiments/rl_install_size.py [--doc docs/learning.md] [--keep DIR]
       [--cpu-wheel torch-X+cpu-....whl]   (also measure the rl extra over a CPU-only PyTorch)
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RL = ("stable-baselines3", "shimmy", "gymnasium", "imageio")
#: The JAX alternative: skrl's JAX trainers (PPO, SAC, ...) on a Gymnasium environment.
JAX = ("skrl[jax]", "shimmy")
BEGIN, END = "<!-- install: written by experiments/rl_install_size.py -->", "<!-- /install -->"


def pinned(names: tuple[str, ...]) -> list[str]:
    """``names`` at requirements.lock's versions where it pins them."""
    lock = (ROOT / "requirements.lock").read_text()
    out = []
    for n in names:
        m = re.search(rf"^{re.escape(n)}==(\S+)", lock, re.M | re.I)
        out.append(f"{n}=={m.group(1)}" if m else n)
    return out


def du(path: Path) -> int:
    """Bytes under ``path``."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def measure(label: str, reqs: list[str], where: Path) -> dict:
    """Fresh venv in ``where``, pip install ``reqs`` without cache: seconds and bytes."""
    venv = where / label
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--no-cache-dir"]
    # The registry's wheels only, unless a wheel is named: not a folder of local ones.
    env = {**os.environ, "PIP_FIND_LINKS": ""}
    t = time.perf_counter()
    subprocess.run([*pip, *reqs], check=True, env=env)
    wall = time.perf_counter() - t
    site = next((venv / "lib").glob("python3*/site-packages"))
    sizes = {p.name: du(p) for p in site.iterdir() if p.is_dir()}
    top = sorted(sizes.items(), key=lambda kv: -kv[1])[:4]
    return {"label": label, "reqs": reqs, "wall_s": wall, "bytes": du(site), "largest": top}


def table(rows: list[dict]) -> str:
    lines = [
        "| candidate | pip install (fresh venv, no cache) | site-packages | largest parts |",
        "|---|---|---|---|",
    ]
    for r in rows:
        parts = ", ".join(f"{n} {b / 2**30:.2f} GiB" for n, b in r["largest"])
        reqs = " ".join(Path(q).name if q.endswith(".whl") else q for q in r["reqs"])
        lines.append(f"| `{reqs}` | {r['wall_s']:.0f} s | {r['bytes'] / 2**30:.2f} GiB | {parts} |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "learning.md", help="page to update")
    p.add_argument("--keep", type=Path, help="make the venvs here and keep them")
    p.add_argument(
        "--cpu-wheel", type=Path, help="a CPU-only PyTorch wheel to measure the extra on"
    )
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        where = args.keep or Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        rows = [measure("rl", pinned((*RL, "torch")), where), measure("jax", list(JAX), where)]
        if args.cpu_wheel is not None:
            rows.append(measure("cpu", [str(args.cpu_wheel), *RL], where))
    text = table(rows)
    print(text)
    page = args.doc.read_text() if args.doc.is_file() else ""
    block = f"{BEGIN}\n{text}\n{END}"
    if BEGIN in page:
        page = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: block, page, flags=re.S)
    else:
        page = f"{page.rstrip()}\n\n{block}\n"
    tmp_doc = args.doc.with_suffix(".md.tmp")
    tmp_doc.write_text(page)
    tmp_doc.replace(args.doc)
    print(f"wrote {args.doc}")


if __name__ == "__main__":
    main()
