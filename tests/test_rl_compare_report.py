"""``rl_compare``'s results say whether the reward they compare depends on the mesh."""

from __future__ import annotations

import json


def test_results_carry_the_mesh_note(tmp_path):
    from towelsim.experiments.rl import rl_compare

    argv = ["--policies", "random", "--episodes", "1", "--num-towels", "1", "--max-tries", "1"]
    assert rl_compare.main([*argv, "--preset", "coarse", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "results.md").read_text().startswith("**Mesh-dependent, not a result:**")
    record = json.loads((tmp_path / "results.json").read_text())["mesh"]
    assert record == {**record, "mesh": "5 cm towels", "converged": False}
