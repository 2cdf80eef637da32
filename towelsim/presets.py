"""Named simulation presets: the physics, mesh and pick settings used together.

* ``reference`` — the accurate settings every other preset is measured against
  (``BENCHMARKS.md``, physics throughput section): what the physics is, honestly.
* ``fast`` skips work that cannot change the outcome or changed none in paired tests; it
  is offered (and the default) because its GN agreement with ``reference`` on a fixed set
  of seeded tries was measured and recorded (``towelsim bench agreement``).
* ``coarse`` is ``fast`` on a 5 cm towel mesh instead of 3 cm: a *different cloth* (77
  vertices per ``towel`` instead of 198, folds only every 5 cm), offered for runs the 3 cm
  cloth makes too long (the paper's 20-towel protocol). Its tries cannot be paired with
  the 3 cm ones (the piles differ); its GN shares beside theirs on the same seeds are in
  ``BENCHMARKS.md``. ``towelsim bench convergence`` measures how far the 5 cm and 3 cm
  cloth's outcomes are from a converged mesh's: until it has, their numbers are the mesh's.
* ``multires`` is ``coarse`` with the cloth near each grasp re-meshed to grasp scale
  (``towelsim.sim.multires``), for study until ``towelsim bench convergence`` rules on it.
* The mesh presets (:data:`MESH_PRESETS`: ``uniform_15mm``, ``multires_50_10_top15``, ...)
  are ``fast`` on the cloth meshes that benchmark compares, one per condition and named as
  it, so that every command can run its reference and the default it chooses.

A preset is plain data. Build a scene and a picker from it with :meth:`Preset.scene_config`
and :meth:`Preset.pick_config`, so every command (``pick``, ``reproduce``, the Gymnasium
environments) runs the same physics for the same name.
"""

from __future__ import annotations

import dataclasses

from towelsim.errors import ConfigError
from towelsim.robot.grasp import PickConfig
from towelsim.sim.hang import HangConfig
from towelsim.sim.multires import RefineConfig
from towelsim.sim.scene import PhysicsConfig, SceneConfig, SettleConfig, TopLayer

#: how the towels are crumpled before they drop (``towelsim bench piles`` compares them):
#: ``predeform``, an isometric pre-deformation (``towelsim.sim.crumple``); ``hang``, the
#: pre-deformed towel then hung from a seeded vertex (``towelsim.sim.hang``)
GENERATORS = ("predeform", "hang")


def hang_config(generator: str) -> HangConfig | None:
    """``SceneConfig.hang`` of a pile generator (:data:`GENERATORS`)."""
    if generator not in GENERATORS:
        raise ConfigError(f"unknown pile generator {generator!r}; choose from {GENERATORS}")
    return HangConfig() if generator == "hang" else None


@dataclasses.dataclass(frozen=True)
class Preset:
    """Settings that change the cost of the simulation (and possibly its outcome)."""

    name: str
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    settle: SettleConfig = dataclasses.field(default_factory=SettleConfig)
    pick: PickConfig = dataclasses.field(default_factory=PickConfig)
    mesh_spacing: float = 0.03
    top_layer: TopLayer | None = None
    bending_correction: bool = False
    generator: str = "predeform"
    description: str = ""

    def scene_config(self, generator: str | None = None, **kwargs) -> SceneConfig:
        """A :class:`SceneConfig` with this preset's physics and pile generator
        (``generator``, :data:`GENERATORS`, replaces it); ``kwargs`` set the rest (scene,
        towel, num_towels, seed, robot, ...)."""
        kwargs.setdefault("mesh_spacing", self.mesh_spacing)
        kwargs.setdefault("top_layer", self.top_layer)
        kwargs.setdefault("bending_correction", self.bending_correction)
        kwargs.setdefault("hang", hang_config(generator or self.generator))
        return SceneConfig(physics=self.physics, settle=self.settle, **kwargs)

    def pick_config(self, grasp_model: str | None = None) -> PickConfig:
        """The preset's pick settings, with ``grasp_model`` if given (``None``: the
        preset's, i.e. the default ``pinch``)."""
        if grasp_model is None:
            return self.pick
        cfg = dataclasses.replace(self.pick, grasp_model=grasp_model)
        cfg.validate()
        return cfg


REFERENCE = Preset(
    name="reference",
    description="5 ms steps, CG 50 iterations, elliptic cones, 3 cm towel mesh",
)

FAST = Preset(
    name="fast",
    physics=PhysicsConfig(tolerance=1e-4, sleep_tolerance=0.1),
    pick=PickConfig(approach_clearance=0.02, empty_lift_window=0.1, freeze_depth=0.08),
    description=(
        "reference mesh, timestep and cones; CG to 1e-4 instead of 1e-6; a settled pile "
        "sleeps until touched; kinematic approach through free air; an empty lift ends "
        "early; towels more than 8 cm below the grasp are frozen during the try"
    ),
)

