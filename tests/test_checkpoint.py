"""Atomic writes, the run lock, and repairing a try log after a crash."""

from __future__ import annotations

import json

import pytest

from towelsim.runs import checkpoint


def _line(key: str, index: int) -> str:
    return json.dumps({"experiment_key": key, "try_index": index, "gn": 1})


def test_write_atomic_replaces_and_leaves_no_temp_file(tmp_path):
    path = tmp_path / "a" / "x.json"
    checkpoint.write_json(path, {"v": 1})
    checkpoint.write_json(path, {"v": 2})
    assert checkpoint.read_json(path) == {"v": 2}
    assert [p.name for p in path.parent.iterdir()] == ["x.json"]


def test_repair_log_keeps_only_committed_tries(tmp_path):
    experiments = tmp_path / "experiments"
    checkpoint.write_json(experiments / "a" / checkpoint.CHECKPOINT, {"next_try": 2})
    checkpoint.write_json(experiments / "b" / checkpoint.RESULT, {"records": [{}]})
    log = tmp_path / "tries.jsonl"
    lines = [_line("a", 0), _line("b", 0), _line("a", 1), _line("a", 1), _line("a", 2)]
    log.write_text("\n".join(lines) + "\n" + '{"experiment_key": "a", "try_in')  # torn
    assert checkpoint.repair_log(log, experiments) == 3
    kept = [json.loads(x) for x in log.read_text().splitlines()]
    assert [(r["experiment_key"], r["try_index"]) for r in kept] == [("a", 0), ("b", 0), ("a", 1)]
    assert checkpoint.repair_log(log, experiments) == 0


def test_append_line_adds_one_line(tmp_path):
    log = tmp_path / "t.jsonl"
    checkpoint.append_line(log, "{}")
    checkpoint.append_line(log, "{}\n")
    assert log.read_text() == "{}\n{}\n"


def test_exclusive_lock_refuses_a_second_holder(tmp_path):
    with checkpoint.exclusive(tmp_path):
        with pytest.raises(BlockingIOError):
            with checkpoint.exclusive(tmp_path, wait=False):
                pass
    with checkpoint.exclusive(tmp_path, wait=False):
        pass
