"""The free-trunk pages that experiments write from a record: the committed page is the record's."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    ("script", "name"),
    [
        ("compliant_stance", "free_trunk_compliant"),
        ("compliant_stance", "free_trunk_timed"),
        ("balance_feedback", "free_trunk_balance"),
        ("balance_feedback", "free_trunk_placement"),
        ("balance_feedback", "free_trunk_timed_placement"),
    ],
)
def test_a_committed_page_is_its_record_rendered(script, name, monkeypatch):
    """Not re-typed: the page in docs/ is what its experiment writes from docs/results/."""
    monkeypatch.syspath_prepend(str(ROOT / "experiments"))  # where their ``pages`` is
    spec = importlib.util.spec_from_file_location(script, ROOT / "experiments" / f"{script}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rec = json.loads((ROOT / "docs" / "results" / f"{name}.json").read_text())
    doc = f"docs/{name}.md"
    page = module.page(rec, rec["command"] + f" --doc {doc}")
    assert page == (ROOT / doc).read_text()
