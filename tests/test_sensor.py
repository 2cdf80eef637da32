"""The simulated D435: intrinsics, deprojection, noise statistics, invalid input."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from towelsim.errors import SensorError
from towelsim.sensing.sensor import (
    D435,
    D435Config,
    NoiseConfig,
    add_noise,
    deproject,
    stereo_shadow,
)
from towelsim.sim.scene import SceneConfig
from towelsim.world import build_scene


@pytest.fixture(scope="module")
def empty_table():
    """The table scene with no towel: the camera sees the table top 0.80 m below it."""
    return build_scene(SceneConfig(scene="table", num_towels=0))


def test_d435_intrinsics_match_the_datasheet_fov():
    k = D435Config().intrinsics()
    assert (k.width, k.height) == (848, 480)
    assert 2 * np.degrees(np.arctan(424 / k.fx)) == pytest.approx(87.0)
    assert 2 * np.degrees(np.arctan(240 / k.fy)) == pytest.approx(58.0)
    k640 = D435Config(width=640, height=480).intrinsics()
    assert k640.fx == k640.fy == pytest.approx(k.fy)
    for width, height in [(1280, 720), (640, 360), (424, 240)]:  # the 16:9 modes: 87 x 58
        k169 = D435Config(width=width, height=height).intrinsics()
        assert 2 * np.degrees(np.arctan(width / 2 / k169.fx)) == pytest.approx(87.0)
        assert 2 * np.degrees(np.arctan(height / 2 / k169.fy)) == pytest.approx(58.0)


def test_the_env_config_lists_the_sensor_modes():
    from towelsim.envs.config import SENSOR_RESOLUTIONS

    from towelsim.sensing.sensor import RESOLUTIONS

    assert set(SENSOR_RESOLUTIONS) == set(RESOLUTIONS)


def test_a_720p_capture_sees_the_table_at_its_depth(empty_table):
    frame = D435(empty_table.model, D435Config(1280, 720, noise=None)).capture(empty_table.data)
    assert frame.depth.shape == (720, 1280)
    np.testing.assert_allclose(frame.depth[320:400, 560:720], 0.80, atol=1e-3)


def test_deprojection_round_trips_a_known_plane(empty_table):
    camera = D435(empty_table.model, D435Config(noise=None))
    frame = camera.capture(empty_table.data)
    k = frame.intrinsics
    centre = frame.depth[200:280, 350:500]
    np.testing.assert_allclose(centre, 0.80, atol=1e-3)  # table top at 1.55 - 0.75 m
    world = frame.world_cloud()
    np.testing.assert_allclose(world[200:280, 350:500, 2], 0.75, atol=1e-3)
    # the table's +x edge (x = 0.6 m) appears where the row's depth jumps to the floor
    row = frame.depth[240]
    edge_u = np.nonzero(np.abs(np.diff(row[k.width // 2 :])) > 0.3)[0][0] + k.width // 2
    assert world[240, edge_u, 0] == pytest.approx(0.6, abs=2 * 0.8 / k.fx)
    # and deprojecting then projecting returns the pixel
    cam_pts = frame.cloud()[240, [10, 424, edge_u]]
    np.testing.assert_allclose(
        k.project(cam_pts), [[10, 240], [424, 240], [edge_u, 240]], atol=1e-3
    )


def test_image_up_is_world_plus_y(empty_table):
    frame = D435(empty_table.model, D435Config(noise=None)).capture(empty_table.data)
    world = frame.world_cloud()
    assert world[100, 424, 1] > 0 > world[380, 424, 1]
    assert world[240, 100, 0] < 0 < world[240, 700, 0]


@pytest.mark.parametrize("z", [0.5, 0.7, 1.0])
def test_axial_noise_sigma_matches_the_formula(z):
    cfg = NoiseConfig(dropout=0.0, shadows=False)
    fx = D435Config().intrinsics().fx
    depth = np.full((480, 848), z)
    noisy = add_noise(depth, fx, cfg, 0.1, 10.0, np.random.default_rng(0))
    measured = noisy[noisy > 0].std()
    expected = z**2 * cfg.subpixel / (fx * cfg.baseline)
    assert measured == pytest.approx(expected, rel=0.15)


def test_noise_is_seeded_and_can_be_switched_off(empty_table):
    noisy = D435(empty_table.model)
    a = noisy.capture(empty_table.data, np.random.default_rng(3)).depth
    b = noisy.capture(empty_table.data, np.random.default_rng(3)).depth
    c = noisy.capture(empty_table.data, np.random.default_rng(4)).depth
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()
    exact = D435(empty_table.model, D435Config(noise=None)).capture(empty_table.data).depth
    assert (exact[200:280, 350:500] > 0).all()


def test_stereo_shadow_falls_beside_a_step_on_the_far_side():
    fx = D435Config().intrinsics().fx
    depth = np.full((4, 200), 1.0)
    depth[:, 100:] = 0.5  # a closer surface on the right half
    shadow = stereo_shadow(depth, fx * 0.05)
    width = fx * 0.05 * (1 / 0.5 - 1 / 1.0)  # disparity jump, pixels
    cols = np.nonzero(shadow[0])[0]
    assert cols.max() == 99 and len(cols) == pytest.approx(width, abs=1.5)


def test_out_of_range_and_edges_are_invalid():
    fx = D435Config().intrinsics().fx
    depth = np.full((60, 80), 0.7)
    depth[:, :20] = 0.1  # nearer than min range
    depth[:, 60:] = 0.0  # nothing
    noisy = add_noise(depth, fx, NoiseConfig(dropout=0.0), 0.28, 3.0, np.random.default_rng(0))
    # away from the jumps nothing is reported; at them, edge smear may copy the neighbour
    assert (noisy[:, :18] == 0).all() and (noisy[:, 62:] == 0).all()
    assert (noisy[:, 25:55] > 0).mean() > 0.99
    assert (noisy[:, 19] == 0).mean() > 0.2  # edge pixels: invalid about half the time


def test_segmentation_labels_every_towel():
    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=2, seed=1))
    scene.drop_all()
    ids = {t.flex_id: i for i, t in enumerate(scene.towels)}
    frame = D435(scene.model, D435Config(noise=None)).capture(scene.data, segmentation=ids)
    assert set(np.unique(frame.segmentation)) == {0, 1, 2}
    # towel pixels are above the table top, the others are not
    z = frame.world_cloud()[..., 2]
    assert np.nanmin(z[frame.segmentation > 0]) > 0.75
    roi_points = frame.roi_cloud(scene.layout.roi)
    assert len(roi_points) > 1000


def test_a_camera_facing_nothing_raises(empty_table):
    model = empty_table.model
    camera = D435(model)
    saved = model.cam_quat[camera.cam_id].copy()
    model.cam_quat[camera.cam_id] = [0.0, 1.0, 0.0, 0.0]  # turned to look up at the sky
    try:
        mujoco.mj_forward(model, empty_table.data)
        with pytest.raises(SensorError, match="no valid pixel"):
            camera.capture(empty_table.data, np.random.default_rng(0))
    finally:
        model.cam_quat[camera.cam_id] = saved
        mujoco.mj_forward(model, empty_table.data)


@pytest.mark.parametrize("size", [(0, 480), (848, 0), (1280, 800)])
def test_bad_resolution_raises(size):
    with pytest.raises(SensorError):
        D435Config(width=size[0], height=size[1]).intrinsics()


def test_noisy_capture_without_rng_raises(empty_table):
    with pytest.raises(SensorError, match="Generator"):
        D435(empty_table.model).capture(empty_table.data)


def test_deproject_rejects_mismatched_depth():
    k = D435Config().intrinsics()
    with pytest.raises(SensorError):
        deproject(np.ones((10, 10)), k)
    cloud = deproject(np.zeros((k.height, k.width)), k)
    assert np.isnan(cloud).all()


def test_config_is_a_frozen_dataclass():
    with pytest.raises(dataclasses.FrozenInstanceError):
        D435Config().width = 10  # type: ignore[misc]
