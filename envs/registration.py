"""Every towel-picking environment id, registered in one place.

One id per scene; the towel kind, pile size and every other option are keyword arguments
(fields of :class:`~towelsim.envs.TowelPickConfig`)::

    import gymnasium, towelsim
    gymnasium.register_envs(towelsim)
    env = gymnasium.make("towelsim/TowelPickBasket-v0", towel="square_towel", num_towels=2)

Registration names the entry point by string, so it imports neither MuJoCo nor the
environment module.
"""

from __future__ import annotations

import gymnasium as gym

NAMESPACE = "towelsim"
ENTRY_POINT = "towelsim.envs.towel_pick:TowelPickEnv"

#: id (without namespace) -> default keyword arguments of that variant
VARIANTS: dict[str, dict] = {
    "TowelPickBasket-v0": {"scene": "basket", "towel": "towel", "num_towels": 5},
    "TowelPickTable-v0": {"scene": "table", "towel": "square_towel", "num_towels": 5},
}

#: cheap settings for learning: two square towels, 212 x 120 depth, the default pile cache
#: (``gymnasium.make(id, **CHEAP_KWARGS)``)
CHEAP_KWARGS: dict = {"towel": "square_towel", "num_towels": 2, "decimation": 4, "pile_cache": True}

ENV_IDS: tuple[str, ...] = tuple(f"{NAMESPACE}/{name}" for name in VARIANTS)


def register_envs() -> None:
    """Register every id (idempotent: ids already registered are left alone)."""
    for name, kwargs in VARIANTS.items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id not in gym.registry:
            # The env truncates itself after ``max_tries`` (default 2 per towel), which
            # depends on the pile size, so no TimeLimit wrapper is added here.
            gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs))
