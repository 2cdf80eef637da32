"""``towelsim bench graspability``: its piles, its labels at depths, its summary and files."""

from __future__ import annotations

import argparse
import gzip
import json

import numpy as np
import pytest
from towelsim.experiments.bench import bench_graspability as bg

from towelsim.known_cases import ACROSS, DOWN, case_scene
from towelsim.robot.graspability import label_depths, label_grasp


def _args(tmp_path, **kw) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    bg.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path / "out"), "--cache", str(tmp_path / "c")])
    for k, v in kw.items():
        setattr(args, k, v)
    return args


def test_the_piles_of_each_size_cycle_over_scenes_and_kinds_with_their_own_seeds(tmp_path):
    plan = bg.pile_plan(_args(tmp_path, piles="5:5,20:2"))
    assert [p["size"] for p in plan] == [5] * 5 + [20] * 2
    assert len({(p["scene"], p["towel"]) for p in plan[:4]}) == 4
    assert (plan[4]["scene"], plan[4]["towel"]) == (plan[0]["scene"], plan[0]["towel"])
    assert len({p["seed"] for p in plan}) == 7
    assert plan == bg.pile_plan(_args(tmp_path, piles="5:5,20:2"))  # regenerable
    assert bg.pile_plan(_args(tmp_path, piles="5:5,20:2", seed=1)) != plan
    # a size's piles do not change with another size's count
    more = bg.pile_plan(_args(tmp_path, piles="5:9,20:2"))
    assert [p["seed"] for p in more if p["size"] == 20] == [p["seed"] for p in plan[5:]]


@pytest.mark.parametrize("name", ["fold", "flat", "two_fold"])
def test_the_label_at_the_picks_depth_is_label_grasp(name):
    from towelsim.robot.grasp import PickConfig

    scene, point = case_scene(name)
    pick = PickConfig()
    labels = label_depths(scene, point, DOWN, ACROSS, 0.030, [0.0, pick.depth, 0.05], pick)
    assert labels[pick.depth] == label_grasp(scene, point, DOWN, ACROSS, 0.030, pick)


def test_pads_that_stop_above_the_cloth_hold_nothing():
    scene, point = case_scene("fold")
    above = label_depths(scene, point - 0.02 * np.asarray(DOWN), DOWN, ACROSS, 0.030, [0.0])
    assert above[0.0].outcome == "miss"


def _row(pile, frame, labels: dict) -> dict:
    planners = {}
    for name, label in labels.items():
        p = {
            "label": label,
            "towels": [],
            "plan_ms": 10.0,
            "depths": {"10": "miss double hit".split().index(label)},
        }
        if label == "miss" and name == "b":
            p["no_grasp"] = "no wrinkle"
        planners[name] = p
    return {
        "pile": pile,
        "frame": frame,
        "scene": "table",
        "towel": "towel",
        "label_s": 0.5,
        "planners": planners,
    }


def test_the_summary_counts_every_planner_on_the_same_frames():
    rows = [
        _row(0, 0, {"a": "hit", "b": "miss"}),
        _row(0, 1, {"a": "hit", "b": "double"}),
        _row(1, 0, {"a": "double", "b": "hit"}),
        _row(1, 1, {"a": "miss", "b": "hit"}),
    ]
    s = bg.summarise(rows, ["a", "b"], [10.0])
    assert s["frames"] == 4 and s["piles"] == 2
    assert {k: s["planners"]["a"][k] for k in bg.OUTCOMES} == {"hit": 2, "double": 1, "miss": 1}
    assert s["planners"]["b"]["no_grasp"] == 1
    assert s["planners"]["a"]["hit_rate"]["estimate"] == 0.5
    assert s["paired_hit_difference"]["b - a"]["estimate"] == 0.0
    assert s["planners"]["b"]["depths"]["10"] == {"hit": 1, "double": 2, "miss": 1}
    assert "| a | 2 | 1 | 1 (0) |" in bg.markdown(s)


def test_frames_are_appended_per_pile_resumed_and_packed(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    bg._append(out, [_row(0, 0, {"a": "hit"}), _row(0, 1, {"a": "miss"})])
    bg._append(out, [_row(1, 0, {"a": "hit"})])
    assert bg._done_piles(out) == {0, 1}
    bg._compress(out)
    assert not (out / bg.FRAMES).exists()
    with gzip.open(out / f"{bg.FRAMES}.gz", "rt") as f:
        assert [json.loads(line)["pile"] for line in f] == [0, 0, 1]
    first = (out / f"{bg.FRAMES}.gz").read_bytes()
    bg._append(out, [_row(2, 0, {"a": "hit"})])  # a later run adds piles
    assert [r["pile"] for r in bg.read_frames(out)] == [0, 0, 1, 2]
    bg._compress(out)
    assert (out / f"{bg.FRAMES}.gz").read_bytes() != first


@pytest.mark.parametrize(
    "argv",
    [["--piles", "5:0"], ["--depths", "-1"], ["--planners", "nope"], ["--piles", "5,x"]],
)
def test_bad_options_are_refused_before_any_pile_is_built(tmp_path, argv, capsys):
    from towelsim.cli import main

    code = main(["bench", "graspability", "--out", str(tmp_path / "o"), *argv])
    assert code == 2 and "error" in capsys.readouterr().err
    assert not (tmp_path / "o" / bg.FRAMES).exists()


def test_one_small_pile_gives_a_labelled_frame_per_towel(tmp_path):
    args = _args(tmp_path, physics="coarse", min_towels=1, draws=2)
    pile = {"pile": 0, "scene": "table", "towel": "square_towel", "size": 2, "seed": 5}
    rows = bg.pile_frames(pile, ["highest_point"], [0.0, 10.0], args, heat=True)
    assert [r["towels_in_pile"] for r in rows] == [2, 1]
    for r in rows:
        p = r["planners"]["highest_point"]
        assert p["label"] in bg.OUTCOMES and set(p["depths"]) == {"0", "10"}
    assert (tmp_path / "c").exists() and list((tmp_path / "out").glob("heat_000.npz"))
    again = bg.pile_frames(pile, ["highest_point"], [0.0, 10.0], args, heat=False)  # cached

    def choices(rs):
        return [
            {k: v for k, v in r["planners"]["highest_point"].items() if k != "plan_ms"} for r in rs
        ]

    assert choices(again) == choices(rows)


def test_a_resume_with_other_settings_is_refused(tmp_path):
    from towelsim.errors import ConfigError

    args = _args(tmp_path)
    (tmp_path / "out").mkdir()
    bg._same_run(args, ["highest_point"], [0.0], resuming=False)
    bg._same_run(args, ["highest_point"], [0.0], resuming=True)  # the same: goes on
    with pytest.raises(ConfigError, match="planners"):
        bg._same_run(args, ["convex_wrinkle"], [0.0], resuming=True)
