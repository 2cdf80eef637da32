"""``experiments/studies/drop_warnings.py``: MuJoCo's warnings and the wall time of a pile's
drop, per condition, on the same seeded piles."""

import json

import pytest
from towelsim.experiments.studies import drop_warnings as dw

from towelsim.errors import ConfigError


def test_bad_input_is_refused_before_any_drop():
    with pytest.raises(ConfigError, match="unknown conditions"):
        dw.run(["uniform_50mm", "no_such_mesh"], [5006])
    with pytest.raises(ConfigError, match="start at seed"):
        dw.run(["uniform_50mm"], [12])
    with pytest.raises(ConfigError, match="at least 1"):
        dw.run(["uniform_50mm"], [5006], towels=0)


def test_one_towel_under_both_cloths(tmp_path):
    out = tmp_path / "w.json"
    dw.main(["--conditions", "uniform_50mm", "uniform_50mm_bc", "--seeds", "5006",
             "--towels", "1", "--json", str(out)])  # fmt: skip
    rows = json.loads(out.read_text())["rows"]
    assert [r["condition"] for r in rows] == ["uniform_50mm", "uniform_50mm_bc"]
    for r in rows:
        pile = (r["seed"], r["towels"], r["scene"], r["towel"])
        assert pile == (5006, 1, "basket", "square_towel")
        assert r["drop_s"] > 0 and r["sim_s"] > 0
        assert all(isinstance(n, int) and n > 0 for n in r["warnings"].values())
    # the corrected cloth is a different cloth: it does not fall the same way
    assert rows[0]["sim_s"] != rows[1]["sim_s"] or rows[0]["warnings"] != rows[1]["warnings"]
