"""Simulated fabric tests: the ASTM D1388 cantilever bending test on a towel's flex cloth.

ASTM D1388 (option A) slides a 25 mm wide strip of fabric over the edge of a horizontal
platform until its free end droops to 41.5° below the horizontal; the *bending length* is
half the overhang. Peirce (1930) relates the tip angle ``θ`` (of the chord from the
platform edge to the tip) of a strip of any overhang ``L`` to the bending length by

    c = L · (cos(θ/2) / (8 tan θ))^(1/3),

an empirical fit to the inextensible elastica, which is exact at small angles and reads
about 2 % high at 41.5° and 4 % high at 57° (see :func:`elastica_tip_angle`, which solves
the elastica itself).

:func:`cantilever_test` builds a strip of a towel kind's cloth exactly as the scenes build a
towel (same shell parameters, same kind of grid, the scene's mesh spacing by default), pins
the vertices over the platform (their bodies lose their slide joints, so they are welded
to the world), lets the overhang droop under gravity until it is at rest, and reads the
tip angle. Vertex masses are lumped by the area each vertex represents (``W`` times its
share of the grid cells), so the strip carries the weight of the fabric it stands for.
A little drag on the free vertices (velocity decay) settles the strip quickly; it does
not change the equilibrium (bending plasticity, off by default, would make the result
depend on the path).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from towelsim.sim import bending
from towelsim.sim.towels import GRAVITY, TowelKind

#: The D1388 tip angle, in degrees: the chord angle of the elastica at ``L = 2c``.
ASTM_D1388_ANGLE = 41.5
#: Largest ``L / c`` for which :func:`elastica_tip_angle` is solved (a 73° droop).
ELASTICA_MAX_RATIO = 3.5


@dataclasses.dataclass(frozen=True)
class CantileverConfig:
    """Geometry, mesh and settling of a simulated cantilever test.

    Attributes:
        width: strip width in metres (D1388: 25 mm).
        spacing: target vertex spacing in metres (the scenes' ``mesh_spacing``); the
            spacing along the strip is adjusted so that the platform edge is a vertex row.
        clamp_cells: grid cells over the platform (pinned); one is enough to clamp the
            slope at the edge.
        timestep: physics timestep in seconds (the scenes' reference timestep).
        drag_time: time constant (s) of a velocity decay ``v ← v exp(-dt / drag_time)``
            applied to every vertex after each step (0: none). Flex vertex bodies may not
            carry joint damping, so the drag is applied to ``qvel`` directly.
        settle_speed: the strip is at rest once no free vertex moves faster (m/s).
        min_time: simulated seconds before the rest test starts.
        max_time: simulated seconds after which the test gives up.
        bending_yield_strain: MuJoCo's shell bending yield strain (0: purely elastic).
        bending_correction: the strip's bending corrected per triangle size, as a scene's
            with ``SceneConfig.bending_correction`` (:mod:`towelsim.sim.bending`).
    """

    width: float = 0.025
    spacing: float = 0.03
    clamp_cells: int = 1
    timestep: float = 0.005
    drag_time: float = 0.05
    settle_speed: float = 2e-5
    min_time: float = 0.5
    max_time: float = 20.0
    bending_yield_strain: float = 0.0
    bending_correction: bool = False


def square_cells(overhang: float, spacing: float, **kwargs) -> CantileverConfig:
    """A config whose strip has square cells: the size nearest ``spacing`` that divides
    ``overhang``, the strip as wide as the whole number of them nearest D1388's 25 mm. A
    towel's grid has square cells, and the bending correction reads a triangle's size, so
    the corrected cloth is read on these; ``kwargs`` set the rest of the config."""
    along = overhang / max(1, round(overhang / spacing))
    width = along * max(1, round(CantileverConfig.width / along))
    return CantileverConfig(spacing=along, width=width, **kwargs)


@dataclasses.dataclass(frozen=True)
class CantileverResult:
    """Outcome of one simulated cantilever test (SI units, angle in degrees)."""

    overhang: float
    angle: float
    bending_length: float
    settled: bool
    sim_time: float
    cells_along: int
    cells_across: int
    warnings: int


@dataclasses.dataclass(frozen=True)
class _Strip:
    model: mujoco.MjModel
    tip_bodies: np.ndarray  # body ids of the vertices at the free end
    edge: np.ndarray  # world position of the platform edge (centre line)
    cells: tuple[int, int]


def peirce_bending_length(overhang: float, angle_deg: float) -> float:
    """Peirce's bending length ``c = L (cos(θ/2) / (8 tan θ))^(1/3)`` (ASTM D1388)."""
    if not 0.0 < angle_deg < 90.0:
        raise ValueError(f"tip angle must be within (0, 90) degrees, got {angle_deg}")
    theta = math.radians(angle_deg)
    return overhang * (math.cos(0.5 * theta) / (8.0 * math.tan(theta))) ** (1.0 / 3.0)


def elastica_tip_angle(overhang_ratio: float) -> float:
    """Chord angle (degrees) of an inextensible elastic cantilever under its own weight.

    ``overhang_ratio`` is ``L / c`` with ``c³ = B / q`` (rigidity over weight per length),
    so the loading parameter is ``q L³ / B = (L / c)³``. Solves ``θ'' = -λ (1 - s) cos θ``,
    ``θ(0) = 0``, ``θ'(1) = 0`` by shooting on the clamp curvature; valid for
    ``0 < L / c <= 3.5`` (tip angles up to 73°).
    """
    if not 0.0 < overhang_ratio <= ELASTICA_MAX_RATIO:
        raise ValueError(f"overhang / c must be within (0, 3.5], got {overhang_ratio}")
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    lam = overhang_ratio**3

    def rhs(s, y):
        return [y[1], -lam * (1.0 - s) * math.cos(y[0]), math.cos(y[0]), math.sin(y[0])]

    def end(k0: float) -> np.ndarray:
        sol = solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], rtol=1e-10, atol=1e-12)
        return sol.y[:, -1]

    k0 = brentq(lambda k: end(k)[1], 0.0, 0.5 * lam + 1e-9, xtol=1e-14)
    _, _, x, z = end(k0)
    return math.degrees(math.atan2(z, x))


