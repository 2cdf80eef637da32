"""Simulated fabric tests: the drape coefficient of a towel's flex cloth (Cusick drapemeter).

The drape test of BS 5058 / ISO 9073-9 (Cusick's drapemeter) clamps a circular specimen,
30 cm across, between two horizontal discs 18 cm across; the unsupported ring falls into
folds (*drape nodes*) under its own weight, and the shadow it casts from a point light
above is traced. The *drape coefficient* is the share of the unsupported ring that still
covers ground seen from above::

    DC = (S - Sd) / (Sf - Sd)

with ``S`` the projected (shadow) area of the draped specimen, ``Sd`` the area of the disc
and ``Sf`` the area of the flat specimen. ``DC = 1`` is a sheet that does not bend (it stays
flat), ``DC → 0`` one that hangs straight down from the disc's rim. :func:`drape_test`
reproduces the test on a towel kind's cloth; ``experiments/studies/drape_study.py`` runs it for both
kinds at the presets' meshes (the JSON is in ``experiments/results/drape/``).

How the specimen is built. The cloth is a MuJoCo shell flex with the parameters
``scene._add_towel`` gives a towel of the same kind (``young``, ``poisson``, the equivalent
``thickness``, ``damping``, the bending yield, friction, the collision radius, self
collision): :func:`cloth_parameters` reads them off the kind, and
``tests/test_drape.py`` checks them against a compiled scene. The scenes' towel is a grid,
so the specimen is too: the grid at the given spacing inside the circle, plus a ring of
vertices on the disc's rim (the clamp's edge) and one on the specimen's edge, each at about
the same spacing, joined by a Delaunay triangulation (:func:`specimen_mesh`); grid points
closer than half a spacing to a ring are dropped. Vertex masses are lumped by area (a third
of each adjacent triangle, times ``W``), so the specimen carries the weight of the fabric
it stands for, as the cantilever strip does (``material_tests``); the scene's regular grid
gets that from MuJoCo's equal split. As in the drapemeter the vertices on and inside the
disc's rim are clamped (their bodies lose their slide joints, so they are welded to the
world); a cylinder under them is the lower disc, which the hanging cloth collides with, and
the floor lies far enough below that a specimen hanging straight down does not reach it.
Flex elasticity needs the ``discrete`` integrator; the solver settings are the given
``PhysicsConfig``'s, written as the scenes write them.

The physical test is notoriously path dependent (Jeong & Phillips, "A study of fabric-drape
behaviour with image analysis, Part I", *J. Textile Inst.* 89(1), 1998: the node count, and
with it DC, varies between repeats of one fabric). A perfectly flat, symmetric specimen on
a grid would buckle into the grid's four-fold mode, so the unsupported vertices start with
seeded random heights of a millimetre or so (``DrapeConfig.perturbation``, ``seed``), and
repeats differ only by the seed. A velocity decay (``drag_time``) settles the cloth
quickly, as in the cantilever test; with the bending yield (plasticity) on, as in the
scenes, the final shape may depend on the path somewhat, like real fabric's.

How S is measured. The triangles of the draped cloth are projected onto the floor plane
and rasterised on a square grid of ``pixel`` (1 mm) cells, a cell counting once if its
centre lies in any triangle (:func:`projected_area`): a union, so folds overlapping in the
view count once, as in a shadow. ``Sf`` is the same raster of the flat specimen (so the
raster's and the polygon's small shortfall against ``π R²`` cancel), ``Sd`` is ``π r²`` of
the disc. Drape nodes are counted as the outward bulges of the specimen's edge: peaks of
the edge vertices' distance from the axis, read around the circle, with a prominence of at
least ``node_prominence`` (5 mm).

What the mesh does. A triangulated membrane that hardly stretches can only fold along its
edges, and drape needs the unsupported ring to shorten round its circumference, i.e. to
fold into nodes. At the ``coarse`` preset's 5 cm the 6 cm ring is a single band of
triangles between the disc's rim and the edge: it cannot fold, and every cloth, however
limp, reads DC ≈ 0.96 with no nodes. ``experiments/studies/drape_study.py`` therefore runs a *limp
control* (the ``towel`` cloth with a 2 mm bending length) beside the towel kinds: its DC is
the floor the mesh itself sets (≈ 0.96 at 5 cm, 0.77 at 3 cm, 0.65 at 1.5 cm), and a towel's
DC is a statement about the fabric only as far as it lies above that floor.

Published values. No drape coefficient measured on terry towelling was found in the
sources searched for this module (the stored public pages on drape testing and on terry
fabrics: Krasteva & Kandzhikova's terry handle study, which ``towels`` cites, measures
bending stiffness, tension, shear, compression and friction but no drape coefficient; the
terry-towel studies found measure absorbency, air permeability and flexural rigidity). So
there is no terry value to compare with. What the sources do give is the scale of the
test: garment fabrics on the Cusick drapemeter fall into 4–8 nodes, and woven dress
fabrics lie around DC 35–60 % (a secondary summary of drape testing,
https://mapofsciences.com/topic/drape-coefficient-testing/, **not terry** and not a primary
measurement). Terry towelling is both heavier (300–600 g/m²) and far thicker than those
fabrics; whether its DC lies above or below their range is not settled by these sources.
The module therefore reports the simulated DC beside that range, clearly labelled, and
the material constants are never tuned to it (:data:`PUBLISHED`).
"""

