"""``towelsim pick`` end to end on a one-towel table pile: one JSON line per try; ``bench
pick`` and ``bench physics`` on one-towel piles."""

from __future__ import annotations

import argparse
import json

import pytest

from towelsim.cli import main
from towelsim.presets import DEFAULT_PRESET
from towelsim.world import build_scene

FIELDS = {
    "try_index",
    "seed",
    "planner",
    "gn",
    "lifted",
    "failure",
    "grasp",
    "phase_wall_s",
    "towels_before",
    "wall_s",
    "sim_time_s",
}


def test_pick_writes_one_json_line_per_try(tmp_path):
    out = tmp_path / "pick"
    code = main(
        [
            "pick",
            "--scene",
            "table",
            "--towel",
            "square_towel",
            "--towels",
            "1",
            "--tries",
            "2",
            "--seed",
            "0",
            "--out",
            str(out),
            "--quiet",
            "--video",
        ]
    )
    assert code == 0
    lines = (out / "tries.jsonl").read_text().splitlines()
    assert 1 <= len(lines) <= 2  # the pile may empty after one success
    for line in lines:
        record = json.loads(line)
        assert FIELDS <= set(record)
        assert record["failure"] in {
            "none",
            "empty_grasp",
            "slipped",
            "double_grasp",
            "unreachable",
            "no_grasp",
            "unstable",
        }
        assert (record["gn"] == 1) == (record["failure"] == "none")
    summary = json.loads((out / "pick.json").read_text())
    assert summary["tries"] == len(lines)
    assert summary["physics"] == DEFAULT_PRESET  # the default, as in every other command
    # every file the help and the module's docstring promise is there
    import re

    import towelsim.commands.pick as pick

    parser = argparse.ArgumentParser()
    pick.add_arguments(parser)
    promised = set(re.findall(r"[\w]+\.(?:jsonl|json|gif|png)", parser.format_help()))
    promised |= set(re.findall(r"``DIR/([\w.]+)``", pick.__doc__))
    assert promised >= {"tries.jsonl", "pick.json", "tries.gif", "tries_strip.png"}
    assert sorted(f for f in promised if not (out / f).exists()) == []


def test_side_camera_keeps_frames_at_its_rate_and_on_phase_changes(tmp_path):
    from towelsim.sensing.video import SideCamera
    from towelsim.sim.scene import SceneConfig

    scene = build_scene(SceneConfig(scene="table", num_towels=0))
    camera = SideCamera(scene.model, scene.data, [0.0, 0.0, 0.8], fps=20.0, size=(64, 48))
    for k in range(40):  # 0.2 s at 5 ms: 4 frames by rate, plus one for the new phase
        scene.step(1)
        camera("a" if k < 35 else "b")
    assert len(camera.frames) == 5 and camera.labels[-1] == "b"
    camera.save_gif(tmp_path / "x.gif")
    camera.save_strip(tmp_path / "x.png", count=3)
    assert (tmp_path / "x.gif").stat().st_size > 0 and (tmp_path / "x.png").stat().st_size > 0
    camera.close()


def test_scene_command_uses_the_chosen_physics_preset(tmp_path):
    from towelsim.presets import get_preset

    for preset in ("reference", "fast"):
        out = tmp_path / preset
        args = ["scene", "--scene", "table", "--towel", "square_towel", "--towels", "1"]
        assert (
            main([*args, "--physics", preset, "--out", str(out), "--quiet", "--meshes", "ply"]) == 0
        )
        record = json.loads((out / "scene.json").read_text())
        assert record["config"]["physics"]["tolerance"] == get_preset(preset).physics.tolerance
        assert record["files"]["meshes"] == {"0": "meshes/towel_00.ply"}
        assert (out / "meshes" / "towel_00.ply").stat().st_size > 0


@pytest.fixture
def keep_cores():
    """The benches pin the process to one core; give the rest of the suite its cores back."""
    import os

    cores = os.sched_getaffinity(0)
    yield
    os.sched_setaffinity(0, cores)


def test_bench_pick_writes_the_tries_behind_its_medians(tmp_path, capsys, keep_cores):
    out = tmp_path / "bench.jsonl"
    args = ["bench", "pick", "--scene", "table", "--towel", "square_towel", "--towels", "1"]
    assert main([*args, "--tries", "1", "--mesh-spacing", "0.05", "--json", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 1
    row = rows[0]
    assert row["towels"] == 1 and row["preset"] == DEFAULT_PRESET and row["mesh_spacing"] == 0.05
    assert row["gn"] in (0, 1) and row["wall_s"] > 0 and row["pile"]["settled"]
    assert f"| {DEFAULT_PRESET} | 1 |" in capsys.readouterr().out


def test_bench_pick_drops_a_pile_of_each_presets_own_cloth(tmp_path, capsys, keep_cores):
    """Two presets of one mesh, one with the bending correction: each gets a pile of its own
    cloth (the corrected preset's try is not made on the plain cloth, nor refused)."""
    out, piles = tmp_path / "bench.jsonl", tmp_path / "piles"
    args = ["bench", "pick", "--scene", "table", "--towel", "square_towel", "--towels", "1"]
    args += ["--tries", "1", "--physics", "uniform_50mm", "uniform_50mm_bc"]
    assert main([*args, "--pile-dir", str(piles), "--json", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["preset"] for r in rows] == ["uniform_50mm", "uniform_50mm_bc"]
    saved = sorted(p.name for p in piles.iterdir())
    assert saved == ["table_square_towel_1_s0_50mm.npz", "table_square_towel_1_s0_50mm_bc.npz"]
    assert "| uniform_50mm_bc | 1 |" in capsys.readouterr().out


def test_bench_physics_times_a_preset_at_a_mesh(tmp_path, capsys, keep_cores):
    out = tmp_path / "physics.json"
    args = ["bench", "physics", "--scene", "table", "--towel", "square_towel", "--towels", "1"]
    code = main(
        [*args, "--rest-steps", "5", "--physics", "fast", "--mesh-spacing", "0.05"]
        + ["--json", str(out)]
    )
    assert code == 0
    (row,) = json.loads(out.read_text())
    assert row["preset"] == "fast" and row["mesh_spacing"] == 0.05
    assert row["vertices"] == 49 and row["settled"]
    assert "preset fast, mesh 50 mm" in capsys.readouterr().out


def test_a_count_below_one_is_refused_before_any_work(capsys):
    from towelsim.cli import main

    for args in (["--tries", "-1"], ["--tries", "0"], ["--towels", "0"], ["--tries", "two"]):
        with pytest.raises(SystemExit) as stop:
            main(["pick", *args])
        assert stop.value.code == 2
    assert "at least 1" in capsys.readouterr().err


def test_towelsim_version(capsys):
    import towelsim
    from towelsim.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert (
        stop.value.code == 0
        and capsys.readouterr().out.strip() == f"towelsim {towelsim.__version__}"
    )


def test_every_option_of_every_command_says_what_it_is():
    """``--help`` describes every option (and shows its default, see the formatter)."""
    import importlib

    from towelsim.cli import BENCHES, COMMANDS, _describe

    commands = {**COMMANDS, **{f"bench {k}": v for k, v in BENCHES.items()}}
    undescribed = {}
    for name, (module, _) in commands.items():
        parser = argparse.ArgumentParser()
        importlib.import_module(module).add_arguments(parser)
        _describe(parser)
        missing = [
            a.dest
            for a in parser._actions
            if not a.help and not isinstance(a, argparse._HelpAction)
        ]
        if missing:
            undescribed[name] = missing
    assert undescribed == {}
