"""A pile's geometry in a form any MuJoCo release can load: for comparing releases on the
same scenes.

:meth:`TowelScene.save` writes MuJoCo's full integration state and refuses to load it under
another release (its layout, and the meaning of its plastic entries, change between
releases: 4.2 stores 2D bending yield as dihedral-angle offsets). A *portable* pile keeps
only what every release reads the same way: joint positions and velocities, which towels
are in the pile and which are parked, and the settle record. Loading it starts the
release from that geometry with no plastic (bending-yield) state and no contact memory,
and the scene compiled from the same config must have the same joints (``nq``, ``nv``);
anything else is refused. Both releases of a comparison load the same file, so both start
from identical inputs.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np

from towelsim.errors import ConfigError

#: version of the portable file's layout
PORTABLE_FORMAT = 1


def save_geometry(scene, path: str | Path) -> None:
    """Write ``scene``'s joint positions and velocities, pile membership and settle record."""
    m, d = scene.model, scene.data
    np.savez_compressed(
        path,
        qpos=d.qpos.copy(),
        qvel=d.qvel.copy(),
        gravcomp=m.body_gravcomp.copy(),
        in_pile=np.asarray(scene.in_pile, dtype=int),
        settle_info=json.dumps(scene.settle_info),
        config=json.dumps(_config(scene)),
        made_under=np.asarray(mujoco.__version__),
        format=np.asarray(PORTABLE_FORMAT),
    )


def load_geometry(scene, path: str | Path) -> str:
    """Put the geometry of ``path`` into ``scene`` (built from the same config, not yet
    dropped); returns the MuJoCo release that wrote it."""
    m, d = scene.model, scene.data
    with np.load(path) as f:
        if int(f["format"]) != PORTABLE_FORMAT:
            raise ConfigError(f"{path}: portable pile format {int(f['format'])} is not supported")
        config = json.loads(str(f["config"]))
        if config != _config(scene):
            raise ConfigError(
                f"{path} holds a pile of another scene: {config} is not {_config(scene)}"
            )
        if f["qpos"].shape != (m.nq,) or f["qvel"].shape != (m.nv,):
            raise ConfigError(f"{path}: the scene's joints differ from the saved pile's")
        mujoco.mj_resetData(m, d)
        d.qpos[:] = f["qpos"]
        d.qvel[:] = f["qvel"]
        m.body_gravcomp[:] = f["gravcomp"]
        scene.in_pile = [int(i) for i in f["in_pile"]]
        scene.settle_info = json.loads(str(f["settle_info"]))
        made_under = str(f["made_under"])
    mujoco.mj_forward(m, d)
    scene.monitor.sync(d)
    return made_under


def _config(scene) -> dict:
    """What a portable pile must match: the scene, towels and mesh (physics may differ)."""
    c = scene.cfg
    return (
        {
            "scene": c.scene,
            "towel": c.towel,
            "num_towels": c.num_towels,
            "seed": c.seed,
            "mesh_spacing": c.mesh_spacing,
            "robot": bool(c.robot),
        }
        | ({} if c.top_layer is None else {"top_layer": dataclasses.asdict(c.top_layer)})
        | ({"bending_correction": True} if c.bending_correction else {})
    )
