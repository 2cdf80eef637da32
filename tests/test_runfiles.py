"""Packed runs (``towelsim.runs.runfiles``): gzip logs and results read, resume, merge and pack.

Synthetic run directories only (a few JSON lines, tiny PNGs): no pile is built and no try
is simulated; the campaign's executor is replaced by one that appends to the log as an
experiment's job does.
"""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest

from towelsim.cli import main
from towelsim.errors import ConfigError
from towelsim.reporting import figures
from towelsim.runs import campaign, checkpoint, merge, runfiles
from towelsim.runs.experiment import LOG, ExperimentResult, experiment_dir
from towelsim.runs.study import ExperimentSpec


def _spec(experiment: int, tries: int = 2) -> ExperimentSpec:
    return ExperimentSpec(
        arm="table_1",
        experiment=experiment,
        scene="table",
        towel="square_towel",
        planner="highest_point",
        towels=1,
        protocol="until_empty",
        tries=tries,
        pile_seed=100 + experiment,
        camera_seed=200 + experiment,
        physics="coarse",
    )


def _row(spec: ExperimentSpec, index: int) -> dict:
    return {"experiment_key": spec.key, "try_index": index, "gn": index % 2}


def _line(spec: ExperimentSpec, index: int) -> str:
    return json.dumps(_row(spec, index))


def _finish(run_dir, spec: ExperimentSpec, tries: int) -> None:
    records = [{"try_index": i, "gn": i % 2} for i in range(tries)]
    result = ExperimentResult(spec, records, stopped="cap")
    checkpoint.write_json(experiment_dir(run_dir, spec) / checkpoint.RESULT, result.to_dict())
    for i in range(tries):
        checkpoint.append_line(run_dir / LOG, _line(spec, i))


def _run(tmp_path, specs, finished) -> object:
    """A run directory holding ``specs``, those in ``finished`` done (their tries logged)."""
    run_dir = tmp_path / "run"
    campaign.claim_run_dir(run_dir, campaign.identity("reproduce", specs), {})
    for spec in finished:
        _finish(run_dir, spec, spec.tries)
    return run_dir


def _png(path, colours: int = 4, alpha: int = 255) -> None:
    from PIL import Image

    rng = np.random.default_rng(0)
    palette = rng.integers(0, 256, (colours, 3))
    pixels = palette[rng.integers(0, colours, (40, 60))].astype(np.uint8)
    rgba = np.dstack([pixels, np.full((40, 60), alpha, np.uint8)])
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(rgba, "RGBA").save(path)


# -- reading -----------------------------------------------------------------------------------
def test_a_packed_log_reads_as_the_plain_one(tmp_path):
    spec = _spec(1)
    for i in range(3):
        checkpoint.append_line(tmp_path / LOG, _line(spec, i))
    with (tmp_path / LOG).open("a") as f:
        f.write('{"experiment_key": "table_1_e01", "try_in')  # torn by a crash
    plain = runfiles.read_tries(tmp_path)
    assert [r["try_index"] for r in plain] == [0, 1, 2]
    checkpoint.pack_file(tmp_path / LOG)
    assert not (tmp_path / LOG).exists() and (tmp_path / f"{LOG}.gz").exists()
    assert runfiles.read_tries(tmp_path) == plain
    assert runfiles.read_tries(tmp_path / "none") == []


def test_packing_gives_the_same_bytes_and_plain_wins_over_packed(tmp_path):
    path = tmp_path / "a.json"
    path.write_text('{"v": 1}\n')
    first = checkpoint.pack_file(path).read_bytes()
    assert gzip.decompress(first) == b'{"v": 1}\n'
    path.write_text('{"v": 1}\n')
    assert checkpoint.pack_file(path).read_bytes() == first  # no time, no name in it
    path.write_text('{"v": 2}\n')  # as after a crash between writing one form and the other
    assert checkpoint.read_text(path) == '{"v": 2}\n'
    assert checkpoint.unpack_file(path) and not checkpoint.packed(path).exists()
    assert path.read_text() == '{"v": 2}\n'


def test_a_damaged_packed_file_is_a_clear_error(tmp_path):
    checkpoint.packed(tmp_path / LOG).write_bytes(b"not gzip")
    with pytest.raises(ConfigError, match="not a readable gzip file"):
        runfiles.read_tries(tmp_path)


def test_results_read_packed_for_committed_tries_and_the_report(tmp_path):
    specs = [_spec(1), _spec(2)]
    run_dir = _run(tmp_path, specs, finished=specs[:1])
    exp = experiment_dir(run_dir, specs[0])
    checkpoint.pack_file(exp / checkpoint.RESULT)
    assert checkpoint.has_result(exp) and checkpoint.committed_tries(exp) == 2
    assert not checkpoint.has_result(experiment_dir(run_dir, specs[1]))
    outcome = campaign.read_finished("reproduce", specs, run_dir)
    assert list(outcome.results) == [specs[0].key] and outcome.resumed_tries == 2


