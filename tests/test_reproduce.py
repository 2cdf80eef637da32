"""``towelsim reproduce`` end to end on one-towel piles: outputs, workers = serial, resume.

The reference run (module fixture) is Table 6 with two one-towel piles of two tries each
(a success empties the pile, so a refill follows it). Other runs are compared with it try by
try: a process pool, and a run killed mid-way and restarted.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from towelsim import presets
from towelsim.cli import main
from towelsim.reporting import mesh

ARGS = ["reproduce", "--table", "6", "--towels", "1", "--seed", "3", "--quiet"]
OUTCOME = ("try_index", "gn", "lifted", "failure", "grasp", "towels_before", "no_grasp_reason")


def _reproduce(out, *extra) -> int:
    return main([*ARGS, "--out", str(out), *extra])


def _next_try(path) -> int:
    try:
        return json.loads(path.read_text())["next_try"]
    except (OSError, ValueError, KeyError):
        return 0


def _outcomes(out) -> dict:
    """Per experiment, what each try did (no timings), from the results."""
    found = {}
    for path in sorted((out / "experiments").glob("*/result.json")):
        result = json.loads(path.read_text())
        records = result["records"]
        for r in records:
            if r["grasp"]:
                r["grasp"].pop("timings_ms", None)
        found[path.parent.name] = [{k: r[k] for k in OUTCOME} for r in records]
    return found


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    assert _reproduce(out, "--experiments", "2", "--tries", "2", "--workers", "1") == 0
    return out


def test_outputs_are_written_in_the_papers_format(serial):
    for name in ("table_6.md", "table_6.csv", "summary.md", "summary.json", "tries.jsonl"):
        assert (serial / name).stat().st_size > 0, name
    for name in ("gn_distribution.png", "success_per_experiment.png", "gallery.png"):
        assert (serial / name).stat().st_size > 0, name
    rows = list(csv.DictReader((serial / "table_6.csv").open()))
    assert [r["experiment"] for r in rows] == ["1", "2", "total"]
    assert all(int(r["tries"]) == 2 for r in rows[:2]) and rows[2]["tries"] == "4"
    assert rows[0]["paper_gn1"] == "17" and rows[2]["paper_tries"] == "100"
    for r in rows:
        assert int(r["gn0"]) + int(r["gn1"]) + int(r["gn2"]) == int(r["tries"])
        assert float(r["ci_low"]) <= float(r["success_rate"]) <= float(r["ci_high"])
    md = (serial / "table_6.md").read_text()
    assert "| Experiment No. | GN = 0 | GN = 1 | GN = 2 | GN = 0,1,2 |" in md
    assert "**75.0% [65.7, 82.5]**" in md  # the paper's total with its Wilson interval
    summary = json.loads((serial / "summary.json").read_text())
    assert summary["run"]["git_revision"] and summary["run"]["machine"]
    assert summary["run"]["config"]["physics"] == presets.DEFAULT_PRESET
    assert "towelsim reproduce --table 6" in summary["run"]["command"]


def test_every_try_is_logged_once_and_refills_are_reported(serial):
    lines = [json.loads(x) for x in (serial / "tries.jsonl").read_text().splitlines()]
    keys = [(r["experiment_key"], r["try_index"]) for r in lines]
    assert sorted(keys) == [(f"table_6_e0{e}", k) for e in (1, 2) for k in range(2)]
    outcomes = _outcomes(serial)
    results = [json.loads(p.read_text()) for p in (serial / "experiments").glob("*/result.json")]
    for result in results:
        successes_before_last = sum(r["gn"] >= 1 for r in result["records"][:-1])
        assert result["refills"] == successes_before_last  # one towel: each success empties it
        assert len(result["gallery"]) <= 2
    assert set(outcomes) == {"table_6_e01", "table_6_e02"}
    assert not list((serial / "experiments").glob("*/state_*.npz"))


def test_a_process_pool_gives_the_serial_results(serial, tmp_path):
    # one try per pile: the first try of the serial run's two
    assert _reproduce(tmp_path, "--experiments", "2", "--tries", "1", "--workers", "2") == 0
    pooled, reference = _outcomes(tmp_path), _outcomes(serial)
    assert pooled == {k: v[:1] for k, v in reference.items()}


def test_other_arguments_in_the_same_directory_are_refused(serial, capsys):
    assert _reproduce(serial, "--experiments", "2", "--tries", "3", "--workers", "1") == 2
    assert "other arguments" in capsys.readouterr().err


def test_killed_and_restarted_it_resumes_with_the_same_results(serial, tmp_path):
    cmd = [sys.executable, "-m", "towelsim.cli", *ARGS, "--out", str(tmp_path)]
    cmd += ["--experiments", "1", "--tries", "2", "--workers", "1"]
    proc = subprocess.Popen(
        cmd, env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    )
    log = tmp_path / "tries.jsonl"
    saved = tmp_path / "experiments" / "table_6_e01" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if _next_try(saved) >= 1:  # the first try is committed: kill during the second
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (tmp_path / "experiments" / "table_6_e01" / "result.json").exists()
    first = [json.loads(x) for x in log.read_text().splitlines() if x.strip()]

    assert _reproduce(tmp_path, "--experiments", "1", "--tries", "2", "--workers", "1") == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["run"]["resumed_tries"] >= 1
    assert _outcomes(tmp_path)["table_6_e01"] == _outcomes(serial)["table_6_e01"]
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert [r["try_index"] for r in lines] == [0, 1]
    assert lines[0]["wall_s"] == first[0]["wall_s"]  # the first try was not made again


def test_the_smoke_benchmark_finds_missing_outputs(serial):
    from towelsim.experiments.bench.bench_smoke import expected_outputs_missing

    missing = expected_outputs_missing(serial)  # only Table 6 was run
    assert missing == [f"table_{n}.{ext}" for n in range(1, 6) for ext in ("md", "csv")]


def test_a_run_refuses_to_resume_under_a_changed_preset(tmp_path, monkeypatch):
    """The run's identity holds the presets by value: same name, other settings → refused."""
    import dataclasses as dc

    from towelsim.errors import ConfigError
    from towelsim.paper.protocols import ReproduceConfig, table_specs
    from towelsim.runs import campaign

    specs = table_specs(ReproduceConfig(tables=(6,), experiments=1, towels=2, tries=1))
    campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})
    assert campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})
    name = specs[0].physics
    changed = dc.replace(presets.get_preset(name), mesh_spacing=0.05)
    monkeypatch.setitem(presets.PRESETS, name, changed)
    with pytest.raises(ConfigError, match="preset of the same name with other settings"):
        campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})


