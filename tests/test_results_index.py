"""``experiments/results/README.md`` lists every committed results folder, with its mesh and
whether it is a result, and every folder it links exists."""

from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "experiments" / "results"


def _rows() -> dict[str, list[str]]:
    rows = {}
    for line in (RESULTS / "README.md").read_text().splitlines():
        m = re.match(r"\| \[`([\w.-]+)/`\]\(([^)]+)\) \|(.*)\|$", line)
        if m:
            rows[m.group(1)] = [m.group(2)] + [c.strip() for c in m.group(3).split(" | ")]
    return rows


def test_every_results_folder_is_listed_and_every_link_resolves():
    folders = {p.name for p in RESULTS.iterdir() if p.is_dir() and not p.name.startswith(".")}
    rows = _rows()
    assert set(rows) == folders
    for name, (link, _what, mesh, verdict) in rows.items():
        assert (RESULTS / link).exists(), link
        assert link.startswith(f"{name}/")
        assert mesh and verdict


def test_tries_on_cloth_that_is_not_converged_are_marked_mesh_dependent():
    from towelsim.reporting.mesh import CONVERGED_PRESETS

    # these runs are of the 5 cm cloth (``coarse``), which the benchmark never found converged
    assert "coarse" not in CONVERGED_PRESETS
    for name in ("paper_protocol_pinch_coarse", "compare_pinch_coarse_5towels", "rl_ppo"):
        assert _rows()[name][3].startswith("mesh-dependent, not a result")