# -- resuming --------------------------------------------------------------------------------
def test_a_run_resumed_with_only_packed_files_loses_nothing(tmp_path, monkeypatch):
    """Experiment 1 finished, experiment 2 checkpointed after one try; log and result
    packed. The resumed run appends experiment 2's second try to the plain log."""
    first, second = _spec(1), _spec(2)
    run_dir = _run(tmp_path, [first, second], finished=[first])
    checkpoint.append_line(run_dir / LOG, _line(second, 0))
    checkpoint.write_json(experiment_dir(run_dir, second) / checkpoint.CHECKPOINT, {"next_try": 1})
    runfiles.pack_run(run_dir, unfinished=True)  # what a stopped run's progress is committed as
    assert checkpoint.packed(run_dir / LOG).exists() and not (run_dir / LOG).exists()

    def resume(specs, run_dir, workers, executor, on_try, deadline):
        for spec in specs:
            exp = experiment_dir(run_dir, spec)
            if (exp / checkpoint.RESULT).exists():  # what run_experiment reads back
                yield (
                    spec,
                    ExperimentResult.from_dict(checkpoint.read_json(exp / checkpoint.RESULT)),
                )
                continue
            checkpoint.append_line(run_dir / LOG, _line(spec, 1))
            _finish_result(run_dir, spec)
            yield spec, ExperimentResult.from_dict(checkpoint.read_result(exp))

    monkeypatch.setattr("towelsim.runs.campaign.run_all", resume)
    outcome = campaign.run_campaign("reproduce", [first, second], run_dir, {}, progress=False)
    assert sorted(outcome.results) == [first.key, second.key] and not outcome.errors
    assert outcome.dropped_log_lines == 0 and outcome.resumed_tries == 3
    assert not list(run_dir.rglob("*.gz"))
    logged = [(r["experiment_key"], r["try_index"]) for r in runfiles.read_tries(run_dir)]
    assert logged == [(first.key, 0), (first.key, 1), (second.key, 0), (second.key, 1)]


def _finish_result(run_dir, spec: ExperimentSpec) -> None:
    records = [{"try_index": i, "gn": i % 2} for i in range(spec.tries)]
    result = ExperimentResult(spec, records, stopped="cap").to_dict()
    checkpoint.write_json(experiment_dir(run_dir, spec) / checkpoint.RESULT, result)
    (experiment_dir(run_dir, spec) / checkpoint.CHECKPOINT).unlink()


def test_unpack_run_restores_every_plain_file(tmp_path):
    specs = [_spec(1), _spec(2)]
    run_dir = _run(tmp_path, specs, finished=specs)
    before = {p: p.read_bytes() for p in run_dir.rglob("*.json*") if p.name != "run.json"}
    runfiles.pack_run(run_dir)
    assert len(runfiles.unpack_run(run_dir)) == 3
    assert {p: p.read_bytes() for p in before} == before


# -- merging ---------------------------------------------------------------------------------
def test_a_packed_source_merges_into_a_packed_run(tmp_path):
    first, second = _spec(1), _spec(2)
    source = _run(tmp_path / "a", [first, second], finished=[first, second])
    runfiles.pack_run(source)
    dest = _run(tmp_path / "b", [first, second], finished=[first])
    checkpoint.pack_file(dest / LOG)
    merge._copy_experiment(source, dest, second.key)
    assert not checkpoint.packed(dest / LOG).exists()
    logged = [(r["experiment_key"], r["try_index"]) for r in runfiles.read_tries(dest)]
    assert logged == [(first.key, 0), (first.key, 1), (second.key, 0), (second.key, 1)]
    assert checkpoint.committed_tries(experiment_dir(dest, second)) == 2


# -- packing ---------------------------------------------------------------------------------
def test_pack_run_packs_a_finished_run_once(tmp_path):
    specs = [_spec(1), _spec(2)]
    run_dir = _run(tmp_path, specs, finished=specs)
    _png(run_dir / "gallery" / "table_1_e01_t00_cloud.png")
    _png(run_dir / runfiles.SHEET, colours=6)
    report = runfiles.pack_run(run_dir)
    assert len(report.packed) == 3 and report.pictures_dropped == 1 and report.sheet_lightened
    assert not (run_dir / "gallery").exists() and not (run_dir / LOG).exists()
    assert report.bytes_after < report.bytes_before and "3 files gzipped" in report.text()
    packed = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    again = runfiles.pack_run(run_dir)
    assert again.packed == [] and not again.sheet_lightened
    assert {p: p.read_bytes() for p in packed} == packed
    assert len(campaign.read_finished("reproduce", specs, run_dir).results) == 2