def test_a_run_refuses_to_resume_under_another_mujoco_and_names_its_revision(tmp_path):
    """The refusal says which MuJoCo made the run and in which towelsim revision to get it."""
    import mujoco

    from towelsim.errors import ConfigError
    from towelsim.runs import campaign

    made = {"versions": {"mujoco": "0.0.1"}, "git_revision": "53fdc384b2ab"}
    with pytest.raises(ConfigError, match="made under MuJoCo 0.0.1") as err:
        campaign.check_mujoco(tmp_path, made)
    assert 'pip install -e . "mujoco==0.0.1" in a checkout of towelsim 53fdc384b2ab' in str(
        err.value
    )
    campaign.check_mujoco(tmp_path, {"versions": {"mujoco": mujoco.__version__}})
    campaign.check_mujoco(tmp_path, {})  # a run from before the record passes


def test_a_run_resumes_whatever_order_its_experiments_were_listed_in(tmp_path):
    """Runs started before the experiment-by-experiment order still resume; a changed
    experiment is still refused."""
    import dataclasses as dc

    from towelsim.errors import ConfigError
    from towelsim.paper.protocols import ReproduceConfig, table_specs
    from towelsim.runs import campaign

    specs = table_specs(ReproduceConfig(tables=(5, 6), experiments=2, towels=2, tries=1))
    assert [(s.experiment, s.arm) for s in specs] == [
        (1, "table_5"),
        (1, "table_6"),
        (2, "table_5"),
        (2, "table_6"),
    ]
    table_major = sorted(specs, key=lambda s: s.arm)
    campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", table_major), {})
    assert campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", specs), {})
    changed = [dc.replace(specs[0], tries=2), *specs[1:]]
    with pytest.raises(ConfigError, match="table_5 experiment 1 differs in tries"):
        campaign.claim_run_dir(tmp_path, campaign.identity("reproduce", changed), {})


def test_report_writes_the_finished_experiments_and_runs_nothing(serial, tmp_path):
    import shutil

    out = tmp_path / "partial"
    shutil.copytree(serial, out)
    for name in ("table_6.md", "summary.md"):
        (out / name).unlink()
    (out / "experiments" / "table_6_e02" / "result.json").unlink()  # as if still running
    log = (out / "tries.jsonl").read_text()
    assert _reproduce(out, "--experiments", "2", "--tries", "2", "--report") == 0
    assert (out / "tries.jsonl").read_text() == log  # no try was made
    assert not (out / "experiments" / "table_6_e02" / "result.json").exists()
    assert "table_6_e02" in (out / "table_6.md").read_text()  # listed as not finished
    summary = (out / "summary.md").read_text()
    assert "**partial report:** 1 of 2 experiments finished" in summary
    assert "tries/minute" not in summary
    rows = list(csv.DictReader((out / "table_6.csv").open()))
    assert [r["experiment"] for r in rows] == ["1", "total"]


