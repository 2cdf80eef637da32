"""The learned grasp-quality map (``towelsim.experiments.rl.rl_graspmap``) on small synthetic
frames and a toy environment with the towel environment's interface."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from towelsim.envs.actions import ViewGeometry, action_pixel
from towelsim.planners.base import CameraPose, Intrinsics

from towelsim.errors import ConfigError
from towelsim.sim.layouts import Box

pytest.importorskip("torch")

from towelsim.experiments.rl import rl_graspmap as gm  # noqa: E402

H, W, F = 48, 64, 8
VIEW = ViewGeometry(
    Intrinsics(W, H, 50.0, 50.0, (W - 1) / 2, (H - 1) / 2),
    CameraPose.looking_down(0.8),
    Box((-1.0, -1.0, 0.0), (0.0, 1.0, 0.5)),  # the half of the view at negative x
).to_dict()


def _depth(bump: tuple[int, int] | None = None) -> np.ndarray:
    depth = np.full((H, W), 0.8, np.float32)
    if bump is not None:
        r, c = bump
        depth[r * F : (r + 1) * F, c * F : (c + 1) * F] = 0.75
    return depth


def test_a_cells_action_points_into_that_cell():
    for cell in [(0, 0), (2, 3), (5, 7)]:
        u, v = action_pixel(gm.cell_action(cell, (H, W), F), (H, W))
        assert (v // F, u // F) == cell


def test_candidates_are_cells_with_depth_inside_the_rois_footprint():
    depth = _depth()
    depth[:F, :F] = 0.0  # no depth in cell (0, 0)
    mask = gm.candidate_mask(depth, VIEW, F)
    assert mask.shape == (H // F, W // F) and not mask[0, 0]
    # the ROI is the half of the view at negative world x: one half of the image columns
    columns = mask[1:].any(axis=0)
    assert columns.sum() == W // F // 2 and (mask[1:, columns]).all()
    assert columns[: W // F // 2].all() or columns[W // F // 2 :].all()


def test_fitting_learns_that_the_raised_cell_succeeds():
    rng = np.random.default_rng(0)
    data = {"x": [], "row": [], "col": [], "y": []}
    for _ in range(64):
        bump = (int(rng.integers(6)), int(rng.integers(8)))
        x = gm.features(_depth(bump), F)
        hit = rng.random() < 0.5
        cell = bump if hit else (int(rng.integers(6)), int(rng.integers(8)))
        data["x"].append(x)
        data["row"].append(cell[0])
        data["col"].append(cell[1])
        data["y"].append(float(cell == bump))
    cfg = gm.GraspMapConfig(epochs=30, batch_size=16, learning_rate=3e-3)
    net = gm.make_net(0)
    import torch

    gm.fit(net, torch.optim.Adam(net.parameters(), lr=cfg.learning_rate), data, cfg, rng)
    scores = gm.GraspMapPolicy(net, F).scores(gm.features(_depth((2, 5)), F))
    assert np.unravel_index(int(scores.argmax()), scores.shape) == (2, 5)


class ToyPick(gym.Env):
    """A raised cell somewhere; a grasp on it is GN = 1; two tries an episode."""

    observation_space = gym.spaces.Dict({"depth": gym.spaces.Box(0, 2, (H, W), np.float32)})
    action_space = gym.spaces.Box(-1, 1, (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.bump = (int(self.np_random.integers(6)), int(self.np_random.integers(4, 8)))
        self.tries = 0
        return {"depth": _depth(self.bump)}, {"view": VIEW}

    def step(self, action):
        u, v = action_pixel(action, (H, W))
        gn = int((v // F, u // F) == self.bump)
        self.tries += 1
        info = {"view": VIEW, "gn": gn, "rejected": False}
        return {"depth": _depth(self.bump)}, float(gn), self.tries >= 2, False, info


def test_learning_checkpoints_and_resumes_with_a_larger_budget(tmp_path):
    cfg = gm.GraspMapConfig(tries=32, pool=4, update_every=8, eval_every=16, curve_episodes=0)
    env = ToyPick()
    policy, state = gm.train(cfg, tmp_path, env, log=lambda _: None)
    assert state["tries"] == 32 and state["episodes"] == 16
    assert (tmp_path / gm.MODEL).exists() and (tmp_path / gm.DATA).exists()
    more = gm.GraspMapConfig(**{**cfg.__dict__, "tries": 48})
    _, resumed = gm.train(more, tmp_path, env, log=lambda _: None)
    assert resumed["tries"] == 48 and resumed["episodes"] == 24
    with np.load(tmp_path / gm.DATA) as f:
        assert len(f["y"]) == 48
    with pytest.raises(ConfigError, match="factor"):
        gm.train(gm.GraspMapConfig(tries=48, factor=4), tmp_path, env, log=lambda _: None)
    loaded = gm.load_policy(tmp_path, more)
    obs, info = env.reset(seed=0)
    assert env.action_space.contains(loaded(obs, info))


def test_a_frame_without_candidates_is_the_no_grasp_action():
    policy = gm.GraspMapPolicy(gm.make_net(0), F)
    action = policy({"depth": np.zeros((H, W), np.float32)}, {"view": VIEW})
    assert action.tolist() == [-1.0, -1.0, 0.0] and policy.last is None


def test_a_cells_score_on_its_patch_is_its_score_on_the_whole_image():
    import torch

    net = gm.make_net(1)
    x = np.random.default_rng(2).normal(size=(1, 2, 30, 40)).astype(np.float32)
    with torch.no_grad():
        whole = net(torch.from_numpy(x))[0, 0].numpy()
        for r, c in [(0, 0), (15, 20), (29, 39), (3, 37)]:
            patch, inside = gm.patches(x, np.array([r]), np.array([c]))
            score = net(torch.from_numpy(patch), torch.from_numpy(inside))
            assert score[0, 0, gm.FIELD, gm.FIELD] == pytest.approx(float(whole[r, c]), abs=1e-5)
