"""Seeded piles, dropped and settled once and kept on disk (``TowelScene.save`` / ``load``).

A cached pile is the bit-exact state of the settled pile (integration state, parked
towels, pile membership, the drop generator), keyed by the scene's signature: its whole
``SceneConfig`` (seed and physics included), model size and MuJoCo version. A pile from the
cache is therefore the pile ``make_pile`` would have built; only the time to build it is
saved. Writes go to a temporary file renamed into place, so environments running in
parallel processes can share one directory.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from pathlib import Path

import mujoco

from towelsim.sim.scene import SceneConfig, TowelScene
from towelsim.world import build_scene, make_pile


def default_directory() -> Path:
    """``$XDG_CACHE_HOME/towelsim/piles`` (``~/.cache/towelsim/piles`` without it)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "towelsim" / "piles"


class PileSource:
    """Builds settled piles, through an on-disk cache when ``directory`` is given."""

    def __init__(self, directory: str | os.PathLike | bool | None = None):
        if directory is True:
            directory = default_directory()
        self.directory = None if directory in (None, False) else Path(directory).expanduser()
        self.hits = 0
        self.misses = 0

    def path_for(self, scene: TowelScene) -> Path:
        cfg = scene.cfg
        digest = hashlib.sha256(scene.signature().encode()).hexdigest()[:16]
        name = f"{cfg.scene}-{cfg.towel}-{cfg.num_towels}-seed{cfg.seed}-{digest}.npz"
        return self.directory / name

    def get(self, cfg: SceneConfig) -> TowelScene:
        """A settled pile for ``cfg``, with its derived quantities computed
        (``mj_forward``), so a fresh and a cached pile look the same to a camera."""
        if self.directory is None:
            scene = make_pile(cfg)
        else:
            scene = self._cached(cfg)
        mujoco.mj_forward(scene.model, scene.data)
        return scene

    def _cached(self, cfg: SceneConfig) -> TowelScene:
        scene = build_scene(cfg)  # compiling is cheap next to settling
        path = self.path_for(scene)
        if path.is_file():
            try:
                scene.load(path)
                self.hits += 1
                return scene
            except (OSError, ValueError, KeyError, zipfile.BadZipFile):
                pass  # unreadable or stale: build it again and overwrite
        self.misses += 1
        scene = make_pile(cfg)
        self._write(scene, path)
        return scene

    def _write(self, scene: TowelScene, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        scene.save(tmp)
        os.replace(tmp, path)
