"""PPO training that resumes (``towelsim.experiments.rl.rl_ppo``), on a toy environment with
the towel environment's interface: fast, and the same bookkeeping."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from towelsim.errors import ConfigError

pytest.importorskip("stable_baselines3")

from towelsim.experiments.rl import rl_ppo  # noqa: E402


class ToyPick(gym.Env):
    """One try per step; a grasp left of the image centre succeeds; every third step is
    rejected (not a try); two tries an episode. Records the pile seeds it was reset to."""

    observation_space = gym.spaces.Dict({"depth": gym.spaces.Box(0, 2, (32, 48), np.float32)})
    action_space = gym.spaces.Box(-1, 1, (3,), np.float32)
    resets: list[int] = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        ToyPick.resets.append(options["pile_seed"])
        self.steps = self.tries = 0
        return {"depth": np.full((32, 48), 0.7, np.float32)}, {}

    def step(self, action):
        self.steps += 1
        rejected = self.steps % 3 == 0
        self.tries += not rejected
        reward = 0.0 if rejected else float(action[0] < 0)
        obs = {"depth": np.full((32, 48), 0.7, np.float32)}
        return obs, reward, self.tries >= 2, False, {"rejected": rejected}


def _cfg(**kw) -> rl_ppo.TrainConfig:
    base = dict(tries=32, pool=3, eval_every=16, curve_episodes=1, n_steps=16, batch_size=16)
    return rl_ppo.TrainConfig(**{**base, "factor": 16, "n_epochs": 1, **kw})


def _curve(model) -> dict:
    return {"tries": 2, "successes": 1}


def test_training_checkpoints_resumes_with_a_larger_budget_and_keeps_its_curve(tmp_path):
    ToyPick.resets = []
    model, state = rl_ppo.train(_cfg(), tmp_path, ToyPick, _curve, log=lambda _: None)
    assert state["tries"] >= 32 and state["steps"] >= state["tries"]
    assert (tmp_path / rl_ppo.MODEL).exists()
    first = [r["train_tries"] for r in rl_ppo.read_curve(tmp_path)]
    assert first[0] == 0 and first[-1] == state["tries"] and len(first) >= 3
    # the training stream cycles the pool of piles, in order
    assert ToyPick.resets[:4] == [rl_ppo.TRAIN_PILE_BASE + i % 3 for i in range(4)]
    before = json.loads((tmp_path / rl_ppo.STATE).read_text())

    _, more = rl_ppo.train(_cfg(tries=64), tmp_path, ToyPick, _curve, log=lambda _: None)
    assert more["tries"] >= 64 and more["steps"] > before["steps"]
    assert more["next_episode"][0] > before["next_episode"][0]  # went on in the stream
    curve = [r["train_tries"] for r in rl_ppo.read_curve(tmp_path)]
    assert curve[: len(first)] == first and curve[-1] == more["tries"]  # appended, no new 0


def test_a_resume_with_other_settings_is_refused(tmp_path):
    rl_ppo.train(_cfg(tries=16), tmp_path, ToyPick, None, log=lambda _: None)
    with pytest.raises(ConfigError, match="pool"):
        rl_ppo.train(_cfg(tries=16, pool=5), tmp_path, ToyPick, None, log=lambda _: None)
    with pytest.raises(ConfigError, match="env"):
        rl_ppo.train(_cfg(), tmp_path, ToyPick, None, log=lambda _: None, env_settings={"x": 1})


def test_where_the_piles_are_cached_is_not_a_setting(tmp_path):
    env = {"id": "toy", "num_towels": 2, "pile_cache": "/a"}
    rl_ppo.train(_cfg(tries=16), tmp_path, ToyPick, None, log=lambda _: None, env_settings=env)
    moved = {**env, "pile_cache": "/b"}
    _, state = rl_ppo.train(
        _cfg(tries=16), tmp_path, ToyPick, None, log=lambda _: None, env_settings=moved
    )
    assert state["tries"] >= 16


def test_a_deadline_stops_training_before_its_budget(tmp_path):
    _, state = rl_ppo.train(_cfg(), tmp_path, ToyPick, None, deadline=0.0, log=lambda _: None)
    assert state["tries"] == 0


@pytest.mark.parametrize("bad", [{"tries": 0}, {"n_envs": 0}, {"batch_size": 7}])
def test_bad_training_settings_are_refused(bad, tmp_path):
    with pytest.raises(ConfigError):
        rl_ppo.train(_cfg(**bad), tmp_path, ToyPick, None, log=lambda _: None)