COARSE = dataclasses.replace(
    FAST,
    name="coarse",
    mesh_spacing=0.05,
    description="fast on a 5 cm towel mesh (a different, coarser cloth; not the default)",
)

MULTIRES = dataclasses.replace(
    COARSE,
    name="multires",
    pick=dataclasses.replace(COARSE.pick, refine=RefineConfig()),
    description=(
        "coarse, with multi-resolution cloth: the cloth near each grasp re-meshed to 1 cm "
        "from the approach to the end of the lift (towelsim.sim.multires); its agreement "
        "with finer uniform meshes is what `towelsim bench convergence` measures, and until "
        "that benchmark has ruled it is for study, not the default"
    ),
)


def mesh_preset(
    pile_mm: float,
    grasp_mm: float | None = None,
    top_mm: float | None = None,
    bending_correction: bool = False,
) -> Preset:
    """``fast``'s physics on another towel mesh: the pile dropped on a ``pile_mm`` mm mesh,
    its top towel on ``top_mm`` (``None``: the same), and the cloth near each grasp
    re-meshed to ``grasp_mm`` (``None``: not re-meshed, a uniform mesh); with
    ``bending_correction``, the cloth's bending corrected per triangle size
    (``towelsim.sim.bending``; the name ends in ``_bc``). Named as the convergence
    benchmark's condition it is: ``uniform_15mm``, ``multires_50_10_top15``,
    ``uniform_15mm_bc``."""
    refine = None if grasp_mm is None else RefineConfig(spacing=grasp_mm / 1000)
    top = None if top_mm is None else TopLayer(towels=1, spacing=top_mm / 1000)
    if refine is None:
        name = f"uniform_{pile_mm}mm"
        text = f"fast on a uniform {pile_mm / 10:g} cm towel mesh, dropped and picked"
    else:
        name = f"multires_{pile_mm}_{grasp_mm}" + ("" if top is None else f"_top{top_mm}")
        text = (
            f"fast dropped on a {pile_mm / 10:g} cm towel mesh"
            + ("" if top is None else f", its top towel on a {top_mm / 10:g} cm mesh")
            + f"; the cloth near each grasp re-meshed to {grasp_mm / 10:g} cm (radius "
            f"{refine.radius * 100:g} cm) from the approach to the end of the lift"
        )
    if bending_correction:
        name += "_bc"
        text += ", its bending corrected per triangle size (towelsim.sim.bending)"
    return dataclasses.replace(
        FAST,
        name=name,
        mesh_spacing=pile_mm / 1000,
        top_layer=top,
        bending_correction=bending_correction,
        pick=dataclasses.replace(FAST.pick, refine=refine),
        description=text + " (a condition of `towelsim bench convergence`)",
    )


#: the cloth meshes ``towelsim bench convergence`` compares, each a preset of its
#: condition's name, so that any command runs the benchmark's reference or the cloth it
#: names the default (``uniform_30mm`` is ``fast``'s cloth, ``uniform_50mm`` ``coarse``'s,
#: ``multires_50_10`` ``multires``'s, under their own names)
MESH_PRESETS: tuple[Preset, ...] = (
    mesh_preset(50),
    mesh_preset(30),
    mesh_preset(20),
    mesh_preset(15),
    mesh_preset(10),
    mesh_preset(7.5),
    mesh_preset(50, 10),
    mesh_preset(30, 10),
    mesh_preset(50, 15),
    mesh_preset(50, 10, top_mm=15),
    # the same cloths with the bending correction (towelsim.sim.bending): a ladder of its own
    mesh_preset(50, bending_correction=True),
    mesh_preset(30, bending_correction=True),
    mesh_preset(20, bending_correction=True),
    mesh_preset(15, bending_correction=True),
    mesh_preset(10, bending_correction=True),
    mesh_preset(50, 15, bending_correction=True),
    mesh_preset(50, 10, bending_correction=True),
    mesh_preset(20, 15, bending_correction=True),
)

PRESETS: dict[str, Preset] = {p.name: p for p in (REFERENCE, FAST, COARSE, MULTIRES, *MESH_PRESETS)}

#: the preset commands use unless told otherwise: the default ``towelsim bench
#: convergence`` names (``experiments/results/convergence/convergence.json``): 1.5 cm cloth
#: with its bending corrected per triangle size, the cheapest condition that agrees with the
#: reference, which is that cloth itself (its 1 cm spot check agrees with it). Until the
#: ninth session of the campaign it was ``fast`` (3 cm, never converged)
DEFAULT_PRESET = "uniform_15mm_bc"


def get_preset(name: str | Preset | None = None) -> Preset:
    """Look a preset up by name (``None``: the default)."""
    if isinstance(name, Preset):
        return name
    name = DEFAULT_PRESET if name is None else name
    try:
        return PRESETS[name]
    except KeyError:
        known = sorted(PRESETS)
        raise ConfigError(f"unknown physics preset {name!r}; choose from {known}") from None


def names() -> list[str]:
    return sorted(PRESETS)