def test_pack_unfinished_keeps_checkpoints_and_pictures(tmp_path):
    first, second = _spec(1), _spec(2)
    run_dir = _run(tmp_path, [first, second], finished=[first])
    saved = experiment_dir(run_dir, second) / checkpoint.CHECKPOINT
    checkpoint.write_json(saved, {"next_try": 0})
    picture = run_dir / "gallery" / "table_1_e01_t00_cloud.png"
    _png(picture)
    _png(run_dir / runfiles.SHEET)
    report = runfiles.pack_run(run_dir, unfinished=True)
    assert sorted(report.packed) == [f"experiments/{first.key}/result.json", LOG]
    assert report.pictures_dropped == 0 and report.pictures_lightened == 1
    assert saved.exists() and picture.exists() and checkpoint.read_json(saved)["next_try"] == 0


def test_pack_unpack_gives_the_plain_run_back_for_an_older_revision(tmp_path, capsys):
    """What an older towelsim (before packing) needs to resume a packed stopped run."""
    first, second = _spec(1), _spec(2)
    run_dir = _run(tmp_path, [first, second], finished=[first])
    log = (run_dir / LOG).read_bytes()
    result = (experiment_dir(run_dir, first) / checkpoint.RESULT).read_bytes()
    runfiles.pack_run(run_dir, unfinished=True)
    assert not (run_dir / LOG).exists()
    assert main(["pack", "--unpack", str(run_dir)]) == 0
    assert "2 files unpacked" in capsys.readouterr().out
    assert (run_dir / LOG).read_bytes() == log
    assert (experiment_dir(run_dir, first) / checkpoint.RESULT).read_bytes() == result


def test_pack_run_keeps_the_pictures_while_no_sheet_is_drawn(tmp_path):
    run_dir = _run(tmp_path, [_spec(1)], finished=[_spec(1)])
    _png(run_dir / "gallery" / "table_1_e01_t00_cloud.png")
    assert runfiles.pack_run(run_dir).pictures_dropped == 0
    assert (run_dir / "gallery" / "table_1_e01_t00_cloud.png").exists()


def test_pack_refuses_a_run_not_finished_or_no_run(tmp_path, capsys):
    specs = [_spec(1), _spec(2)]
    run_dir = _run(tmp_path, specs, finished=specs[:1])
    with pytest.raises(ConfigError, match="1 experiments are not finished .table_1_e02"):
        runfiles.pack_run(run_dir)
    assert (run_dir / LOG).exists()  # nothing was packed
    assert main(["pack", str(run_dir)]) == 2
    assert main(["pack", str(tmp_path / "nothing")]) == 2
    assert "holds no run" in capsys.readouterr().err


def test_lighten_png_keeps_what_a_palette_cannot_hold(tmp_path):
    from PIL import Image

    few, clear = tmp_path / "few.png", tmp_path / "clear.png"
    _png(few, colours=5)
    original = np.asarray(Image.open(few).convert("RGB"))
    assert runfiles.lighten_png(few)
    with Image.open(few) as image:
        assert image.mode == "P" and np.array_equal(np.asarray(image.convert("RGB")), original)
    assert not runfiles.lighten_png(few)  # already a palette
    _png(clear, alpha=128)
    assert not runfiles.lighten_png(clear)  # transparency: left as it is


def test_the_gallery_sheet_is_kept_when_its_pictures_are_gone(tmp_path):
    sheet = tmp_path / runfiles.SHEET
    _png(sheet)
    before = sheet.read_bytes()
    entry = {
        "outcome": "success",
        "cloud_png": "gallery/x_cloud.png",
        "image_png": "gallery/x_image.png",
    }
    assert figures.gallery([entry], tmp_path, sheet) == sheet
    assert sheet.read_bytes() == before
    assert figures.gallery([], tmp_path, sheet) is None  # no grasp kept at all: no sheet


def test_progress_outside_a_terminal_is_one_plain_line_per_experiment():
    import io

    specs = [_spec(1), _spec(2)]
    stream = io.StringIO()  # a log file: not a terminal
    progress = campaign.Progress(specs, dict.fromkeys((s.key for s in specs), 0), stream=stream)
    result = ExperimentResult(specs[0], [_row(specs[0], 0), _row(specs[0], 1)])
    for record in result.records:
        progress.on_try((specs[0].key, record))
    progress.experiment_done(specs[0], result)
    progress.close()
    text = stream.getvalue()
    assert "\r" not in text and text.count("\n") == 1
    assert text.startswith("[1/2 experiments") and f"{specs[0].key}: 2 tries" in text