from __future__ import annotations

import dataclasses
import math
import time

import mujoco
import numpy as np

from towelsim.errors import ConfigError
from towelsim.sim import bending
from towelsim.sim.scene import PhysicsConfig, _write_options
from towelsim.sim.towels import GRAVITY, TowelKind

#: The reference values a simulated DC is set beside; see the module docstring.
PUBLISHED: dict[str, dict] = {
    "terry": {
        "dc": None,
        "note": "no published drape coefficient of terry towelling was found",
    },
    "woven_garment_fabrics": {
        "dc_range": (0.35, 0.60),
        "nodes_range": (4, 8),
        "label": "woven dress fabrics on the Cusick drapemeter (not terry)",
        "source": "https://mapofsciences.com/topic/drape-coefficient-testing/ (secondary summary)",
    },
}


@dataclasses.dataclass(frozen=True)
class DrapeConfig:
    """Geometry, start and settling of a simulated drape test (SI units).

    Attributes:
        specimen_diameter: diameter of the circular specimen (BS 5058 / ISO 9073-9: 30 cm).
        disc_diameter: diameter of the support (clamp) disc (BS 5058 / ISO 9073-9: 18 cm).
        disc_height: height of the disc's top above the floor; must exceed the unsupported
            width so that a limp specimen hangs clear of the floor.
        clamp: weld the vertices on and inside the disc's rim to the world (the drapemeter's
            two discs); ``False`` lets the specimen lie on the disc under friction.
        perturbation: standard deviation (m) of the seeded random heights the unsupported
            vertices start at, to break the mesh's symmetry (0: none).
        seed: seed of that perturbation.
        drag_time: time constant (s) of a velocity decay ``v ← v exp(-dt / drag_time)``
            applied after each step (0: none), as in the cantilever test.
        settle_speed: the specimen is at rest once no vertex moves faster (m/s).
        min_time: simulated seconds before the rest test starts.
        max_time: simulated seconds after which the test gives up (``settled`` is False).
        pixel: raster cell (m) of the projected-area measurement.
        node_prominence: least outward bulge (m) of the edge that counts as a drape node.
    """

    specimen_diameter: float = 0.30
    disc_diameter: float = 0.18
    disc_height: float = 0.15
    clamp: bool = True
    perturbation: float = 0.001
    seed: int = 0
    drag_time: float = 0.1
    settle_speed: float = 2e-3
    min_time: float = 1.0
    max_time: float = 20.0
    pixel: float = 0.001
    node_prominence: float = 0.005

    def validate(self) -> None:
        if not 0.0 < self.disc_diameter < self.specimen_diameter:
            raise ConfigError(
                f"need 0 < disc_diameter < specimen_diameter, got {self.disc_diameter} and "
                f"{self.specimen_diameter} (BS 5058: 0.18 and 0.30 m)"
            )
        overhang = 0.5 * (self.specimen_diameter - self.disc_diameter)
        if self.disc_height <= overhang:
            raise ConfigError(
                f"disc_height {self.disc_height} m must exceed the unsupported width "
                f"{overhang:.3f} m, or a limp specimen lands on the floor"
            )
        positive = {"settle_speed": self.settle_speed, "max_time": self.max_time}
        positive |= {"pixel": self.pixel, "node_prominence": self.node_prominence}
        for name, value in positive.items():
            if not value > 0:
                raise ConfigError(f"{name} must be positive, got {value}")
        if self.perturbation < 0 or self.drag_time < 0 or not 0 <= self.min_time <= self.max_time:
            raise ConfigError(
                "perturbation and drag_time must be >= 0 and 0 <= min_time <= max_time, got "
                f"{self.perturbation}, {self.drag_time}, {self.min_time}, {self.max_time}"
            )
        if self.pixel > 0.05 * self.disc_diameter:
            raise ConfigError(f"pixel {self.pixel} m is too coarse for the disc; use <= 1 mm")


