"""``towelsim bench convergence``: the report's JSON, the choice of reference and default,
and resuming, on synthetic try rows (no simulation)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from towelsim.experiments.bench import bench_convergence as bc


def _rows(
    name: str, caught: dict[str, float], piles: int, wall: float, seed: int = 0, pile: float = 10.0
) -> list:
    """Rows of condition ``name``: per planner a caught share (each catch a GN = 1)."""
    c = bc.CONDITIONS[name]
    rng = np.random.default_rng(seed)
    rows = []
    for pile_seed, towels, scene, towel in bc.pile_set(piles):
        for planner in bc.PLANNERS:
            hit = bool(rng.random() < caught[planner])
            rows.append(
                {
                    "condition": name,
                    "pile_spacing": c.pile_spacing,
                    "grasp_spacing": c.grasp_spacing,
                    "seed": pile_seed,
                    "towels": towels,
                    "scene": scene,
                    "towel": towel,
                    "planner": planner,
                    "gn": 1 if hit else 0,
                    "failure": "none" if hit else "empty_grasp",
                    "caught": hit,
                    "wall_s": wall,
                    "sim_s": 3.0,
                    "pile_s": pile,
                }
            )
    return rows


def _write(tmp_path, *groups) -> None:
    for rows in groups:
        path = bc.log_path(tmp_path, rows[0]["condition"])
        with path.open("a") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)


CONVERGED = {"highest_point": 0.5, "convex_wrinkle": 0.6}
#: the spot check (the finest uniform condition) and the mesh it rules on
SPOT, REF = bc.uniform_ladder()[:2]


def test_the_json_has_the_fields_the_issue_names(tmp_path):
    _write(tmp_path, _rows("uniform_50mm", {"highest_point": 0.0, "convex_wrinkle": 0.1}, 30, 2))
    s = bc.write_report(tmp_path, "experiments/results/some_run", tmp_path / "copy.json")
    assert {"reference", "default", "protocol_run", "conditions", "pile20"} <= set(s)
    c = s["conditions"]["uniform_50mm"]
    assert c["grasp_spacing_mm"] == 50.0 and c["pile_spacing_mm"] == 50.0 and c["tries"] == 60
    assert set(c["gn"]) == {"0", "1", "2+"} and sum(c["gn"].values()) == 60
    assert set(c["planners"]) == set(bc.PLANNERS)
    assert {"tries", "caught", "gn1"} <= set(c["planners"]["highest_point"])
    assert isinstance(c["try_s_median"], float)
    kinds = c["by_kind"]
    assert kinds["towel=square_towel"]["tries"] + kinds["towel=towel"]["tries"] == 60
    assert kinds["towels=3"]["tries"] + kinds["towels=5"]["tries"] == 60
    assert json.loads((tmp_path / "copy.json").read_text()) == s
    assert (tmp_path / "summary.md").exists() and (tmp_path / "convergence.png").exists()
    assert s["protocol_run"] == "experiments/results/some_run"


def test_the_reference_is_the_finest_complete_mesh_that_agrees_with_the_next_finer(tmp_path):
    _write(
        tmp_path,
        _rows("uniform_30mm", {"highest_point": 0.1, "convex_wrinkle": 0.1}, 30, 5, seed=1),
        _rows(REF, CONVERGED, 30, 40, seed=2),
        _rows(SPOT, CONVERGED, 30, 300, seed=2),  # the same draws on its piles
        _rows("multires_50_10", CONVERGED, 30, 20, seed=2),
    )
    s = bc.summary(tmp_path)
    assert s["reference"] == REF
    assert s["default"] == "multires_50_10"  # cheaper than the reference, and agrees
    assert not s["agreements"][f"uniform_30mm vs {REF}"]["agrees"]
    prov = s["provisional"]  # for reading: every condition against the finest uniform one
    assert prov["against"] == REF and prov["checks"]["multires_50_10"]["agrees"]
    assert not prov["checks"]["uniform_30mm"]["agrees"]


def test_the_default_pays_for_its_piles_too(tmp_path):
    _write(
        tmp_path,
        _rows("uniform_20mm", CONVERGED, 30, 5, seed=2, pile=400.0),  # cheap tries, dear piles
        _rows(REF, CONVERGED, 30, 40, seed=2, pile=600.0),
        _rows(SPOT, CONVERGED, 30, 300, seed=2, pile=3000.0),
        _rows("multires_50_10", CONVERGED, 30, 20, seed=2, pile=10.0),
    )
    s = bc.summary(tmp_path)
    assert s["reference"] == REF and s["default"] == "multires_50_10"
    assert s["conditions"]["uniform_20mm"]["cost_s_median"] == 5 + 400 / 2


def test_no_reference_while_the_spot_check_is_unfinished_or_disagrees(tmp_path):
    _write(
        tmp_path,
        _rows(REF, CONVERGED, 30, 40, seed=2),
        _rows(SPOT, CONVERGED, 10, 300, seed=2),  # 20 of its 60 tries
    )
    s = bc.summary(tmp_path)
    assert s["reference"] is None
    bc.write_report(tmp_path, None, None)
    assert (
        f"none yet: the spot check `{SPOT}` has not ruled" in (tmp_path / "summary.md").read_text()
    )
    more = _rows(SPOT, {"highest_point": 1.0, "convex_wrinkle": 1.0}, 30, 1)
    _write(tmp_path, more[20:])
    s = bc.summary(tmp_path)
    assert s["reference"] is None and s["default"] is None
    assert not s["agreements"][f"{REF} vs {SPOT}"]["agrees"]


def test_the_first_spot_checks_verdict_on_its_first_piles_is_reported_not_used(tmp_path):
    _write(
        tmp_path,
        _rows(bc.FIRST_CANDIDATE, CONVERGED, 30, 40, seed=2),
        _rows(bc.FIRST_SPOT, CONVERGED, 10, 300, seed=2),  # 20 of its 60 tries
    )
    s = bc.summary(tmp_path)
    assert s["spot_check_first"]["check"]["agrees"]
    assert s["spot_check_first"]["seeds"] == [bc.SEED0 + j for j in range(10)]
    bc.write_report(tmp_path, None, None)
    assert (
        f"as first planned (`{bc.FIRST_SPOT}`'s first 10 piles, 20 tries"
        in (tmp_path / "summary.md").read_text()
    )


def test_a_disagreement_below_an_open_spot_check_is_said_beside_the_missing_reference(tmp_path):
    coarser = bc.uniform_ladder()[2]
    _write(
        tmp_path,
        _rows(coarser, {"highest_point": 0.0, "convex_wrinkle": 0.0}, 30, 40, seed=2),
        _rows(REF, {"highest_point": 0.9, "convex_wrinkle": 0.9}, 30, 300, seed=2),
    )
    s = bc.write_report(tmp_path, None, None)
    assert s["reference"] is None and not s["agreements"][f"{coarser} vs {REF}"]["agrees"]
    text = (tmp_path / "summary.md").read_text()
    assert f"(`{coarser}` does not agree with `{REF}`, so no coarser uniform mesh" in text
    assert "**Default:** none yet." in text


def test_a_pile_that_cannot_be_dropped_is_logged_and_the_next_seed_taken(tmp_path, monkeypatch):
    row = _rows("uniform_10mm", CONVERGED, 1, 1)[0]
    stalled = {bc.SEED0 + 1}
    ran = []

    def pile_rows(c, seed, *args, checkpoint):
        ran.append(seed)
        if seed in stalled:
            return [
                {
                    "condition": c.name,
                    "seed": seed,
                    "not_droppable": {
                        "reason": "stalled",
                        "message": "too many iterations",
                        "towels_dropped": 2,
                    },
                }
            ]
        return [dict(row, seed=seed, planner=p) for p in bc.PLANNERS]

    monkeypatch.setattr(bc, "pile_rows", pile_rows)
    condition = bc.CONDITIONS["uniform_10mm"]
    assert bc.run_condition(tmp_path, condition, 3, None)
    assert ran == [bc.SEED0, bc.SEED0 + 1, bc.SEED0 + 2, bc.SEED0 + 3]  # 3 piles dropped
    assert {r["seed"] for r in bc.read_rows(tmp_path)} == {bc.SEED0, bc.SEED0 + 2, bc.SEED0 + 3}
    assert bc.run_condition(tmp_path, condition, 3, None) and len(ran) == 4  # not retried
    # the shards agree on the set: the 2nd shard of 2 takes the odd piles after the gap
    ran.clear()
    assert bc.run_condition(tmp_path, condition, 5, None, (1, 2))
    assert ran == [bc.SEED0 + 5]
    s = bc.summary(tmp_path)
    assert s["conditions"]["uniform_10mm"]["tries"] == 2 * 4
    bc.write_report(tmp_path, None, None)
    assert (
        "`uniform_10mm` pile 5001: stalled after 2 towels" in (tmp_path / "summary.md").read_text()
    )
    assert s["conditions"]["uniform_10mm"]["not_droppable"] == [
        {
            "seed": bc.SEED0 + 1,
            "reason": "stalled",
            "message": "too many iterations",
            "towels_dropped": 2,
        }
    ]


def test_agreement_needs_both_planners_within_twelve_points():
    a = _rows("uniform_15mm", CONVERGED, 30, 40, seed=2)
    same = bc.agreement(a, a)
    assert same["agrees"] and same["convex_wrinkle"]["gn1"]["difference"]["estimate"] == 0
    shifted = [dict(r, gn=0, caught=False) if r["planner"] == "convex_wrinkle" else r for r in a]
    check = bc.agreement(a, shifted)
    assert not check["agrees"] and check["highest_point"]["caught"]["agrees"]


def test_a_rerun_skips_the_piles_done_and_stops_before_a_pile_at_the_limit(tmp_path, monkeypatch):
    done = _rows("uniform_50mm", CONVERGED, 2, 1)
    _write(tmp_path, done)
    ran = []

    def pile_rows(c, seed, *args, checkpoint):
        assert checkpoint == bc.pile_checkpoint(tmp_path, c.name, seed)
        checkpoint.parent.mkdir(exist_ok=True)
        checkpoint.write_bytes(b"the drop, saved after a towel")
        ran.append(seed)
        return [dict(done[0], seed=seed)]

    monkeypatch.setattr(bc, "pile_rows", pile_rows)
    assert bc.run_condition(tmp_path, bc.CONDITIONS["uniform_50mm"], 4, None)
    assert ran == [bc.SEED0 + 2, bc.SEED0 + 3]
    assert not list((tmp_path / "piles").iterdir())  # a pile logged needs no checkpoint
    assert not bc.run_condition(tmp_path, bc.CONDITIONS["uniform_50mm"], 6, stop_at=0.0)
    assert ran == [bc.SEED0 + 2, bc.SEED0 + 3]


def test_agreement_fails_where_towel_kinds_move_apart_under_the_same_aggregate():
    a = _rows("uniform_15mm", {"highest_point": 0.0, "convex_wrinkle": 0.0}, 30, 1)
    # the same aggregate twice over: square towels always caught in A, towels in B
    a = [dict(r, caught=r["towel"] == "square_towel") for r in a]
    b = [dict(r, condition="uniform_50mm", caught=r["towel"] == "towel") for r in a]
    check = bc.agreement(a, b)
    assert check["highest_point"]["caught"]["agrees"]  # the shares agree per planner
    assert not check["kinds"]["towel=towel"]["agrees"] and not check["agrees"]
    assert check["kinds"]["scene=table"]["agrees"]  # both scenes as mixed as before
    assert bc.agreement(a, a)["agrees"]


def test_shards_split_the_piles_between_processes(tmp_path, monkeypatch):
    row = _rows("uniform_50mm", CONVERGED, 1, 1)[0]
    ran = []
    monkeypatch.setattr(
        bc, "pile_rows", lambda c, seed, *a, **k: ran.append(seed) or [dict(row, seed=seed)]
    )
    for k in (1, 0):
        assert bc.run_condition(tmp_path, bc.CONDITIONS["uniform_50mm"], 5, None, (k, 2))
    assert ran == [bc.SEED0 + 1, bc.SEED0 + 3, bc.SEED0, bc.SEED0 + 2, bc.SEED0 + 4]
    assert bc.parse_shard("1/3") == (1, 3)
    for bad in ("3/3", "1", "a/b"):
        with pytest.raises(__import__("argparse").ArgumentTypeError):
            bc.parse_shard(bad)


def refused(argv: list[str], match: str) -> None:
    """``bench convergence argv`` raises a ConfigError matching ``match``."""
    from towelsim.errors import ConfigError

    parser = __import__("argparse").ArgumentParser()
    bc.add_arguments(parser)
    with pytest.raises(ConfigError, match=match):
        bc.run(parser.parse_args(argv))


def test_unknown_conditions_are_refused_before_anything_runs(tmp_path):
    refused(["--conditions", "uniform_7mm", "--out", str(tmp_path)], "unknown conditions")
    refused(["--pile20-tries", "0", "--out", str(tmp_path)], "pile20-tries")


def test_coarse_meshes_that_agree_name_no_reference_while_finer_ones_are_unfinished(tmp_path):
    same = {"highest_point": 0.1, "convex_wrinkle": 0.15}
    _write(
        tmp_path,
        _rows("uniform_50mm", same, 30, 2, seed=4),
        _rows("uniform_30mm", same, 30, 5, seed=4),
        _rows("uniform_20mm", same, 5, 12, seed=4),  # under way
    )
    s = bc.summary(tmp_path)
    assert s["agreements"]["uniform_50mm vs uniform_30mm"]["agrees"]  # reported
    assert s["reference"] is None and s["default"] is None  # but it decides nothing


def test_each_cloth_model_has_its_own_ladder_and_the_report_names_the_one_with_a_reference(
    tmp_path,
):
    plain, corrected = bc.uniform_ladder("plain"), bc.uniform_ladder("corrected")
    assert not set(plain) & set(corrected)
    assert all(n.endswith("_bc") for n in corrected) and corrected[0] == "uniform_10mm_bc"
    spot, ref, cheaper = corrected[:3]
    _write(
        tmp_path,
        _rows(REF, CONVERGED, 30, 40, seed=2),
        _rows(SPOT, {"highest_point": 1.0, "convex_wrinkle": 1.0}, 30, 300, seed=3),
        _rows(ref, CONVERGED, 30, 40, seed=2),
        _rows(spot, CONVERGED, 30, 300, seed=2),  # the same draws: they agree
        _rows(cheaper, CONVERGED, 30, 5, seed=2),
        _rows("multires_50_10", CONVERGED, 30, 1, seed=2),  # cheapest, but the plain cloth
    )
    s = bc.summary(tmp_path)
    assert s["cloths"]["plain"]["reference"] is None
    assert s["cloth"] == "corrected" and s["reference"] == ref and s["default"] == cheaper
    pairs = set(s["agreements"])  # the corrected cloth's: none of them names a plain condition
    assert f"{ref} vs {spot}" in pairs and all(
        n.endswith("_bc") for p in pairs for n in p.split(" vs ")
    )
    assert s["agreements"] is s["cloths"]["corrected"]["agreements"]
    bc.write_report(tmp_path, None, None)
    text = (tmp_path / "summary.md").read_text()
    assert "## Agreement: the plain cloth" in text and "## Agreement: the corrected cloth" in text
    assert f"**Reference:** {ref}." in text and f"reference none: `{REF}` does not agree" in text


def test_of_two_cloths_with_a_reference_the_coarser_is_named():
    both = {"plain": {"reference": "uniform_10mm"}, "corrected": {"reference": "uniform_15mm_bc"}}
    assert bc.top_cloth(both) == "corrected"
    both["plain"]["reference"] = "uniform_15mm"
    assert bc.top_cloth(both) == "plain"  # a tie: the first cloth
    assert bc.top_cloth({"plain": {"reference": None}, "corrected": {"reference": None}}) == "plain"


def test_a_spot_check_is_settled_against_its_own_cloths_next_mesh(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(bc, "_settled_check", lambda rows, a, b: asked.append((a, b)))
    for name in ("uniform_10mm_bc", "uniform_7.5mm"):
        assert bc.settled_pair(tmp_path, name) is None
    assert asked == [("uniform_10mm_bc", "uniform_15mm_bc"), ("uniform_7.5mm", "uniform_10mm")]
    assert bc.settled_pair(tmp_path, "uniform_50mm_bc") is None  # the coarsest: nothing below


def test_mujoco_warnings_during_the_drops_are_counted_per_pile(tmp_path):
    rows = _rows("uniform_50mm", CONVERGED, 3, 2)
    for r in rows:  # the second pile warned twice of its inertia; the first rows predate this
        if r["seed"] != bc.SEED0:
            r["pile_warnings"] = {"inertia": 2} if r["seed"] == bc.SEED0 + 1 else {}
    stats = bc.condition_stats(rows)
    assert stats["pile_warnings"] == {"recorded": 2, "piles_by_name": {"inertia": 1}}
    _write(tmp_path, rows)
    bc.write_report(tmp_path, None, None)
    text = (tmp_path / "summary.md").read_text()
    assert "MuJoCo warnings while the piles dropped: `uniform_50mm` inertia in 1 of 2 piles" in text


def test_a_piles_config_is_the_sets_pile_unless_replaced():
    from towelsim.errors import ConfigError

    seed, towels, scene, towel = bc.pile_at(5)
    cfg = bc.pile_config("uniform_50mm", seed)
    assert (cfg.seed, cfg.num_towels, cfg.scene, cfg.towel) == (seed, towels, scene, towel)
    assert bc.pile_config("uniform_50mm", seed, towels=1).num_towels == 1
    assert bc.pile_config("uniform_50mm", seed, scene="table").scene == "table"
    assert cfg.physics == bc.CONDITIONS["uniform_50mm"].preset().physics
    with pytest.raises(ConfigError, match="unknown condition"):
        bc.pile_config("uniform_7mm", seed)
    with pytest.raises(ConfigError, match="start at seed"):
        bc.pile_config("uniform_50mm", 12)
