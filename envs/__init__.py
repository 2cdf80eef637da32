"""Gymnasium environments: one step is one pick try on a pile of towels.

Ids (``towelsim.envs.registration``): ``towelsim/TowelPickBasket-v0`` and
``towelsim/TowelPickTable-v0``, registered by ``import towelsim``. The classes below are
imported lazily, so importing this package (and ``towelsim``) imports no MuJoCo.

* :class:`TowelPickEnv`, :class:`TowelPickConfig`: the environment and its options;
* :class:`PlannerPolicy`, :class:`RandomPolicy`: the paper's planners and random grasps as
  policies ``policy(obs, info) -> action``.
"""

from __future__ import annotations

import importlib

from .registration import CHEAP_KWARGS, ENV_IDS, VARIANTS, register_envs

_LAZY = {
    "TowelPickEnv": "towel_pick",
    "TowelPickConfig": "config",
    "PlannerPolicy": "policies",
    "RandomPolicy": "policies",
    "ViewGeometry": "actions",
    "PileSource": "pile_cache",
}

__all__ = ["CHEAP_KWARGS", "ENV_IDS", "VARIANTS", "register_envs", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