def elastica_bending_length(overhang: float, angle_deg: float) -> float:
    """The bending length whose elastica droops to ``angle_deg`` (0.2°–73°): the exact inverse."""
    from scipy.optimize import brentq

    if not 0.2 <= angle_deg <= 73.0:
        raise ValueError(f"tip angle must be within 0.2..73 degrees, got {angle_deg}")
    ratio = brentq(lambda r: elastica_tip_angle(r) - angle_deg, 0.3, ELASTICA_MAX_RATIO, xtol=1e-10)
    return overhang / ratio


def _grid(overhang: float, cfg: CantileverConfig) -> tuple[int, int, float, float]:
    """Cells along the overhang, cells across, and the two grid spacings."""
    if overhang <= 0 or cfg.width <= 0 or cfg.spacing <= 0 or cfg.clamp_cells < 1:
        raise ValueError(f"bad cantilever geometry: overhang={overhang}, {cfg}")
    along = max(1, round(overhang / cfg.spacing))
    across = max(1, round(cfg.width / cfg.spacing))
    return along, across, overhang / along, cfg.width / across


def _set_cloth(flex: mujoco.MjsFlex, kind: TowelKind, cfg: CantileverConfig) -> None:
    """The shell parameters of ``scene._add_towel``; no contacts (the strip hangs free)."""
    flex.young = kind.young
    flex.poisson = kind.poisson
    flex.thickness = kind.shell_thickness
    flex.damping = kind.damping
    flex.stressyield = [0.0, cfg.bending_yield_strain]
    flex.contype = 0
    flex.conaffinity = 0
    flex.selfcollide = mujoco.mjtFlexSelf.mjFLEXSELF_NONE


def _build_strip(kind: TowelKind, overhang: float, cfg: CantileverConfig) -> _Strip:
    along, across, hx, hy = _grid(overhang, cfg)
    nx, ny = along + cfg.clamp_cells + 1, across + 1
    spec = mujoco.MjSpec()
    spec.option.timestep = cfg.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    spec.option.solver = mujoco.mjtSolver.mjSOL_CG
    spec.option.iterations = 100
    spec.option.tolerance = 1e-10
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    flex = spec.worldbody.make_flex(
        name="strip",
        type="grid",
        dim=2,
        count=[nx, ny, 1],
        spacing=[hx, hy, 0.01],
        radius=min(kind.radius, 0.25 * min(hx, hy)),  # collision radius only; no contacts
        mass=1.0,  # replaced below by area-lumped masses
        elastic2d=3,
        pos=[0.0, 0.0, 0.0],
    )
    _set_cloth(flex, kind, cfg)
    _lump_and_pin(spec, kind, (nx, ny), (hx, hy), cfg)
    model = spec.compile()
    if cfg.bending_correction:
        bending.correct_model(model, [0], kind)
    return _index(model, (nx, ny), (hx, hy), cfg, (along, across))


