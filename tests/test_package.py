"""The package as others get it: the wheel outside the checkout, its layout, its imports."""

import ast
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

import lizard_mj

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "lizard_mj"


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports() -> dict[str, set[str]]:
    """Module -> the lizard_mj modules it imports (anywhere in the file, functions included)."""
    mods = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            deps |= {t for t in targets if t in mods and t != name}
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    graph = _imports()
    # The graph is this package's: the layering the modules document is in it.
    assert "lizard_mj.biomech.plan" in graph["lizard_mj.biomech.sim"]
    assert "lizard_mj.biomech.mechanics" in graph["lizard_mj.envs.physics"]
    assert "lizard_mj.report" in graph["lizard_mj.reproduce"]
    # A package's __init__ importing its own modules is not a cycle of the layout; a module
    # importing back the package __init__ that imports it would be.
    assert _cycles(graph) == []


def test_the_library_never_imports_the_cli():
    graph = _imports()
    offenders = {
        m: sorted(d for d in deps if d.startswith("lizard_mj.cli"))
        for m, deps in graph.items()
        if not m.startswith("lizard_mj.cli")
    }
    assert {m: d for m, d in offenders.items() if d} == {}


def test_mujoco_gl_is_defaulted_in_one_place():
    hits = [p for p in PKG.rglob("*.py") if 'setdefault("MUJOCO_GL"' in p.read_text()]
    assert hits == [PKG / "__init__.py"]


def test_pyproject_lists_every_package_and_maps_the_models():
    """Every package on disk is in pyproject's list, and the models are mapped into the wheel."""
    import tomllib

    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {_module_name(p.parent) for p in PKG.rglob("__init__.py")}
    assert on_disk | {"lizard_mj.mjcf"} == set(tool["packages"])
    assert tool["package-dir"] == {"lizard_mj.mjcf": "mjcf"}
    assert (ROOT / "mjcf" / "__init__.py").is_file()
    assert {"*.xml", "README.md"} <= set(tool["package-data"]["lizard_mj.mjcf"])


def test_models_load_through_package_data():
    from lizard_mj.paths import mjcf_dir

    d = mjcf_dir()
    assert {p.name for p in d.glob("*.xml")} == {
        "lizard.xml",
        "scene.xml",
        "three_link.xml",
        "three_link_scene.xml",
    }
    # the body files hold their keyframes; the scenes add the world around them
    for body in ("lizard.xml", "three_link.xml"):
        assert "<keyframe>" in (d / body).read_text()
    for scene in ("scene.xml", "three_link_scene.xml"):
        text = (d / scene).read_text()
        assert "<keyframe>" not in text and "<include" in text and "<light" in text


def test_a_missing_model_folder_is_one_clear_error(monkeypatch, tmp_path):
    from lizard_mj.biomech import model
    from lizard_mj.errors import LizardInputError

    monkeypatch.setenv("LIZARD_MJ_MJCF", str(tmp_path / "nowhere"))
    with pytest.raises(LizardInputError, match="LIZARD_MJ_MJCF"):
        model.compile_model(model.morphology("paper"))


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel built from this checkout, installed into a fresh venv outside it.

    The dependencies come from the test environment's site-packages (a .pth line, which does
    not run that environment's editable-install hook), so nothing is downloaded.
    """
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a clean copy: setuptools' build/ never sees the checkout's files
    src.mkdir()
    for item in ("pyproject.toml", "README.md", "lizard_mj", "mjcf"):
        copy = shutil.copytree if (ROOT / item).is_dir() else shutil.copy2
        copy(
            ROOT / item,
            src / item,
            **({"ignore": shutil.ignore_patterns("__pycache__")} if (ROOT / item).is_dir() else {}),
        )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp / "dist"),
            str(src),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next((tmp / "dist").glob("lizard_mj-*.whl"))
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    where = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site = subprocess.run(
        [str(py), "-c", where], check=True, capture_output=True, text=True
    ).stdout.strip()
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "LIZARD_MJ_MJCF", "VIRTUAL_ENV")
    }
    work = tmp / "elsewhere"
    work.mkdir()
    return {"venv": venv, "py": py, "env": env, "work": work, "site": Path(site)}


@pytest.mark.slow
def test_wheel_gait_runs_outside_the_checkout(installed):
    exe = installed["venv"] / "bin" / "lizard-mj"
    r = subprocess.run(
        [str(exe), "gait", "--preset", "authors", "--out", "g", "--no-figures", "--quiet"],
        cwd=installed["work"],
        env=installed["env"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    rec = json.loads((installed["work"] / "g" / "gait.json").read_text())
    assert rec["cost_eq21"] > 0 and rec["mujoco_warnings"] == {}


@pytest.mark.slow
def test_wheel_import_and_envs_outside_the_checkout(installed):
    code = (
        "import json, lizard_mj, lizard_mj.envs as envs\n"
        "from lizard_mj.paths import mjcf_dir\n"
        "from lizard_mj.three_link import model as tl\n"
        "from lizard_mj.biomech import model as bm\n"
        "m3 = tl.compile_model(tl.variant('a')); m33 = bm.compile_model(bm.morphology('paper'))\n"
        "env = envs.load('run'); ts = env.reset()\n"
        "ts = env.step(env.action_spec().generate_value())\n"
        "print(json.dumps({'pkg': lizard_mj.__file__, 'mjcf': str(mjcf_dir()),"
        " 'nq': [m3.nq, m33.nq], 'reward': float(ts.reward)}))\n"
    )
    r = subprocess.run(
        [str(installed["py"]), "-c", code],
        cwd=installed["work"],
        env=installed["env"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert Path(out["pkg"]).is_relative_to(installed["site"])
    assert Path(out["mjcf"]).is_relative_to(installed["site"])
    assert not Path(out["pkg"]).is_relative_to(ROOT)
    assert out["nq"] == [5, 33]


def test_package_version_is_one_number():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["version"] == lizard_mj.__version__


def test_readme_is_a_front_door_and_its_links_resolve():
    import re

    readme = (ROOT / "README.md").read_text()
    lines = readme.splitlines()
    assert len(lines) <= 150
    assert "make run" in "\n".join(lines[:6]) and "make test" in "\n".join(lines[:6])
    for doc in (ROOT / "README.md", *(ROOT / "docs").glob("*.md")):
        for target in re.findall(r"\]\(([^)#]+)\)", doc.read_text()):
            if "://" not in target:
                assert (doc.parent / target).exists(), (doc.name, target)


def test_the_readme_layout_names_every_module():
    """The README's layout block names each package and module of the tree, and nothing else."""
    import re

    text = (ROOT / "README.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    words = set(re.findall(r"[a-z_0-9]+", block))
    for path in PKG.rglob("*.py"):
        if path.stem in ("__init__", "__main__") or path.parent.name == "cli":
            continue
        assert path.stem in words, f"README's layout block does not name {path.relative_to(ROOT)}"
    for sub in (p.parent.name for p in PKG.glob("*/__init__.py")):
        assert f"{sub}/" in block, sub
    for top in re.findall(r"^([a-z_]+/)", block, flags=re.M):
        assert (ROOT / top).is_dir(), top