def test_the_end_of_a_run_prints_every_table_beside_the_paper(serial, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(serial, out)
    assert _reproduce(out, "--experiments", "2", "--tries", "2", "--report") == 0
    text = capsys.readouterr().out
    assert "Table 6: GN 0/1/2 = " in text and "paper 21/75/4 in 100, 75.0%" in text
    assert f"summary: {out / 'summary.md'}" in text
    # the default cloth is converged (the benchmark's default): no "not a result" note on it
    assert mesh.converged(None)
    assert "not a result" not in text
    for name in ("summary.md", "table_6.md"):
        assert "Mesh-dependent" not in (out / name).read_text()
    record = json.loads((out / "summary.json").read_text())["mesh"]
    assert record == mesh.mesh_record(None) and record["converged"] is True


def test_a_run_on_cloth_that_is_not_converged_says_so_everywhere(tmp_path, capsys):
    out = tmp_path / "coarse"
    args = ["--experiments", "1", "--tries", "1", "--physics", "coarse"]
    assert _reproduce(out, *args) == 0
    assert "not a result: the cloth (5 cm towels)" in capsys.readouterr().out
    for name in ("summary.md", "table_6.md"):
        assert "**Mesh-dependent, not a result:**" in (out / name).read_text()
    assert json.loads((out / "summary.json").read_text())["mesh"]["converged"] is False


def test_report_needs_a_run_with_the_same_arguments(serial, tmp_path):
    assert _reproduce(tmp_path / "empty", "--report") == 2  # no run.json there
    assert _reproduce(serial, "--experiments", "3", "--tries", "2", "--report") == 2


def test_stop_after_zero_starts_no_try_and_writes_a_partial_report(tmp_path):
    out = tmp_path / "stopped"
    assert _reproduce(out, "--experiments", "2", "--tries", "2", "--stop-after", "0") == 3
    assert not (out / "experiments").exists() or not any((out / "experiments").iterdir())
    assert not (out / "tries.jsonl").exists() or not (out / "tries.jsonl").read_text()
    summary = (out / "summary.md").read_text()
    assert "**partial report:** stopped by --stop-after 0 s: 0 of 2 experiments" in summary


def test_a_run_stopped_by_its_time_limit_resumes_with_the_same_results(
    serial, tmp_path, monkeypatch
):
    import itertools

    from towelsim.runs import experiment

    # A clock that passes the deadline after the first try of the first experiment: checked
    # once before its pile is built and once before each try.
    ticks = itertools.chain([0.0, 0.0], itertools.repeat(1e12))
    monkeypatch.setattr(experiment, "_now", lambda: next(ticks))
    args = ["--experiments", "2", "--tries", "2", "--workers", "1"]
    assert _reproduce(tmp_path, *args, "--stop-after", "1") == 3
    monkeypatch.undo()
    saved = tmp_path / "experiments" / "table_6_e01"
    assert _next_try(saved / "checkpoint.json") == 1 and not (saved / "result.json").exists()
    assert not (tmp_path / "experiments" / "table_6_e02").exists()  # never begun
    assert "stopped by --stop-after 1 s: 0 of 2" in (tmp_path / "summary.md").read_text()

    assert _reproduce(tmp_path, *args) == 0
    assert _outcomes(tmp_path) == _outcomes(serial)
    lines = [json.loads(x) for x in (tmp_path / "tries.jsonl").read_text().splitlines()]
    assert [(r["experiment"], r["try_index"]) for r in lines] == [(1, 0), (1, 1), (2, 0), (2, 1)]


def test_a_duration_is_read_in_seconds_minutes_or_hours():
    import argparse

    from towelsim.commands import duration

    assert [duration(t) for t in ("45", "45s", "1.5m", "2h")] == [45.0, 45.0, 90.0, 7200.0]
    with pytest.raises(argparse.ArgumentTypeError):
        duration("two hours")


def test_a_failed_experiment_is_named_at_once_and_the_run_goes_on(tmp_path, monkeypatch, capsys):
    from towelsim.runs import experiment

    def broken(spec, run_dir, report=None, deadline=None):
        if spec.experiment == 1:
            raise RuntimeError("a MuJoCo fatal error, say")
        return real(spec, run_dir, report, deadline)

    real = experiment.run_experiment
    monkeypatch.setattr("towelsim.runs.executors.run_experiment", broken)
    assert _reproduce(tmp_path, "--experiments", "2", "--tries", "1", "--workers", "1") == 1
    err = capsys.readouterr().err
    assert "experiment table_6_e01 failed: RuntimeError: a MuJoCo fatal error, say" in err
    assert (tmp_path / "experiments" / "table_6_e02" / "result.json").exists()
