"""``towelsim bench convergence --pile20``: the 20-towel timing resumes across runs, from
the drop and from the last try (a fake scene and try, no simulation)."""

from __future__ import annotations

import json
import types

from towelsim.experiments.bench import bench_agreement
from towelsim.experiments.bench import bench_convergence as bc
from towelsim.experiments.bench import convergence_pile20 as p20


class FakeScene:
    """A scene whose whole state is one number, saved and loaded as a file."""

    def __init__(self, cfg):
        self.cfg, self.state, self.settle_info = cfg, 0, {}

    def save(self, path):
        path.write_text(str(self.state))

    def load(self, path):
        self.state = int(path.read_text())


def _fakes(monkeypatch, fail_at: int | None = None):
    tried = []

    def settle_pile(scene, checkpoint=None):
        scene.state, scene.settle_info = 100, {"total_wall_time": 12.34}
        return scene

    def paired_try(scene, preset, planner, seed, k):
        if k == fail_at and not tried.count((k, scene.state)):
            tried.append((k, scene.state))
            raise KeyboardInterrupt  # the run is killed during try k
        tried.append((k, scene.state))
        scene.state += 1  # the pile picked on
        return types.SimpleNamespace(
            gn=k % 2, failure="none", captured=True, wall_s=60.0 + k, sim_time_s=3.0
        )

    monkeypatch.setattr("towelsim.world.build_scene", FakeScene)
    monkeypatch.setattr("towelsim.sim.scene.settle_pile", settle_pile)
    monkeypatch.setattr(bench_agreement, "paired_try", paired_try)
    return tried


def test_a_killed_timing_goes_on_from_the_pile_its_last_try_left(tmp_path, monkeypatch):
    import pytest

    c = bc.CONDITIONS["uniform_20mm"]
    tried = _fakes(monkeypatch, fail_at=2)
    with pytest.raises(KeyboardInterrupt):
        p20.run_pile20(tmp_path, c, 4)
    record = json.loads(p20.record_path(tmp_path, c.name).read_text())
    assert len(record["tries"]) == 2 and not record["finished"]
    assert record["pile_s"] == 12.3
    assert p20.run_pile20(tmp_path, c, 4)
    # tries 0 and 1 on the dropped pile, then 2 and 3 on the pile as try 1 left it
    assert tried == [(0, 100), (1, 101), (2, 102), (2, 102), (3, 103)]
    record = json.loads(p20.record_path(tmp_path, c.name).read_text())
    assert [t["wall_s"] for t in record["tries"]] == [60.0, 61.0, 62.0, 63.0]
    assert record["finished"] and not list((tmp_path / "piles").iterdir())
    assert p20.run_pile20(tmp_path, c, 4)  # nothing left to do
    assert len(tried) == 5


def test_a_timing_stops_before_a_try_at_the_limit(tmp_path, monkeypatch):
    tried = _fakes(monkeypatch)
    assert not p20.run_pile20(tmp_path, bc.CONDITIONS["uniform_20mm"], 2, stop_at=0.0)
    assert tried == [] and not p20.record_path(tmp_path, "uniform_20mm").exists()


def test_every_timing_is_reported_and_the_json_names_the_defaults(tmp_path):
    old = {"condition": "multires_50_10", "pile_s": 676.0, "tries": [{"wall_s": 60.0}]}
    (tmp_path / "pile20.json").write_text(json.dumps(old))  # from before this module
    new = {
        "condition": "uniform_20mm",
        "pile_s": 5000.0,
        "tries": [{"wall_s": 900.0}, {"wall_s": 1100.0}],
        "finished": False,
    }
    p20.record_path(tmp_path, "uniform_20mm").write_text(json.dumps(new))
    timings = p20.read_pile20(tmp_path)
    assert set(timings) == {"multires_50_10", "uniform_20mm"}
    assert timings["uniform_20mm"]["try_s_median"] == 1000.0
    assert timings["multires_50_10"]["finished"]
    assert p20.pick(timings, "uniform_20mm")["condition"] == "uniform_20mm"
    assert p20.pick(timings, None)["condition"] == "multires_50_10"
    assert p20.pick({}, None) is None
    text = "".join(p20.markdown(timings))
    assert "over 2 tries, so far" in text and "`multires_50_10`: median try 60.0 s" in text
    s = bc.summary(tmp_path)
    assert s["pile20"]["condition"] == "multires_50_10" and len(s["pile20_all"]) == 2
