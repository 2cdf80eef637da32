"""Scene geometry is defined once, as sites of the scene assets, and read from there."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest
from towelsim.assets import asset_path

from towelsim.errors import ConfigError
from towelsim.robot import robot_config
from towelsim.sim.layouts import LAYOUTS, SITES, Box, layout_from_asset, scene_sites


def test_the_layouts_keep_the_numbers_they_had():
    """Moving the numbers into the assets changed none of them (the planners' ROI crop,
    hence the regression frames, and every pile depend on them bit for bit)."""
    basket, table = LAYOUTS["basket"], LAYOUTS["table"]
    assert basket.roi == Box((-0.26, -0.18, 0.013), (0.26, 0.18, 0.29))
    assert table.roi == Box((-0.35, -0.30, 0.753), (0.35, 0.30, 1.2))
    assert (basket.support_height, basket.camera_height) == (0.010, 0.96)
    assert (table.support_height, table.camera_height) == (0.750, 1.55)
    assert basket.carry_point == (0.50, -0.30, 0.85) and table.carry_point == (0.40, -0.60, 1.30)
    assert robot_config("basket").base_pos == (0.0, -0.55, 0.30)
    assert robot_config("table").base_pos == (0.0, -0.50, 0.90)


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_the_compiled_scene_has_the_sites_where_the_layout_reads_them(name):
    layout = LAYOUTS[name]
    model = mujoco.MjModel.from_xml_path(str(asset_path(layout.asset, "scene.xml")))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for site, pos in scene_sites(layout.asset).items():
        np.testing.assert_array_equal(data.site(site).xpos, pos)
        assert model.site(site).group == 4  # not rendered, in the D435's depth or else
    # the support site lies on the surface the towels land on: a ray from the camera
    # mount straight down meets the support geometry there
    geomid = np.zeros(1, dtype=np.int32)
    start = np.array([0.0, 0.0, layout.camera_height])
    dist = mujoco.mj_ray(model, data, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
    assert start[2] - dist == pytest.approx(layout.support_height, abs=1e-9)


def test_a_scene_without_its_sites_is_a_clear_error(tmp_path, monkeypatch):
    import towelsim.assets as assets

    (tmp_path / "bare").mkdir()
    (tmp_path / "bare" / "scene.xml").write_text("<mujoco><worldbody/></mujoco>")
    monkeypatch.setattr(assets, "asset_path", lambda *parts: tmp_path.joinpath(*parts))
    with pytest.raises(ConfigError, match="defines no site"):
        layout_from_asset(
            "bare",
            drop_half_extent=(0.1, 0.1),
            drop_jitter=(0.0, 0.0),
            bounds=Box((-1, -1, -1), (1, 1, 1)),
            wording="",
        )
    assert set(SITES) >= {"roi_lo", "roi_hi", "camera_mount", "robot_mount"}


def test_the_layouts_import_no_mujoco():
    code = "import towelsim.sim.layouts, sys; assert 'mujoco' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
