"""``towelsim reproduce --merge-from``: one summary over runs made in parts.

Tables 5 and 6 (one one-towel pile, one try each) are run into two directories, then merged
into a third whose outputs must be those of both, and which must refuse what is not its own.
"""

from __future__ import annotations

import json
import shutil

import pytest

from towelsim.cli import main
from towelsim.runs import checkpoint

SMALL = ["--towels", "1", "--experiments", "1", "--tries", "1", "--seed", "5", "--quiet"]


def _reproduce(table: str, out, *extra) -> int:
    return main(
        ["reproduce", "--table", table, *SMALL, "--workers", "1", "--out", str(out), *extra]
    )


def _records(out) -> dict:
    found = {}
    for path in sorted((out / "experiments").glob("*/result.json")):
        records = json.loads(path.read_text())["records"]
        found[path.parent.name] = [(r["try_index"], r["gn"], r["failure"]) for r in records]
    return found


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    five, six = tmp_path_factory.mktemp("five"), tmp_path_factory.mktemp("six")
    assert _reproduce("5", five) == 0
    assert _reproduce("6", six) == 0
    return five, six


def test_two_runs_merge_into_one_report(parts, tmp_path, capsys):
    five, six = parts
    out = tmp_path / "both"
    args = ["--report", "--merge-from", str(five), "--merge-from", str(six)]
    assert _reproduce("5,6", out, *args) == 0
    assert "1 experiment, 1 tries copied" in capsys.readouterr().out
    assert _records(out) == {**_records(five), **_records(six)}
    lines = (out / "tries.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["experiment_key"] for x in lines) == ["table_5_e01", "table_6_e01"]
    assert (out / "table_5.md").exists() and (out / "table_6.md").exists()
    summary = (out / "summary.md").read_text()
    assert "all 2 experiments finished" in summary
    assert f"merged from `{five}` (table_5_e01)" in summary
    assert f"merged from `{six}` (table_6_e01)" in summary
    assert "Table 6 (convex wrinkle) minus Table 5" in summary

    # the same command again copies nothing and changes nothing; a plain resume runs nothing
    log = (out / "tries.jsonl").read_text()
    assert _reproduce("5,6", out, *args) == 0
    assert "nothing to copy" in capsys.readouterr().out
    assert _reproduce("5,6", out) == 0
    assert (out / "tries.jsonl").read_text() == log
    assert f"merged from `{six}`" in (out / "summary.md").read_text()


def test_an_unfinished_experiment_is_merged_and_resumed(tmp_path, monkeypatch):
    import itertools

    from towelsim.runs import experiment

    whole, source, out = tmp_path / "whole", tmp_path / "source", tmp_path / "out"
    assert _reproduce("5", whole, "--tries", "2") == 0
    # a clock past the deadline after the first try (see tests/test_reproduce.py)
    ticks = itertools.chain([0.0, 0.0], itertools.repeat(1e12))
    monkeypatch.setattr(experiment, "_now", lambda: next(ticks))
    assert _reproduce("5", source, "--tries", "2", "--stop-after", "1") == 3
    monkeypatch.undo()
    assert (source / "experiments" / "table_5_e01" / "checkpoint.json").exists()
    assert _reproduce("5", out, "--tries", "2", "--merge-from", str(source)) == 0
    assert _records(out) == _records(whole)
    lines = [json.loads(x) for x in (out / "tries.jsonl").read_text().splitlines()]
    assert [r["try_index"] for r in lines] == [0, 1]


def test_a_source_with_other_settings_or_in_use_is_refused(parts, tmp_path, capsys):
    five, _ = parts
    assert _reproduce("5", tmp_path / "a", "--tries", "2", "--merge-from", str(five)) == 2
    assert "differs from this run's in tries" in capsys.readouterr().err
    assert _reproduce("5", tmp_path / "b", "--merge-from", str(tmp_path / "none")) == 2
    with checkpoint.exclusive(five, wait=False):
        assert _reproduce("5", tmp_path / "c", "--merge-from", str(five)) == 2
    assert "in use by a running towelsim process" in capsys.readouterr().err
    assert _reproduce("5", five, "--report", "--merge-from", str(five)) == 2


def test_tries_of_another_mujoco_are_not_added_to_a_run(parts, tmp_path, capsys):
    five, _ = parts
    old = tmp_path / "old"
    shutil.copytree(five, old)
    run = json.loads((old / "run.json").read_text())
    run["versions"]["mujoco"] = "0.0.1"
    (old / "run.json").write_text(json.dumps(run))
    assert _reproduce("5", tmp_path / "new", "--merge-from", str(old)) == 2
    assert "made under MuJoCo 0.0.1" in capsys.readouterr().err
    assert _reproduce("5", old) == 2  # resuming it here
    err = capsys.readouterr().err
    # towelsim pins its MuJoCo, so the other one comes with the revision that made the run
    assert 'pip install -e . "mujoco==0.0.1" in a checkout of' in err
    assert _reproduce("5", old, "--report") == 0  # reading it back runs nothing
