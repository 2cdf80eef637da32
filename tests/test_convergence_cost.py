"""``towelsim bench convergence --cost``: the conditions timed again in one run, and the
default chosen by those costs when they cover every candidate (synthetic rows, no
simulation)."""

from __future__ import annotations

import json

from test_bench_convergence import CONVERGED, REF, SPOT, _rows, _write, refused
from towelsim.experiments.bench import bench_convergence as bc
from towelsim.experiments.bench import convergence_cost as cc


def _campaign(tmp_path) -> None:
    """A reference (1.5 cm, the spot check agreeing) and two cheaper conditions that agree
    with it: by the campaign's costs `uniform_20mm` is the cheapest."""
    _write(
        tmp_path,
        _rows(REF, CONVERGED, 30, 40, seed=2),
        _rows(SPOT, CONVERGED, 30, 300, seed=2),
        _rows("uniform_20mm", CONVERGED, 30, 20, seed=2),
        _rows("multires_50_10", CONVERGED, 30, 25, seed=2),
    )


def _timed(tmp_path, walls: dict[str, float], piles: int = 3) -> None:
    where = cc.cost_dir(tmp_path)
    where.mkdir(exist_ok=True)
    _write(where, *(_rows(n, CONVERGED, piles, w, seed=2) for n, w in walls.items()))


def test_without_a_timing_run_the_default_is_the_cheapest_by_the_campaigns_costs(tmp_path):
    _campaign(tmp_path)
    s = bc.summary(tmp_path)
    assert s["reference"] == REF and s["default"] == "uniform_20mm"
    assert s["default_chosen_by"]["source"] == "campaign"
    assert s["cost_in_one_run"] is None


def test_costs_timed_in_one_run_choose_the_default_when_they_cover_every_candidate(tmp_path):
    _campaign(tmp_path)
    _timed(tmp_path, {"uniform_20mm": 60, "multires_50_10": 30})  # the reference is missing
    s = bc.summary(tmp_path)
    assert s["default"] == "uniform_20mm" and s["default_chosen_by"]["source"] == "campaign"
    _timed(tmp_path, {REF: 100})  # the spot check, at 305 s, cannot be cheapest
    s = bc.summary(tmp_path)
    assert s["default"] == "multires_50_10"
    basis = s["default_chosen_by"]
    assert basis["source"] == "one run"
    assert basis["costs"] == {REF: 105.0, "uniform_20mm": 65.0, "multires_50_10": 35.0}
    timed = s["cost_in_one_run"]
    assert timed["seeds"] == [bc.SEED0, bc.SEED0 + 1, bc.SEED0 + 2]
    assert timed["outcomes"] == {"compared": 18, "as_in_the_campaign": 18}
    bc.write_report(tmp_path, None, None)
    text = (tmp_path / "summary.md").read_text()
    assert "## Cost in one run" in text and "chosen by the one run's costs" in text


def test_the_timing_run_counts_the_tries_whose_outcome_differs_from_the_campaigns(tmp_path):
    _campaign(tmp_path)
    rows = _rows("uniform_20mm", CONVERGED, 2, 60, seed=2)
    rows[0] = dict(rows[0], gn=2)
    cc.cost_dir(tmp_path).mkdir()
    _write(cc.cost_dir(tmp_path), rows)
    timed = cc.one_run(tmp_path, bc.read_rows(tmp_path))
    assert timed["outcomes"] == {"compared": 4, "as_in_the_campaign": 3}
    # it decides if it has every candidate within NOISE_FACTOR of the campaign's cheapest
    assert cc.costs(timed, {"uniform_20mm": 25.0}) == {"uniform_20mm": 65.0}
    assert cc.costs(timed, {"uniform_20mm": 25.0, "uniform_15mm": 45.0}) is None
    assert cc.costs(timed, {"uniform_20mm": 25.0, "uniform_10mm": 305.0}) == {"uniform_20mm": 65.0}
    one_pile = cc.one_run(tmp_path, []) | {"conditions": {"uniform_20mm": {"piles": 1}}}
    assert cc.costs(one_pile, {"uniform_20mm": 25.0}) is None


def test_the_timing_run_goes_pile_by_pile_in_turn_and_resumes(tmp_path, monkeypatch):
    ran = []

    def pile_rows(c, seed, *args, checkpoint):
        ran.append((c.name, seed))
        return [dict(_rows(c.name, CONVERGED, 1, 1)[0], seed=seed)]

    monkeypatch.setattr(bc, "pile_rows", pile_rows)
    names = ["uniform_20mm", "multires_50_10_top15"]
    assert cc.run_cost(tmp_path, names, 2, None)
    assert ran == [(n, bc.SEED0 + j) for j in range(2) for n in names]
    assert not list(tmp_path.glob("*.jsonl"))  # the campaign's logs are not touched
    assert cc.run_cost(tmp_path, names, 3, None)
    assert ran[4:] == [(n, bc.SEED0 + 2) for n in names]
    assert not cc.run_cost(tmp_path, names, 4, stop_at=0.0)
    assert len(ran) == 6
    lines = (cc.cost_dir(tmp_path) / "uniform_20mm.jsonl").read_text().splitlines()
    assert [json.loads(line)["seed"] for line in lines] == [bc.SEED0 + j for j in range(3)]


def test_bad_cost_arguments_are_refused_before_anything_runs(tmp_path):
    refused(["--cost", "uniform_7mm", "--out", str(tmp_path)], "unknown conditions")
    refused(["--cost", "uniform_20mm", "--cost-piles", "0", "--out", str(tmp_path)], "cost-piles")


def test_a_condition_with_a_finer_top_towel_alone_is_never_the_default(tmp_path):
    """It is measured on first tries; the protocols pick a pile on, and from the second
    try its top is coarse cloth."""
    _write(
        tmp_path,
        _rows(REF, CONVERGED, 30, 40, seed=2),
        _rows(SPOT, CONVERGED, 30, 300, seed=2),
        _rows("multires_50_10_top15", CONVERGED, 30, 5, seed=2),  # agrees, and cheapest
    )
    assert not bc.CONDITIONS["multires_50_10_top15"].whole_pile
    assert bc.CONDITIONS["multires_50_10"].whole_pile and bc.CONDITIONS["uniform_20mm"].whole_pile
    s = bc.summary(tmp_path)
    assert s["reference"] == REF and s["default"] == REF
    assert s["default_chosen_by"]["first_tries_only"] == ["multires_50_10_top15"]
    assert "multires_50_10_top15" not in s["default_chosen_by"]["costs"]
    bc.write_report(tmp_path, None, None)
    text = (tmp_path / "summary.md").read_text()
    assert "`multires_50_10_top15` agree with the reference on a pile's first try" in text
