"""The Gymnasium environments by contract: env checker, determinism, fresh observations,
render modes, vector envs; the action conversion on synthetic depth; the policies.

Every environment test uses cheap settings (one square towel, depth decimated by 4); a
pick try then costs a few seconds on one core, a reset below one.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from towelsim.envs import ENV_IDS, PlannerPolicy, RandomPolicy, TowelPickConfig
from towelsim.envs.actions import (
    InvalidActionError,
    ViewGeometry,
    action_from_grasp,
    grasp_from_action,
    nearest_valid_pixel,
)
from towelsim.envs.observations import decimate, observed_intrinsics
from towelsim.planners.base import CameraPose

import towelsim
from towelsim import planners
from towelsim.errors import ConfigError
from towelsim.sim.layouts import Box

CHEAP = {"towel": "square_towel", "num_towels": 1, "decimation": 4}
#: the image corner: outside the ROI of both scenes, a try that is scored without physics
CORNER = np.array([-1.0, -1.0, 0.0], dtype=np.float32)


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **{**CHEAP, **kwargs})


# -- registration ------------------------------------------------------------------------------
def test_import_registers_every_id():
    gym.register_envs(towelsim)
    assert set(ENV_IDS) <= set(gym.registry)
    assert {"towelsim/TowelPickBasket-v0", "towelsim/TowelPickTable-v0"} <= set(ENV_IDS)


def test_unknown_argument_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown TowelPickEnv argument"):
        gym.make(ENV_IDS[0], towels=3)
    with pytest.raises(ConfigError, match="resolution"):
        gym.make(ENV_IDS[0], resolution=(320, 240))


# -- the contract, over every registered id ----------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env(env_id):
    env = make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_modes_and_fresh_observations(env_id, tmp_path):
    for mode in ("rgb_array", "depth_array"):
        env = make(env_id, render_mode=mode, pile_cache=tmp_path, observe_cloud=True)
        obs, info = env.reset(seed=3)
        frame = env.render()
        if mode == "rgb_array":
            assert frame.dtype == np.uint8 and frame.shape == (360, 480, 3) and frame.std() > 0
        else:
            assert frame.dtype == np.float32 and frame.shape == (480, 848) and frame.max() > 0
        obs2, *_ = env.step(CORNER)
        for key in obs:
            assert not np.shares_memory(obs[key], obs2[key]), key
        before = obs2["depth"].copy()
        obs2["depth"][:] = -1.0  # the env keeps nothing the caller can change
        obs3, _, _, _, info3 = env.step(CORNER)
        assert info3["failure"] == "no_grasp" and np.array_equal(obs3["depth"] > 0, before > 0)
        assert "towel_ids" in info and "towel_ids" not in obs
        env.close()


def test_same_seed_same_rollout_and_the_pile_cache_is_exact(tmp_path):
    """Rollout 1 drops the pile and stores it; rollout 2 reads it back: identical."""

    def rollout():
        env = make("towelsim/TowelPickTable-v0", pile_cache=tmp_path, max_tries=2)
        obs, info = env.reset(seed=7)
        out = [(obs, info)]
        for action in (CORNER, on_a_towel(info)):
            obs, reward, terminated, truncated, info = env.step(action)
            out.append((obs, reward, terminated, truncated, info))
            if terminated:
                break
        hits = env.unwrapped.piles.hits
        env.close()
        return out, hits

    first, hits1 = rollout()
    second, hits2 = rollout()
    assert (hits1, hits2) == (0, 1)
    assert gym.utils.env_checker.data_equivalence(first, second, exact=True)
    last = first[-1]
    assert last[2] == (last[4]["towels_left"] == 0)  # terminated iff the pile is empty
    assert last[2] or last[3]  # two tries with max_tries=2: the episode ended either way
    assert last[4]["grasp"] is not None and last[1] == {0: 0.0, 1: 1.0}.get(last[4]["gn"], -0.5)


def test_truncates_after_max_tries_and_rewards(tmp_path):
    env = make("towelsim/TowelPickTable-v0", max_tries=1, double_grasp_penalty=0.25)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(CORNER)
    assert (reward, terminated, truncated, info["gn"]) == (0.0, False, True, 0)
    assert info["grasp"] is None and info["detail"].startswith("outside the ROI")
    assert [env.unwrapped.reward(gn) for gn in (0, 1, 2, 3)] == [0.0, 1.0, -0.25, -0.25]
    env.close()


def on_a_towel(info: dict) -> np.ndarray:
    """An action at the middle pixel of a towel (from the ground truth in ``info``)."""
    ids = info["towel_ids"]
    rows, cols = np.nonzero(ids)
    k = len(rows) // 2
    h, w = ids.shape
    return np.array([2 * cols[k] / (w - 1) - 1, 2 * rows[k] / (h - 1) - 1, 0.0], np.float32)


def test_async_vector_env_runs(tmp_path):
    fns = [lambda: make("towelsim/TowelPickTable-v0", pile_cache=tmp_path)] * 2
    # "spawn": a forked worker can inherit a lock held by a thread of this process (the GL
    # driver, numba, Open3D) and wait on it for ever; a fresh interpreter cannot.
    envs = gym.vector.AsyncVectorEnv(fns, context="spawn")
    try:
        obs, infos = envs.reset(seed=[0, 1])
        assert obs["depth"].shape == (2, 120, 212)
        actions = np.stack([CORNER, CORNER])
        for _ in range(2):
            obs, rewards, terminated, truncated, infos = envs.step(actions)
        assert rewards.shape == (2,) and not terminated.any()
        envs.action_space.seed(0)
        obs, rewards, *_ = envs.step(envs.action_space.sample())
        assert np.isin(rewards, [-0.5, 0.0, 1.0]).all()
    finally:
        envs.close()


# -- actions on synthetic depth (no MuJoCo) ----------------------------------------------------
def _view(width=212, height=120) -> ViewGeometry:
    cfg = TowelPickConfig(decimation=4)
    return ViewGeometry(
        observed_intrinsics(cfg), CameraPose.looking_down(1.55), Box((-1, -1, 0.7), (1, 1, 1.0))
    )


def test_action_at_a_hole_uses_the_nearest_valid_pixel():
    cfg = TowelPickConfig(decimation=4, hole_radius=24)  # 6 observed pixels
    depth = np.full((120, 212), 0.80, dtype=np.float32)
    depth[50:70, 90:110] = 0.0  # a hole around the centre pixel (106, 60)
    grasp = grasp_from_action(np.zeros(3), depth, _view(), cfg)
    assert grasp.requested_pixel == (106, 60) and grasp.pixel == (110, 60)
    depth[:] = 0.0
    reason = grasp_from_action(np.zeros(3), depth, _view(), cfg)
    assert isinstance(reason, str) and reason.startswith("no depth")
    depth[:] = np.nan
    assert isinstance(grasp_from_action(np.zeros(3), depth, _view(), cfg), str)


def test_nearest_valid_pixel_is_the_nearest():
    depth = np.zeros((9, 9))
    depth[4, 8] = depth[1, 1] = 1.0
    assert nearest_valid_pixel(depth, (6, 4), radius=3) == (8, 4)
    assert nearest_valid_pixel(depth, (4, 4), radius=1) is None


def test_action_round_trip_and_orientation():
    cfg = TowelPickConfig(decimation=4, action_width=True)
    view = _view()
    depth = np.full((120, 212), 0.75, dtype=np.float32)  # a plane at world z = 0.80
    target = np.array([0.12, -0.08, 0.80])
    action = action_from_grasp(target, 0.3, 0.05, view, cfg)
    grasp = grasp_from_action(action, depth, view, cfg)
    assert np.allclose(grasp.position, target, atol=0.004)  # within a (4x decimated) pixel
    assert math.isclose(grasp.w, 0.3, abs_tol=1e-6) and math.isclose(grasp.width, 0.05)
    # closing = cos(w) camera_x + sin(w) camera_y; camera y is world -y looking down
    assert np.allclose(grasp.closing, [math.cos(0.3), -math.sin(0.3), 0.0])
    assert np.allclose(grasp.approach, [0, 0, -1])
    with pytest.raises(InvalidActionError):
        grasp_from_action(np.array([0.0, np.nan, 0.0, 0.0]), depth, view, cfg)


def test_outside_the_roi_is_not_executed():
    cfg = TowelPickConfig(decimation=4)
    view = dataclass_roi(_view(), Box((-0.1, -0.1, 0.7), (0.1, 0.1, 1.0)))
    depth = np.full((120, 212), 0.75, dtype=np.float32)
    assert isinstance(grasp_from_action(CORNER, depth, view, cfg), str)
    assert not isinstance(grasp_from_action(np.zeros(3), depth, view, cfg), str)


def dataclass_roi(view: ViewGeometry, roi: Box) -> ViewGeometry:
    return ViewGeometry(view.intrinsics, view.camera, roi)


def test_decimation_is_the_median_of_valid_pixels():
    depth = np.array([[1.0, 2.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]], dtype=np.float32)
    assert decimate(depth, 2).tolist() == [[2.0, 0.0]]
    k = observed_intrinsics(TowelPickConfig(decimation=4))
    full = observed_intrinsics(TowelPickConfig())
    assert (k.width, k.height) == (212, 120) and math.isclose(k.fx, full.fx / 4)


# -- policies ----------------------------------------------------------------------------------
def test_every_planner_is_a_policy(tmp_path):
    env = make("towelsim/TowelPickTable-v0", num_towels=2, decimation=1, pile_cache=tmp_path)
    obs, info = env.reset(seed=1)
    for name in planners.names():
        policy = PlannerPolicy(name)
        action = policy(obs, info)
        assert env.action_space.contains(action), name
        if policy.last_grasp.ok:  # the action points back at the planner's grasp pixel
            grasp = grasp_from_action(action, obs["depth"], env.unwrapped.view, env.unwrapped.cfg)
            assert np.linalg.norm(grasp.position[:2] - policy.last_grasp.position[:2]) < 0.005
    random_policy = RandomPolicy(env.action_space, seed=0)
    assert env.action_space.contains(random_policy(obs, info))
    env.close()


def test_rl_compare_runs(tmp_path):
    from towelsim.experiments.rl import rl_compare

    args = ["--episodes", "1", "--num-towels", "1", "--decimation", "4", "--max-tries", "1"]
    args += ["--policies", "random", "--pile-cache", str(tmp_path), "--out", str(tmp_path)]
    assert rl_compare.main(args) == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    (summary,) = doc["summaries"]
    assert summary["policy"] == "random" and summary["tries"] == 1
    assert summary["success"]["low"] <= summary["success"]["rate"] <= summary["success"]["high"]


def test_pile_cache_true_is_the_user_cache(monkeypatch, tmp_path):
    from towelsim.envs import PileSource

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert PileSource(True).directory == tmp_path / "towelsim" / "piles"
    assert PileSource(None).directory is None and PileSource(False).directory is None


def test_planner_policy_needs_the_view():
    with pytest.raises(ConfigError, match="view"):
        PlannerPolicy("highest_point")({"depth": np.zeros((120, 212), np.float32)}, {})


def test_rl_compare_trains_an_agent_with_the_rl_extra(tmp_path):
    """In a fresh process: torch must be imported before MuJoCo renders (see import_sb3)."""
    pytest.importorskip("stable_baselines3")
    args = ["--episodes", "1", "--num-towels", "1", "--decimation", "4", "--max-tries", "1"]
    args += ["--policies", "random", "--train-tries", "8", "--pile-cache", str(tmp_path)]
    args += ["--eval-every", "8", "--curve-episodes", "1", "--pool", "2"]
    command = [sys.executable, "-m", "towelsim.experiments.rl.rl_compare", *args]
    result = subprocess.run(
        [*command, "--out", str(tmp_path)], capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr[-2000:]
    doc = json.loads((tmp_path / "results.json").read_text())
    assert list(doc["policies"]) == ["random", "ppo"] and doc["train_tries"] >= 8
    assert doc["eval_episodes"] == 1 and set(doc["policies"]["ppo"]) >= {"tries", "successes"}
    curve = doc["curves"]["ppo"]
    assert [r["train_tries"] for r in curve][0] == 0 and len(curve) == 2
    assert (tmp_path / "curve.png").exists() and (tmp_path / "ppo" / "model.zip").exists()


# -- one try primitive: the environment's try is the benchmark's ---------------------------------
class _FixedPlanner:
    """A planner that returns one given grasp (the grasp an environment step executed)."""

    def __init__(self, grasp: dict):
        self.grasp = grasp

    def plan(self, cloud, camera):
        from towelsim.planners.base import Grasp

        g = self.grasp
        return Grasp(
            np.array(g["position"]),
            np.array(g["approach"]),
            g["w"],
            g["width"],
            "action",
            camera.rotation[:, 0],
        )


def test_the_environment_and_the_benchmark_runner_make_the_same_record():
    """Same pile, same grasp, same camera noise: the step's info["record"] is the record
    the benchmark's runner (``towelsim reproduce``) writes."""
    from towelsim.runs.stack import build
    from towelsim.runs.trial import TrialRunner

    env = make("towelsim/TowelPickTable-v0")
    _, info = env.reset(seed=5, options={"pile_seed": 11})
    _, _, _, _, info = env.step(on_a_towel(info))
    spec = env.unwrapped.stack_spec(11)
    env.close()
    stack = build(spec)  # drops the same pile again
    runner = TrialRunner(
        stack.scene,
        "action",
        camera=spec.sensor,
        rng=np.random.default_rng(5),
        picker=stack.picker,
        replan=spec.replan,
        planner=_FixedPlanner(info["grasp"]),
    )
    record = json.loads(runner.one_try(0).to_json())
    runner.camera.close()
    for key in ("plan_ms", "phase_wall_s", "wall_s"):
        record.pop(key)
    assert info["record"] == record
    assert info["record"]["grasp"]["position"] == info["grasp"]["position"]