#: BS 5058 / ISO 9073-9 (Cusick): a 30 cm specimen on an 18 cm disc.
BS_5058 = DrapeConfig()
#: The larger variant that secondary sources attribute to ASTM D4848: 36 cm on 12.7 cm.
ASTM_D4848 = DrapeConfig(specimen_diameter=0.36, disc_diameter=0.127, disc_height=0.20)


@dataclasses.dataclass(frozen=True)
class DrapeResult:
    """Outcome of one simulated drape test (areas in m², times in s)."""

    kind: str
    mesh_spacing: float
    drape_coefficient: float
    shadow_area: float
    disc_area: float
    flat_area: float
    nodes: int
    settled: bool
    sim_time: float
    wall_time: float
    vertices: int
    triangles: int
    warnings: int
    seed: int


@dataclasses.dataclass(frozen=True)
class SpecimenMesh:
    """A flat circular specimen: vertices (x, y), triangles, and the two rings' indices."""

    points: np.ndarray  # (n, 2)
    triangles: np.ndarray  # (m, 3), counter-clockwise
    clamped: np.ndarray  # vertex indices on or inside the disc's rim
    rim: np.ndarray  # vertex indices on the specimen's edge, in angular order

    def vertex_areas(self) -> np.ndarray:
        """A third of the area of each triangle at each of its corners (sums to the area)."""
        areas = triangle_areas(self.points, self.triangles)
        out = np.zeros(len(self.points))
        np.add.at(out, self.triangles.ravel(), np.repeat(areas / 3.0, 3))
        return out


# -- the flat specimen ---------------------------------------------------------------------
def _ring(radius: float, spacing: float) -> np.ndarray:
    count = max(8, round(2.0 * math.pi * radius / spacing))
    phi = 2.0 * math.pi * np.arange(count) / count
    return radius * np.stack([np.cos(phi), np.sin(phi)], axis=1)


def specimen_mesh(diameter: float, disc_diameter: float, spacing: float) -> SpecimenMesh:
    """The scene's grid at ``spacing`` inside a circle, plus the disc's rim and the edge."""
    if not 0.0 < spacing < 0.5 * disc_diameter < 0.5 * diameter:
        raise ConfigError(
            f"need 0 < spacing < disc radius < specimen radius, got {spacing}, "
            f"{0.5 * disc_diameter}, {0.5 * diameter}"
        )
    big, small = 0.5 * diameter, 0.5 * disc_diameter
    n = math.ceil(big / spacing)
    axis = spacing * np.arange(-n, n + 1)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    r = np.hypot(grid[:, 0], grid[:, 1])
    keep = (r < big - 0.5 * spacing) & (np.abs(r - small) > 0.5 * spacing)
    grid = grid[keep]
    disc, edge = _ring(small, spacing), _ring(big, spacing)
    points = np.vstack([grid, disc, edge])
    from scipy.spatial import Delaunay

    triangles = _counter_clockwise(points, Delaunay(points).simplices)
    inside = np.flatnonzero(np.hypot(grid[:, 0], grid[:, 1]) < small)
    clamped = np.concatenate([inside, len(grid) + np.arange(len(disc))])
    rim = len(grid) + len(disc) + np.arange(len(edge))
    return SpecimenMesh(points, triangles, clamped, rim)


