"""The lock (requirements.lock, installed by `make setup`) agrees with pyproject.toml."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent


def _lock() -> dict[str, tuple[str, list[str]]]:
    """Package -> (pinned version, its hashes), from requirements.lock."""
    text = (ROOT / "requirements.lock").read_text()
    out = {}
    for block in re.split(r"\n(?=[A-Za-z0-9])", text):
        m = re.match(r"([A-Za-z0-9_.\-]+)==([^\s\\;]+)", block)
        if m:
            out[canonicalize_name(m.group(1))] = (
                m.group(2),
                re.findall(r"sha256:[0-9a-f]{64}", block),
            )
    return out


def _requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    return [Requirement(r) for r in reqs]


def test_every_requirement_is_pinned_in_the_lock_within_its_range():
    lock = _lock()
    assert len(lock) > 20
    for req in _requirements():
        name = canonicalize_name(req.name)
        assert name in lock, f"{req.name} is in pyproject.toml but not in requirements.lock"
        version, hashes = lock[name]
        assert req.specifier.contains(version, prereleases=True), (
            f"requirements.lock pins {req.name}=={version}, outside pyproject's {req.specifier}"
        )
        assert hashes, f"{req.name} has no hash in requirements.lock"


def test_every_locked_package_has_a_hash_and_one_version():
    text = (ROOT / "requirements.lock").read_text()
    names = re.findall(r"^([A-Za-z0-9_.\-]+)==", text, flags=re.M)
    assert len(names) == len({canonicalize_name(n) for n in names})
    for name, (_, hashes) in _lock().items():
        assert hashes, name
    assert "--extra-index-url" not in text and "--find-links" not in text
