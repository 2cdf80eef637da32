"""The towel-picking task as a ``dm_env.Environment``, for dm_control and Acme users.

``dm_env`` comes with dm-control, one of towelsim's dependencies. :class:`TowelPickDmEnv`
wraps a :class:`~towelsim.envs.TowelPickEnv` (the same task, physics and scoring; one step
is one pick try) and speaks dm_env's protocol::

    from towelsim.envs.dm_env_adapter import TowelPickDmEnv
    env = TowelPickDmEnv(seed=0, num_towels=3)          # TowelPickConfig fields
    timestep = env.reset()                               # StepType.FIRST
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))

* observations: the Gymnasium observation dict, with ``specs.BoundedArray`` specs;
* actions: ``specs.BoundedArray((3,) or (4,), float32, -1, 1)``, as in Gymnasium;
* reward: the Gymnasium reward; ``discount`` 0 when the pile is empty (terminated), 1
  otherwise, also on the last step of a truncated episode (dm_env's convention for a time
  limit);
* the episode's seed: drawn from ``numpy.random.default_rng(seed)`` at every ``reset``
  (dm_env's ``reset`` takes no seed), so one ``seed`` fixes every episode;
* ``info`` of the last reset or step (GN, failure, grasp, the try's record) is
  :attr:`TowelPickDmEnv.last_info`.
"""

from __future__ import annotations

import dm_env
import numpy as np
from dm_env import specs
from gymnasium import spaces

from .config import TowelPickConfig


class TowelPickDmEnv(dm_env.Environment):
    """A :class:`~towelsim.envs.TowelPickEnv` as a ``dm_env.Environment``.

    Args:
        seed: seed of the generator that draws every episode's pile seed.
        config: the environment's config; ``**kwargs`` are applied on top of it (fields of
            :class:`~towelsim.envs.TowelPickConfig`).
    """

    def __init__(self, seed: int = 0, config: TowelPickConfig | None = None, **kwargs):
        from .towel_pick import TowelPickEnv

        self.gym_env = TowelPickEnv(config=config, **kwargs)
        self._rng = np.random.default_rng(seed)
        self._observation_spec = _spec(self.gym_env.observation_space, "observation")
        self._action_spec = _spec(self.gym_env.action_space, "action")
        self._needs_reset = True
        self.last_info: dict = {}

    def reset(self) -> dm_env.TimeStep:
        seed = int(self._rng.integers(0, 2**31 - 1))
        obs, self.last_info = self.gym_env.reset(seed=seed)
        self._needs_reset = False
        return dm_env.restart(obs)

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        obs, reward, terminated, truncated, self.last_info = self.gym_env.step(action)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self):
        return self._observation_spec

    def action_spec(self):
        return self._action_spec

    def close(self) -> None:
        self.gym_env.close()


def _spec(space: spaces.Space, name: str):
    """The dm_env spec of a Gymnasium space (Dict of Box and MultiBinary, or a Box)."""
    if isinstance(space, spaces.Dict):
        return {key: _spec(sub, key) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Box):
        return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
    if isinstance(space, spaces.MultiBinary):
        return specs.BoundedArray(space.shape, np.int8, 0, 1, name=name)
    raise TypeError(f"no dm_env spec for {space!r}")