def _counter_clockwise(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (points[triangles[:, k]] for k in range(3))
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    out = triangles.copy()
    out[cross < 0] = out[cross < 0][:, [0, 2, 1]]
    return out


def triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Areas of triangles given by (x, y) or (x, y, z) vertices."""
    p = points if points.shape[1] == 3 else np.hstack([points, np.zeros((len(points), 1))])
    a, b, c = (p[triangles[:, k]] for k in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


# -- measuring -----------------------------------------------------------------------------
def projected_area(points: np.ndarray, triangles: np.ndarray, pixel: float = 0.001) -> float:
    """Area (m²) of the union of the triangles' projections onto the x-y plane.

    Rasterised: a ``pixel``-sized cell counts if its centre lies inside (or on the edge of)
    any triangle. The error is of order the outline's length times a small share of a
    pixel; overlapping folds count once, as in a shadow.
    """
    xy = np.asarray(points, dtype=float)[:, :2]
    lo = np.floor(xy.min(axis=0) / pixel) - 1
    hi = np.ceil(xy.max(axis=0) / pixel) + 1
    shape = (hi - lo).astype(int)
    covered = np.zeros(shape, dtype=bool)
    for tri in np.asarray(triangles):
        _cover(covered, xy[tri], lo, pixel)
    return float(covered.sum()) * pixel * pixel


def _cover(covered: np.ndarray, corners: np.ndarray, lo: np.ndarray, pixel: float) -> None:
    """Mark the cells whose centres lie in one triangle (edge functions, either winding)."""
    i0, j0 = np.floor(corners.min(axis=0) / pixel - lo).astype(int)
    i1, j1 = np.ceil(corners.max(axis=0) / pixel - lo).astype(int) + 1
    x = (lo[0] + np.arange(i0, i1) + 0.5) * pixel
    y = (lo[1] + np.arange(j0, j1) + 0.5) * pixel
    px, py = np.meshgrid(x, y, indexing="ij")
    sides = []
    for k in range(3):
        (ax, ay), (bx, by) = corners[k], corners[(k + 1) % 3]
        sides.append((bx - ax) * (py - ay) - (by - ay) * (px - ax))
    s = np.stack(sides)
    eps = 1e-15
    inside = np.all(s >= -eps, axis=0) | np.all(s <= eps, axis=0)
    covered[i0:i1, j0:j1] |= inside


def count_nodes(rim_xy: np.ndarray, prominence: float) -> int:
    """Drape nodes: outward bulges of the edge (peaks of its distance from the axis, read
    around the circle) at least ``prominence`` high."""
    from scipy.signal import find_peaks

    radius = np.hypot(rim_xy[:, 0], rim_xy[:, 1])
    n = len(radius)
    if np.ptp(radius) < prominence:
        return 0
    peaks, _ = find_peaks(np.tile(radius, 3), prominence=prominence)
    return int(np.count_nonzero((peaks >= n) & (peaks < 2 * n)))


def drape_coefficient(shadow: float, disc: float, flat: float) -> float:
    """``(S - Sd) / (Sf - Sd)``."""
    if not flat > disc > 0:
        raise ConfigError(f"need flat area > disc area > 0, got {flat} and {disc}")
    return (shadow - disc) / (flat - disc)


# -- the model -----------------------------------------------------------------------------
def cloth_parameters(kind: TowelKind) -> dict:
    """The flex parameters ``scene._add_towel`` gives a towel of ``kind``."""
    return {
        "young": kind.young,
        "poisson": kind.poisson,
        "thickness": kind.shell_thickness,
        "damping": kind.damping,
        "stressyield": [0.0, kind.bending_yield_strain],
        "friction": [kind.friction, 0.005, 0.0001],
        "condim": 3,
        "selfcollide": mujoco.mjtFlexSelf.mjFLEXSELF_AUTO,
        "radius": kind.radius,
    }


def build_spec(
    kind: TowelKind, mesh: SpecimenMesh, physics: PhysicsConfig, cfg: DrapeConfig
) -> mujoco.MjSpec:
    """The drapemeter: floor, disc, and the specimen of ``kind``'s cloth laid flat on it."""
    spec = mujoco.MjSpec()
    _write_options(spec.option, physics)
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.memory = physics.memory_base + physics.memory_per_vertex * len(mesh.points)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.1])
    half = 0.5 * cfg.disc_height
    spec.worldbody.add_geom(
        name="disc",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.5 * cfg.disc_diameter, half, 0.0],
        pos=[0.0, 0.0, half],
        friction=[kind.friction, 0.005, 0.0001],
    )
    points = np.hstack([mesh.points, np.zeros((len(mesh.points), 1))])
    shape = spec.add_mesh(name="specimen")
    shape.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    shape.uservert = points.ravel().tolist()
    shape.userface = mesh.triangles.ravel().tolist()
    gap = kind.radius + 0.0005  # the cloth's collision surface just above the disc
    flex = spec.worldbody.make_flex(
        name="specimen",
        type="mesh",
        dim=2,
        mesh="specimen",
        radius=kind.radius,
        mass=1.0,  # replaced below by area-lumped masses
        elastic2d=3,
        pos=[0.0, 0.0, cfg.disc_height + gap],
    )
    for name, value in cloth_parameters(kind).items():
        setattr(flex, name, value)
    _lump_and_clamp(spec, kind, mesh, cfg)
    return spec