class _Unreachable:
    """A stand-in picker: every grasp is out of reach."""

    cfg = None

    def pick(self, position, approach, closing, width):
        from towelsim.robot.grasp import PickResult
        from towelsim.robot.outcome import Failure

        return PickResult(0, [], Failure.UNREACHABLE, detail="out of reach (test)")


def test_an_unreachable_grasp_is_a_rejected_step_and_not_a_try():
    env = make("towelsim/TowelPickTable-v0", replan={"max_replans": 1, "exclusion_radius": 0.05})
    obs0, info = env.reset(seed=0)
    env.unwrapped._picker = _Unreachable()
    action = on_a_towel(info)
    obs, reward, terminated, truncated, info = env.step(action)
    assert info["rejected"] and info["failure"] == "unreachable" and info["tries"] == 0
    assert (reward, terminated, truncated, info["replans_left"]) == (0.0, False, False, 1)
    masked = (obs0["depth"] > 0) & (obs["depth"] == 0)
    assert masked.any() and not ((obs0["depth"] == 0) & (obs["depth"] > 0)).any()
    u, v = info["grasp"]["pixel"]
    assert obs["depth"][v, u] == 0  # the rejected spot itself is gone
    # the same spot again has no depth left; the nearest valid pixel within hole_radius may
    # still be inside the masked disc's rim, so aim at an unmasked towel pixel instead
    rows, cols = np.nonzero((info["towel_ids"] > 0) & (obs["depth"] > 0))
    h, w = obs["depth"].shape
    other = np.array([2 * cols[0] / (w - 1) - 1, 2 * rows[0] / (h - 1) - 1, 0.0], np.float32)
    obs, reward, terminated, truncated, info = env.step(other)
    assert not info["rejected"] and info["failure"] == "unreachable" and info["tries"] == 1
    assert info["record"]["replans"] == 1 and info["record"]["planner"] == "action"
    env.close()


