"""Executors: argument checks; Ray (optional) gives the serial results in local mode."""

from __future__ import annotations

import importlib.util

import pytest

from towelsim.errors import ConfigError
from towelsim.paper.protocols import ReproduceConfig, table_specs
from towelsim.runs.executors import run_all


def _specs():
    cfg = ReproduceConfig(tables=(2,), experiments=1, towels=1, max_tries=1, seed=5)
    return table_specs(cfg)


def test_unknown_executor_and_bad_worker_counts_are_config_errors(tmp_path):
    with pytest.raises(ConfigError):
        run_all(_specs(), tmp_path, executor="dask")
    with pytest.raises(ConfigError):
        run_all(_specs(), tmp_path, workers=0)


def test_missing_ray_is_a_clear_config_error(tmp_path, monkeypatch):
    if importlib.util.find_spec("ray") is not None:
        pytest.skip("ray is installed")
    with pytest.raises(ConfigError, match="pip install"):
        list(run_all(_specs(), tmp_path, executor="ray"))


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_ray_on_this_machine_gives_the_serial_results(tmp_path):
    """Ray >= 2.40 has no ``local_mode``: a one-CPU local Ray instance instead."""
    import ray

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        ((spec, by_ray),) = run_all(_specs(), tmp_path / "ray", executor="ray")
    finally:
        ray.shutdown()
    ((_, serial),) = run_all(_specs(), tmp_path / "serial", workers=1)
    assert not isinstance(by_ray, Exception), by_ray
    keep = ("gn", "failure", "lifted", "towels_before")
    assert [{k: r[k] for k in keep} for r in by_ray.records] == [
        {k: r[k] for k in keep} for r in serial.records
    ]
