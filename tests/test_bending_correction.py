"""``experiments/studies/bending_correction.py``: the bending correction per spacing that
makes the simulated cantilever read the cited bending length."""

from __future__ import annotations

import json

import pytest
from towelsim.experiments.studies import bending_correction as bcs

from towelsim.sim.towels import TOWEL


def test_the_correction_makes_the_cantilever_read_the_cited_value_and_fades_with_the_mesh():
    coarse, fine = bcs.correction(TOWEL, 0.03), bcs.correction(TOWEL, 0.01)
    for row in (coarse, fine):
        assert row["converged"] and abs(row["corrected_ratio"] - 1.0) <= bcs.TOLERANCE
        assert row["plain_ratio"] < 1.0 < row["rigidity_factor"]
    # the discrete hinge under-reads less on the finer mesh, so it needs less correction
    assert fine["plain_ratio"] > coarse["plain_ratio"]
    assert 1.0 < fine["rigidity_factor"] < coarse["rigidity_factor"]
    assert coarse["rigidity_factor"] == pytest.approx(coarse["c_in_over_cited"] ** 3, rel=1e-3)


def test_the_study_writes_its_table_and_refuses_a_spacing_that_is_not_positive(tmp_path, capsys):
    out = tmp_path / "bc.json"
    assert bcs.main(["--spacings", "30", "--no-drape", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["kind"], r["spacing_mm"]) for r in rows] == [("towel", 30.0), ("square_towel", 30.0)]
    assert "| towel | 30 mm |" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="positive"):
        bcs.main(["--spacings", "0"])