def _lump_and_pin(spec, kind, counts, spacings, cfg: CantileverConfig) -> None:
    """Area-lumped vertex masses; the vertices over the platform welded to the world."""
    (nx, ny), (hx, hy) = counts, spacings
    bodies = [b for b in spec.bodies if b.name.startswith("strip_")]
    for k, body in enumerate(bodies):
        i, j = divmod(k, ny)  # the grid numbers vertices with y fastest
        share = (0.5 if i in (0, nx - 1) else 1.0) * (0.5 if j in (0, ny - 1) else 1.0)
        body.mass = kind.mass_per_area * hx * hy * share
        if i <= cfg.clamp_cells:
            for joint in list(body.joints):
                spec.delete(joint)


def _index(model, counts, spacings, cfg: CantileverConfig, cells) -> _Strip:
    (nx, ny), (hx, _) = counts, spacings
    tip = [model.body(f"strip_{(nx - 1) * ny + j}").id for j in range(ny)]
    x0 = -0.5 * (nx - 1) * hx  # the grid is centred on its position
    return _Strip(
        model=model,
        tip_bodies=np.asarray(tip),
        edge=np.array([x0 + cfg.clamp_cells * hx, 0.0, 0.0]),
        cells=cells,
    )


def _tip_angle(strip: _Strip, data: mujoco.MjData) -> float:
    """Chord angle (degrees below horizontal) from the platform edge to the tip's centre."""
    tip = data.xpos[strip.tip_bodies].mean(axis=0) - strip.edge
    return math.degrees(math.atan2(-tip[2], tip[0]))


def _settle(strip: _Strip, data: mujoco.MjData, cfg: CantileverConfig) -> tuple[bool, float]:
    model = strip.model
    steps = round(cfg.max_time / model.opt.timestep)
    min_steps = round(cfg.min_time / model.opt.timestep)
    keep = math.exp(-model.opt.timestep / cfg.drag_time) if cfg.drag_time > 0 else 1.0
    for k in range(steps):
        mujoco.mj_step(model, data)
        data.qvel[:] *= keep  # drag: kinetic damping, no effect on the equilibrium
        if not np.all(np.isfinite(data.qpos)):
            return False, data.time
        speed = np.abs(data.qvel).max(initial=0.0)  # pinned vertices have no dofs
        if k >= min_steps and speed < cfg.settle_speed:
            return True, data.time
    return False, data.time


def cantilever_test(
    kind: TowelKind, overhang: float | None = None, config: CantileverConfig | None = None
) -> CantileverResult:
    """Simulate ASTM D1388 on ``kind``'s cloth; ``overhang`` defaults to ``2 c`` (D1388)."""
    cfg = config or CantileverConfig()
    length = 2.0 * kind.bending_length if overhang is None else overhang
    strip = _build_strip(kind, length, cfg)
    data = mujoco.MjData(strip.model)
    mujoco.mj_forward(strip.model, data)
    settled, sim_time = _settle(strip, data, cfg)
    angle = _tip_angle(strip, data)
    finite = 0.0 < angle < 90.0
    return CantileverResult(
        overhang=length,
        angle=angle,
        bending_length=peirce_bending_length(length, angle) if finite else math.nan,
        settled=settled and finite,
        sim_time=sim_time,
        cells_along=strip.cells[0],
        cells_across=strip.cells[1],
        warnings=int(sum(w.number for w in data.warning)),
    )


def cantilever_bending_length(
    kind: TowelKind, overhang: float | None = None, config: CantileverConfig | None = None
) -> float:
    """The bending length (m) that a simulated D1388 test reads off ``kind``'s cloth."""
    return cantilever_test(kind, overhang, config).bending_length
