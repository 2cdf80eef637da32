"""Units of work of a reproduction or comparison: one experiment = one pile.

An :class:`ExperimentSpec` says everything that decides an experiment's result: scene,
towel kind, planner, pile size, protocol, number of tries, physics preset and its two
seeds. The seeds come from ``numpy.random.SeedSequence((seed, pile_key, experiment))``,
so an experiment's result depends on nothing else — not on the order in which experiments
run, nor on how many run in parallel. Experiments that share a ``pile_key`` (Tables 5 and
6; every planner of ``towelsim compare``) start from the same pile and the same camera
noise: a paired comparison.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from towelsim.errors import ConfigError

#: pick until the pile is empty (every try counts), at most ``tries`` tries
UNTIL_EMPTY = "until_empty"
#: make exactly ``tries`` tries, dropping new towels whenever the pile empties
FIXED_TRIES = "fixed_tries"
PROTOCOLS = (UNTIL_EMPTY, FIXED_TRIES)


def experiment_key(arm: str, experiment: int) -> str:
    """The id of experiment number ``experiment`` of ``arm``: ``table_3_e07``."""
    return f"{arm}_e{experiment:02d}"


@dataclasses.dataclass(frozen=True)
class ExperimentSpec:
    """One experiment: a seeded pile and the tries made on it.

    Attributes:
        arm: what the experiment belongs to ("table_1", or a planner in a comparison).
        experiment: 1-based number within the arm ("Experiment No.").
        scene, towel, planner: as in ``towelsim pick``.
        towels: towels in the pile.
        protocol: :data:`UNTIL_EMPTY` or :data:`FIXED_TRIES`.
        tries: the number of tries (fixed) or the most tries allowed (until empty).
        pile_seed: seed of the pile (``SceneConfig.seed``).
        camera_seed: seed of the camera-noise generator.
        physics: name of the physics preset (``towelsim.presets``).
        grasp_model: how cloth is held (``towelsim.robot.grasp.GRASP_MODELS``).
        generator: how the pile's towels are crumpled (``towelsim.presets.GENERATORS``;
            ``None``: the preset's). The protocols (``towelsim.paper.protocols``) name it, so
            that a run's identity says which it was.
        gallery: pictures kept per outcome (success / failure) in this experiment.
    """

    arm: str
    experiment: int
    scene: str
    towel: str
    planner: str
    towels: int
    protocol: str
    tries: int
    pile_seed: int
    camera_seed: int
    physics: str
    gallery: int = 0
    grasp_model: str = "pinch"
    generator: str | None = None

    @property
    def key(self) -> str:
        """A file-name-safe id, unique within a run."""
        return experiment_key(self.arm, self.experiment)

    def stack(self):
        """The experiment's resolved :class:`~towelsim.runs.stack.StackSpec` (its pile seed
        included; the camera seed is the runner's generator, not a setting)."""
        from towelsim.runs.stack import StackSpec

        return StackSpec.from_preset(
            self.physics,
            scene=self.scene,
            towel=self.towel,
            num_towels=self.towels,
            seed=self.pile_seed,
            grasp_model=self.grasp_model,
            planner=self.planner,
            generator=self.generator,
        )

    def validate(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"unknown protocol {self.protocol!r}; choose from {PROTOCOLS}")
        if self.towels < 1:
            raise ConfigError(f"a pile needs at least one towel, got {self.towels}")
        if self.tries < 1:
            raise ConfigError(f"an experiment needs at least one try, got {self.tries}")


def experiment_seeds(seed: int, pile_key: int, experiment: int) -> tuple[int, int]:
    """(pile seed, camera seed) of one experiment, from ``SeedSequence``."""
    if seed < 0:
        raise ConfigError(f"the seed must be non-negative, got {seed}")
    words = np.random.SeedSequence([seed, pile_key, experiment]).generate_state(2)
    return int(words[0]), int(words[1])
