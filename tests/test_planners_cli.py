"""Smoke tests of ``towelsim plan``, ``towelsim bench planner`` and the k sweep script."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from towelsim.planners import synthetic
from towelsim.planners.io import write_cloud


@pytest.fixture(scope="module")
def ridge_ply(tmp_path_factory):
    ridge = synthetic.Ridge((-0.03, 0.0), math.radians(60), length=1.0)
    frame = synthetic.render(ridge, 0.7, rng=np.random.default_rng(0), noise=True, half_extent=0.1)
    return write_cloud(tmp_path_factory.mktemp("clouds") / "ridge.ply", frame.cloud)


def test_plan_json(ridge_ply, capsys):
    from towelsim.cli import main

    assert main(["plan", str(ridge_ply), "--json", "--planner", "convex_wrinkle_axis"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] and data["planner"] == "convex_wrinkle_axis" and data["frame"] == "camera"
    assert len(data["position"]) == 3 and "total" in data["timings_ms"]


def test_plan_writes_pictures(ridge_ply, tmp_path, capsys):
    from towelsim.cli import main

    assert main(["plan", str(ridge_ply), "--out", str(tmp_path)]) == 0
    assert "grasp at" in capsys.readouterr().out
    assert (tmp_path / "wrinkles.png").stat().st_size > 0
    assert (tmp_path / "grasp_image.png").stat().st_size > 0


def test_plan_reports_no_grasp_and_errors(tmp_path, capsys):
    from towelsim.cli import main

    flat = write_cloud(
        tmp_path / "flat.pcd",
        np.c_[np.random.default_rng(1).uniform(-0.1, 0.1, (5000, 2)), np.full(5000, 0.7)],
    )
    assert main(["plan", str(flat), "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False
    assert main(["plan", str(tmp_path / "missing.ply")]) == 2


def test_bench_planner_on_a_cloud(ridge_ply, capsys, monkeypatch):
    import os
    import warnings

    import numba

    from towelsim.cli import main

    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # restored afterwards
    with warnings.catch_warnings():  # numba tries an older system TBB first and says so
        warnings.filterwarnings("ignore", "The TBB threading layer requires")
        cores, threads = os.sched_getaffinity(0), numba.get_num_threads()
    try:
        assert main(["bench", "planner", "--cloud", str(ridge_ply), "--repeats", "2"]) == 0
    finally:
        os.sched_setaffinity(0, cores)
        numba.set_num_threads(threads)
    out = capsys.readouterr().out
    assert "median ms" in out and "total" in out
    assert "ms target" in out  # the verdict line, whatever it says on this machine


def test_k_sweep_figure(ridge_ply, tmp_path):
    from towelsim.experiments.studies import k_sweep

    assert k_sweep.main([str(ridge_ply), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "k_sweep.png").stat().st_size > 0


def test_plan_on_a_scene_cloud_uses_the_scenes_roi(tmp_path, capsys):
    """``towelsim scene`` writes the full cloud and scene.json: plan reads the ROI there,
    in the camera frame (a camera looking down, image x = world x, image y = -world y)."""
    from towelsim.commands.plan import scene_roi

    rotation = np.diag([1.0, -1.0, -1.0])  # camera-to-world, looking straight down
    record = {
        "camera": {"pose": {"position": [0.0, 0.0, 1.0], "rotation": rotation.tolist()}},
        "roi": {"lo": [-0.2, -0.1, 0.0], "hi": [0.2, 0.3, 0.25]},
    }
    (tmp_path / "scene.json").write_text(json.dumps(record))
    cloud = tmp_path / "cloud.ply"
    cloud.write_text("")
    lo_hi = scene_roi(cloud)
    np.testing.assert_allclose(lo_hi, [-0.2, -0.3, 0.75, 0.2, 0.1, 1.0])
    assert "ROI from" in capsys.readouterr().err
    assert scene_roi(tmp_path / "cloud_roi.ply") is None  # the ROI cloud is planned as is
    assert scene_roi(tmp_path / "elsewhere" / "cloud.ply") is None  # no scene.json


def test_an_unwritable_out_is_refused_before_any_work(tmp_path, capsys, ridge_ply):
    """One line and exit status 2, before the simulation: ``--out`` under a file (root
    ignores permission bits, so a read-only folder would not stop it)."""
    from towelsim.cli import main

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = str(blocker / "out")
    for args in (
        ["scene", "--towels", "1", "--out", out],
        ["pick", "--towels", "1", "--out", out],
        ["reproduce", "--quick", "--table", "6", "--out", out],
        ["compare", "--tries", "1", "--out", out],
        ["plan", str(ridge_ply), "--out", out],
    ):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert "cannot write to --out" in err and "Traceback" not in err


def test_pick_refuses_an_out_holding_earlier_tries(tmp_path, capsys):
    from towelsim.cli import main

    (tmp_path / "tries.jsonl").write_text("{}\n")
    assert main(["pick", "--towels", "1", "--out", str(tmp_path)]) == 2
    assert "earlier pick" in capsys.readouterr().err


def test_the_help_shows_the_defaults(capsys):
    from towelsim.cli import main

    with pytest.raises(SystemExit):
        main(["pick", "--help"])
    text = capsys.readouterr().out
    for snippet in ("(default: table)", "(default: 3)", "(default: convex_wrinkle)"):
        assert snippet in text


def test_json_output_is_clean_of_open3d_warnings(tmp_path, capfd):
    """Open3D's C++ log writes to standard output; with --json nothing but JSON may."""
    from towelsim.cli import main

    bad = tmp_path / "bad.ply"
    bad.write_text("ply\nformat ascii 1.0\nelement vertex 3\nend_header\nnot numbers\n")
    assert main(["plan", str(bad), "--json"]) == 2
    out, err = capfd.readouterr()
    assert out == "" and "no points" in err


@pytest.mark.parametrize("write_ascii", [False, True])
def test_a_ply_is_read_without_open3d_as_open3d_reads_it(tmp_path, write_ascii):
    """``read_ply`` (NumPy) gives Open3D's points for the PLYs Open3D writes."""
    import open3d as o3d
    from towelsim.planners.io import read_cloud, read_ply

    points = np.random.default_rng(0).normal(size=(500, 3))
    path = tmp_path / "c.ply"
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.normals = o3d.utility.Vector3dVector(points)  # more vertex properties than x y z
    o3d.io.write_point_cloud(str(path), cloud, write_ascii=write_ascii)
    ours = read_ply(path)
    theirs = np.asarray(o3d.io.read_point_cloud(str(path)).points)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12 if not write_ascii else 1e-6)
    np.testing.assert_allclose(read_cloud(path), theirs, atol=1e-6)


def test_a_ply_the_numpy_reader_does_not_take_goes_to_open3d(tmp_path):
    from towelsim.planners.io import read_ply

    path = tmp_path / "faces_first.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\n"
        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n1 2 3\n"
    )
    assert read_ply(path) is None
    (tmp_path / "not.ply").write_bytes(b"\x00\x01")
    assert read_ply(tmp_path / "not.ply") is None