def _lump_and_clamp(spec, kind: TowelKind, mesh: SpecimenMesh, cfg: DrapeConfig) -> None:
    masses = kind.mass_per_area * mesh.vertex_areas()
    clamped = set(mesh.clamped.tolist()) if cfg.clamp else set()
    for k, mass in enumerate(masses):
        body = spec.body(f"specimen_{k}")  # flexcomp names its vertex bodies <name>_<k>
        body.mass = float(mass)
        if k in clamped:
            for joint in list(body.joints):
                spec.delete(joint)


def _start(model, data, mesh: SpecimenMesh, cfg: DrapeConfig) -> np.ndarray:
    """Seeded heights on the free vertices; returns the body id of each vertex."""
    bodies = np.array([model.body(f"specimen_{k}").id for k in range(len(mesh.points))])
    rng = np.random.default_rng(cfg.seed)
    for body in bodies:
        if model.body_jntnum[body] == 3:
            adr = model.jnt_qposadr[model.body_jntadr[body] + 2]  # the z slide
            data.qpos[adr] += cfg.perturbation * rng.standard_normal()
    mujoco.mj_forward(model, data)
    return bodies


def _settle(model, data, cfg: DrapeConfig) -> bool:
    dt = model.opt.timestep
    keep = math.exp(-dt / cfg.drag_time) if cfg.drag_time > 0 else 1.0
    min_steps = round(cfg.min_time / dt)
    for k in range(round(cfg.max_time / dt)):
        mujoco.mj_step(model, data)
        data.qvel[:] *= keep  # drag: kinetic damping, no effect on an elastic equilibrium
        if not np.all(np.isfinite(data.qpos)):
            return False
        if k >= min_steps and np.abs(data.qvel).max(initial=0.0) < cfg.settle_speed:
            return True
    return False


def drape_test(
    kind: TowelKind,
    mesh_spacing: float = 0.03,
    physics: PhysicsConfig | None = None,
    cfg: DrapeConfig | None = None,
    bending_correction: bool = False,
) -> DrapeResult:
    """Simulate the BS 5058 / ISO 9073-9 drape test on ``kind``'s cloth at ``mesh_spacing``
    (``bending_correction``: its bending corrected per triangle size, as a scene's with
    ``SceneConfig.bending_correction``, :mod:`towelsim.sim.bending`)."""
    cfg = cfg or DrapeConfig()
    cfg.validate()
    physics = physics or PhysicsConfig()
    t0 = time.perf_counter()
    mesh = specimen_mesh(cfg.specimen_diameter, cfg.disc_diameter, mesh_spacing)
    model = build_spec(kind, mesh, physics, cfg).compile()
    if bending_correction:
        bending.correct_model(model, [0], kind)
    data = mujoco.MjData(model)
    bodies = _start(model, data, mesh, cfg)
    settled = _settle(model, data, cfg)
    xyz = data.xpos[bodies]
    finite = bool(np.all(np.isfinite(xyz)))
    flat = projected_area(mesh.points, mesh.triangles, cfg.pixel)
    disc = math.pi * (0.5 * cfg.disc_diameter) ** 2
    shadow = projected_area(xyz, mesh.triangles, cfg.pixel) if finite else math.nan
    return DrapeResult(
        kind=kind.name,
        mesh_spacing=mesh_spacing,
        drape_coefficient=drape_coefficient(shadow, disc, flat),
        shadow_area=shadow,
        disc_area=disc,
        flat_area=flat,
        nodes=count_nodes(xyz[mesh.rim, :2], cfg.node_prominence) if finite else 0,
        settled=settled and finite,
        sim_time=float(data.time),
        wall_time=time.perf_counter() - t0,
        vertices=len(mesh.points),
        triangles=len(mesh.triangles),
        warnings=int(sum(w.number for w in data.warning)),
        seed=cfg.seed,
    )
