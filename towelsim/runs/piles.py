"""Settled piles shared by the experiments of one run: drop and settle a pile once.

Experiments that start from the same seeded pile (Tables 5 and 6; pile *j* of every
planner in ``towelsim compare``) would each drop and settle it again: on a 20-towel pile
that is minutes per planner. The run instead builds each shared pile once, saves it
(``TowelScene.save``) under ``RUN/piles/``, and the other experiments load it. Saving and
loading restore the full integration state (warm start included), and ``make_pile`` hands
its pile over in the same forwarded form, so every experiment of a pile starts from the same
state and takes the same first picture, whichever experiment happened to build it
(``tests/test_piles.py``).

* :func:`mark_shared` (the campaign, at start) lists the piles that more than one
  experiment uses in ``piles/shared.json``; an experiment whose pile is not listed builds
  it in memory, as before, and nothing is written.
* :func:`settled_pile` (an experiment, at its first try): under a lock per pile, load the
  saved pile, or build and save it. Parallel workers that want the same pile wait for
  the first one's build instead of doing it twice.
* :func:`release` (the campaign, at the end) deletes the saved piles whose experiments have
  all finished, so a finished run directory holds no pile files.
"""

from __future__ import annotations

import collections
from pathlib import Path

from towelsim.runs import checkpoint
from towelsim.runs.study import ExperimentSpec
from towelsim.world import build_scene, make_pile

PILES = "piles"
SHARED = "shared.json"


def pile_id(spec: ExperimentSpec) -> str:
    """What decides the settled pile: scene, towel kind, pile size, physics and seed."""
    return f"{spec.scene}_{spec.towel}_{spec.towels}_{spec.physics}_{spec.pile_seed}"


def _dir(run_dir: Path) -> Path:
    return Path(run_dir) / PILES


def mark_shared(run_dir: Path, specs: list[ExperimentSpec]) -> list[str]:
    """Write the ids of the piles that several experiments start from; returns them."""
    counts = collections.Counter(pile_id(s) for s in specs)
    shared = sorted(k for k, n in counts.items() if n > 1)
    if shared:
        checkpoint.write_json(_dir(run_dir) / SHARED, shared)
    return shared


def is_shared(run_dir: Path, spec: ExperimentSpec) -> bool:
    path = _dir(run_dir) / SHARED
    return path.exists() and pile_id(spec) in checkpoint.read_json(path)


def settled_pile(run_dir: Path, spec: ExperimentSpec, cfg):
    """The experiment's settled pile and whether it was loaded (True) or built here."""
    from towelsim.errors import ConfigError

    key = pile_id(spec)
    where = _dir(run_dir) / key
    path = where / "pile.npz"
    with checkpoint.exclusive(where):
        if path.exists():
            scene = build_scene(cfg)
            try:
                scene.load(path)
                return scene, True
            except ConfigError:  # saved by another MuJoCo or state format: build it again
                pass
        drop = where / "drop.npz"  # resumable towel by towel (``settle_pile``)
        try:
            scene = make_pile(cfg, checkpoint=drop)
        except ConfigError:  # a drop begun under another MuJoCo: begin it again
            drop.unlink()
            scene = make_pile(cfg, checkpoint=drop)
        scene.save(path)
        drop.unlink()
        return scene, False


def release(run_dir: Path, specs: list[ExperimentSpec], finished: set[str]) -> None:
    """Delete the saved piles none of whose experiments is still to run."""
    root = _dir(run_dir)
    if not (root / SHARED).exists():
        return
    waiting = {pile_id(s) for s in specs if s.key not in finished}
    for where in root.iterdir():
        if where.is_dir() and where.name not in waiting:
            for f in where.iterdir():
                f.unlink()
            where.rmdir()
    if not waiting:
        (root / SHARED).unlink()
        _remove_if_empty(root)


def _remove_if_empty(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:
        pass