def test_wall_clock_timings_are_opt_in():
    """The first thing an RL user runs is ``check_env``, whose determinism test compares
    infos: wall-clock timings are off by default (``test_check_env`` runs the checker on the
    shipped defaults, only cheaper), and ``info_timings=True`` puts them back."""
    assert TowelPickConfig().info_timings is False
    env = make("towelsim/TowelPickTable-v0", info_timings=True, max_tries=1)
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(CORNER)
    assert "timings" in info and "wall_s" in info["record"]
    env.close()


def test_the_dm_env_adapter_speaks_dm_env():
    """dm_control / Acme users: the same task as a ``dm_env.Environment``."""
    import dm_env
    from towelsim.envs.dm_env_adapter import TowelPickDmEnv

    env = TowelPickDmEnv(seed=3, max_tries=1, observe_roi_mask=True, **CHEAP)
    first = env.reset()
    assert first.first() and first.reward is None
    for key, spec in env.observation_spec().items():
        spec.validate(first.observation[key])
    env.action_spec().validate(CORNER)
    last = env.step(CORNER)  # outside the ROI: scored without physics, and max_tries=1
    assert last.last() and last.step_type == dm_env.StepType.LAST
    assert last.reward == 0.0 and last.discount == 1.0  # truncated, not terminated
    assert env.last_info["failure"] == "no_grasp"
    assert env.step(CORNER).first()  # a step after the end starts a new episode
    env.close()
