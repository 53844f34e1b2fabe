"""report.md and its publication as docs/results.md."""

import json

import numpy as np

from lizard_mj import report


def test_publish_copies_every_figure_and_rewrites_its_link(tmp_path):
    out, docs = tmp_path / "run", tmp_path / "docs"
    (out / "gait").mkdir(parents=True)
    png = np.random.default_rng(0).bytes(64)
    (out / "gait" / "fig12_tiptoe.png").write_bytes(png)
    (out / "report.md").write_text("# r\n\n![Fig 12](gait/fig12_tiptoe.png)\n\ntext (a) [b](c)\n")
    path = report.publish(out, docs)
    text = path.read_text()
    assert path == docs / "results.md"
    assert "![Fig 12](results/gait_fig12_tiptoe.png)" in text and "[b](c)" in text
    assert (docs / "results" / "gait_fig12_tiptoe.png").read_bytes() == png
    assert not list(docs.glob("*.tmp"))


def test_envs_section_reads_the_undulate_table(tmp_path):
    (tmp_path / "envs").mkdir()
    rows = {"the optimum's own sines": {"return": 460.3, "steps": 600, "speed_m_s": 3.905,
                                        "mean_sq_torque": 0.009343}}  # fmt: skip
    (tmp_path / "envs" / "undulate.json").write_text(json.dumps({"seed": 0, "rows": rows}))
    lines = report._envs_section(tmp_path)
    assert "| the optimum's own sines | 460.3 | 3.905 | 0.009343 |" in lines
    assert report._envs_section(tmp_path / "nowhere") == []
