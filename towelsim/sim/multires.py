"""Multi-resolution cloth: grasp-scale triangles under the gripper, the coarse pile elsewhere.

The pile is dropped and settled on a coarse mesh. For a try, :class:`FinePatch` re-meshes
the towels whose cloth lies near the grasp with grasp-scale triangles there and puts the
scene on a *fine model* until the gripper is done there; then it puts the scene back on
its own coarse model, carrying the state over. Step by step (:meth:`FinePatch.begin`):

1. **Which towels.** Every towel in the pile with a vertex within ``radius`` of the approach
   axis (measured across it) and no deeper than ``depth`` below the grasp point.
2. **Which triangles.** Each chosen towel's coarse mesh (:class:`~towelsim.sim.towel_mesh.
   TowelMesh`, the compiled flex's own triangles in rest coordinates) is bisected
   (:func:`~towelsim.sim.towel_mesh.refine`) where a triangle's current centroid lies
   within ``radius`` of the axis and above the depth, down to ``spacing``; longest-edge
   bisection grades the mesh outwards by itself (the transition ring). Every coarse vertex
   is kept, so its state maps one to one.
3. **The fine model.** A copy of the scene's spec gets each refined towel as a new flex
   appended after everything else (new vertex bodies resting flat in the park, the towel
   kind's material, masses lumped so that unrefined cloth keeps its coarse masses,
   :func:`~towelsim.sim.towel_mesh.lumped_masses`), and ``extend_spec`` adds what the
   caller needs for the new vertices (the pinch bindings). Appended, nothing else moves:
   every body, joint, geom, flex and equality of the coarse model keeps its index, so the
   arm, the camera, the other towels and their state are copied by prefix.
4. **Transfer.** The coarse towel's copy in the fine model is parked out of the scene
   (gravity compensated, colliding with nothing); the fine towel's vertices take the coarse
   positions and velocities, interpolated on the coarse triangles in rest coordinates (the
   kept vertices exactly). Bending yield (``mjData.plastic``, a dihedral offset per edge)
   is kept on every edge that lies on a coarse edge and zero inside a coarse triangle.
5. **Relaxation and the check.** The fine cloth starts as the coarse cloth's piecewise-flat
   surface, its creases concentrated on the coarse edges; it relaxes for ``relax_time``
   (under the try's constraint contact, or MuJoCo's intersection-free one), the arm where
   it is.
   Then it is checked: no towel-towel contact deeper than the cloth is thick (or, where
   the coarse cloth already had deeper ones, than the deepest of those: the patch adds no
   interpenetration), and no kept vertex moved more than ``max_shift``. If the check
   fails, the towels that failed it are left coarse and the rest tried again (``retries``,
   once by default; the record lists them as ``dropped``); if it fails again, the scene
   goes back to the
   coarse model as it was before step 1 and the try goes on coarse; the record says why
   (the *fallback*).

:meth:`FinePatch.end` carries the state back: every coarse vertex of a refined towel takes
its fine counterpart's position and velocity, each coarse edge the mean bending yield of
the fine edges on it (yield inside a coarse triangle cannot be represented and is dropped),
the rest of the state by prefix; ``on_end`` lets the caller move what it bound to fine
vertices (the pinch's bindings) onto coarse ones.

Every parameter (:class:`RefineConfig`) is chosen by convergence and cost
(``towelsim bench convergence``), never by success rates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np

from towelsim.errors import ConfigError
from towelsim.sim.scene import _set_ipc, towel_material
from towelsim.sim.towel_mesh import TowelMesh, coarse_support, lumped_masses, refine


@dataclasses.dataclass(frozen=True)
class RefineConfig:
    """How the cloth under the gripper is refined.

    Attributes:
        spacing: the grasp-scale triangles' leg length, at most (m).
        radius: cloth within this distance of the approach axis is refined (m): the pads'
            reach (half the 30 mm opening, the pads' half width, and the cloth the closing
            pads can gather).
        depth: cloth deeper than this below the grasp point is left coarse (m).
        relax_time: relaxation under the intersection-free contact before the descent (s).
        max_shift: the largest displacement of a kept vertex the relaxation may cause (m).
        deep_contact: a towel-towel contact deeper than this share of the cloth's thickness
            fails the check.
        relax_intersection_free: relax under MuJoCo's intersection-free contact (the
            drop's); ``False``: under the constraint contact the try runs under. The
            intersection-free contact assumes a start without interpenetration: from cloth
            the constraint contact left interpenetrating (the known fold case's layers, 3 mm
            deep) it pushes layers through each other (41 contacts deeper than before in
            0.05 s), so the default relaxes under the try's own contact.
        retries: after a failed check, try again this many times without the towels that
            failed it (they stay coarse for the try); then fall back.
        relax_frozen: during the relaxation, the towels not refined are frozen
            (:meth:`~towelsim.sim.scene.TowelScene.freeze`: held where they are, touching
            only the refined cloth), so that it costs what the refined cloth costs rather
            than what the whole pile awake costs; ``False`` relaxes the whole pile.
    """

    spacing: float = 0.01
    radius: float = 0.04
    depth: float = 0.06
    relax_time: float = 0.05
    max_shift: float = 0.01
    deep_contact: float = 1.0
    relax_intersection_free: bool = False
    retries: int = 1
    relax_frozen: bool = False

    def validate(self) -> None:
        if not 0.002 <= self.spacing <= 0.1:
            raise ConfigError(f"refine spacing must be within 2..100 mm, got {self.spacing}")
        if self.radius <= 0 or self.depth <= 0:
            raise ConfigError(f"refine radius and depth must be positive, got {self}")
        if self.retries < 0:
            raise ConfigError(f"refine retries must be >= 0, got {self.retries}")
        if self.relax_time < 0 or self.max_shift <= 0 or self.deep_contact <= 0:
            raise ConfigError(f"refine relax_time >= 0, max_shift and deep_contact > 0: {self}")


def fine_name(i: int) -> str:
    return f"towel{i}_fine"


@dataclasses.dataclass
class _Refined:
    """One refined towel: its meshes and where its fine copy lives in the fine model."""

    towel: int
    coarse_mesh: TowelMesh
    mesh: TowelMesh
    rest: np.ndarray  # (n, 3) the fine towel's reference positions (parked)
    index: object = None  # TowelIndex of the fine flex
    coarse_index: object = None  # TowelIndex of the coarse flex
    gravcomp: np.ndarray | None = None  # the coarse towel's before it was parked
    contype: tuple[int, int] = (0, 0)


class FinePatch:
    """Re-meshes the cloth near one grasp and runs the scene on the fine model meanwhile.

    Args:
        scene: a :class:`~towelsim.sim.scene.TowelScene` (on its coarse model).
        cfg: the refinement's parameters.
        extend_spec: ``extend_spec(spec, vertex_body_names)``: adds what the caller needs
            for the fine towels' vertex bodies to the fine model's spec (the pinch's
            binding pool).
    """

    def __init__(
        self,
        scene,
        cfg: RefineConfig | None = None,
        extend_spec: Callable[[mujoco.MjSpec, list[str]], None] | None = None,
    ):
        self.scene = scene
        self.cfg = cfg or RefineConfig()
        self.cfg.validate()
        self.extend_spec = extend_spec
        self.refined: list[_Refined] = []
        self.active = False
        self.record: dict = {}
        self._coarse = None  # (model, data, towels, monitor, unfrozen) while fine
        self._coarse_deepest = 0.0

    # -- step 1 and 2: what to refine ------------------------------------------------------
    def towels_near(self, point: np.ndarray, axis: np.ndarray) -> list[int]:
        """Towels in the pile (not frozen) with cloth in the refinement cylinder: a vertex
        or a triangle's centroid in it (a coarse triangle can cross it with no vertex in)."""
        out = []
        for i in self.scene.in_pile:
            if i in self.scene.frozen:
                continue
            x = self.scene.vertices(i)
            cloth = np.concatenate([x, x[self.scene.triangles(i)].mean(axis=1)])
            if self._inside(cloth, point, axis).any():
                out.append(i)
        return out

    def _inside(self, x: np.ndarray, point: np.ndarray, axis: np.ndarray) -> np.ndarray:
        rel = x - point
        ahead = rel @ axis  # along the approach: positive is deeper
        radial = np.linalg.norm(rel - ahead[:, None] * axis, axis=1)
        return (radial < self.cfg.radius) & (ahead < self.cfg.depth)

    def mesh_for(self, i: int, point: np.ndarray, axis: np.ndarray) -> _Refined:
        """Towel ``i``'s refined mesh around the grasp (not yet in a model)."""
        s = self.scene
        t = s.towels[i]
        coarse = TowelMesh.from_triangles(t.flat, s.triangles(i))
        wants = _by_rest_centroid(coarse, s.vertices(i), self._inside, point, axis)
        mesh = refine(coarse, wants, self.cfg.spacing)
        # the fine towel rests where the coarse one does (parked): kept vertices share the
        # coarse reference positions bit for bit, so their joint positions copy exactly
        return _Refined(i, coarse, mesh, mesh.interpolate(t.rest))

    # -- step 3 to 5 -----------------------------------------------------------------------
    def begin(self, point, axis) -> dict:
        """Refine the cloth near ``point`` (world) for an approach along ``axis`` (unit,
        pointing into the pile) and put the scene on the fine model; returns the record:
        the towels refined, vertices added, and ``fallback`` (why the try runs coarse, or
        ``None``)."""
        if self.active:
            raise RuntimeError("FinePatch.begin() while a patch is active")
        point = np.asarray(point, dtype=float)
        axis = np.asarray(axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        s = self.scene
        towels = self.towels_near(point, axis)
        self.record = {"towels": towels, "added_vertices": 0, "fallback": None}
        if not towels:
            self.record["fallback"] = "no cloth near the grasp"
            return self.record
        self.refined = [self.mesh_for(i, point, axis) for i in towels]
        self.refined = [r for r in self.refined if len(r.mesh.flat) > len(r.coarse_mesh.flat)]
        if not self.refined:
            self.record["fallback"] = "nothing to refine: the cloth there is as fine already"
            return self.record
        self.record["towels"] = [r.towel for r in self.refined]
        self.record["added_vertices"] = int(
            sum(len(r.mesh.flat) - len(r.coarse_mesh.flat) for r in self.refined)
        )
        snapshot = s.snapshot()
        self.record["dropped"] = []
        for attempt in range(1 + self.cfg.retries):
            failing, why = self._attempt()
            if not failing:
                return self.record
            self._leave()
            s.restore(snapshot)
            keep = [r for r in self.refined if r.towel not in failing]
            if attempt == self.cfg.retries or not keep:
                break
            # once more without the towels that failed the check (they stay coarse)
            self.record["dropped"] += sorted(failing)
            self.refined = keep
            self.record["towels"] = [r.towel for r in keep]
            self.record["added_vertices"] = int(
                sum(len(r.mesh.flat) - len(r.coarse_mesh.flat) for r in keep)
            )
        self.refined = []
        self.record["fallback"] = why
        return self.record

    def _attempt(self) -> tuple[set[int], str]:
        """Enter the fine model for ``self.refined``, relax and check; the towels that
        failed the check (empty if none) and why."""
        s = self.scene
        self._coarse_deepest = self.deepest_contact(
            {s.towels[r.towel].flex_id for r in self.refined}
        )
        self._enter(self._fine_model())
        shifts, deep = self._relax()
        shift = max(shifts.values())
        self.record.update(
            relax_shift_m=round(shift, 5),
            deep_contacts=sum(deep.values()),
            deepest_before_m=round(self._coarse_deepest, 5),
        )
        moved = {t for t, d in shifts.items() if d > self.cfg.max_shift}
        sunk = {t for t, n in deep.items() if n}
        if moved:
            return moved | sunk, f"kept vertex moved {1000 * shift:.1f} mm in the relaxation"
        if sunk:
            return sunk, (
                f"{sum(deep.values())} towel-towel contacts deeper than the cloth and than the "
                "coarse cloth's after the relaxation"
            )
        return set(), ""

    def _fine_model(self) -> mujoco.MjModel:
        s = self.scene
        spec = s.spec.copy()
        kind = s.kind
        m0 = s.model
        names_all = []
        for r in self.refined:
            i = r.towel
            t = s.towels[i]
            masses = lumped_masses(r.coarse_mesh, r.mesh, m0.body_mass[t.body])
            names = []
            for k, (p, mass) in enumerate(zip(r.rest, masses, strict=True)):
                b = spec.worldbody.add_body(
                    name=f"{fine_name(i)}_{k}",
                    pos=p.tolist(),
                    mass=float(mass),
                    inertia=[float(m0.body_inertia[t.body[0], 0] * mass / m0.body_mass[t.body[0]])]
                    * 3,
                )
                for ax in np.eye(3):
                    b.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=ax.tolist())
                names.append(b.name)
            flex = spec.add_flex(name=fine_name(i))
            flex.dim = 2
            flex.vertbody = names
            flex.vert = [0.0] * (3 * len(names))
            flex.elem = r.mesh.triangles.ravel().tolist()
            towel_material(flex, kind)
            f0 = t.flex_id
            r.contype = (int(s._unfrozen[0][f0]), int(s._unfrozen[1][f0]))
            flex.contype, flex.conaffinity = r.contype
            names_all += names
        if self.extend_spec is not None:
            self.extend_spec(spec, names_all)
        spec.memory = int(spec.memory + s.cfg.physics.memory_per_vertex * len(names_all))
        return s.compile_spec(spec)

    def _enter(self, fm: mujoco.MjModel) -> None:
        """Copy the coarse state into the fine model and switch the scene to it."""
        s = self.scene
        cm, cd = s.model, s.data
        _copy_model_prefix(cm, fm)
        # the data is made after the options are copied: made before the sleep flag was
        # set, its sleep bookkeeping disagrees with the model's (contact frames fail)
        fd = mujoco.MjData(fm)
        _copy_data_prefix(cd, fd)
        towels = list(s.towels)
        for r in self.refined:
            i = r.towel
            t = s.towels[i]
            q, v = cd.qpos[t.qpos], cd.qvel[t.dof]
            r.coarse_index = t
            r.gravcomp = cm.body_gravcomp[t.body].copy()
            # the coarse copy: parked, flat, gravity compensated, touching nothing
            fd.qpos[t.qpos] = 0.0
            fd.qvel[t.dof] = 0.0
            fm.body_gravcomp[t.body] = 1.0
            fm.flex_contype[t.flex_id] = 0
            fm.flex_conaffinity[t.flex_id] = 0
            fd.plastic[_plastic_slice(fm, t.flex_id)] = 0.0
            r.index = s.index_of(fine_name(i), model=fm, rest=r.rest)
            fd.qpos[r.index.qpos] = r.mesh.interpolate(q)  # displacements: linear, exact
            fd.qvel[r.index.dof] = r.mesh.interpolate(v)
            _carry_plastic_to_fine(cm, cd, t, fm, fd, r)
            towels[i] = r.index
        self._coarse = (cm, cd, s.towels, s.monitor, s._unfrozen)
        s.model, s.data, s.towels = fm, fd, towels
        s.monitor = type(s.monitor)(fm, s.layout.bounds, seed=s.cfg.seed)
        n = cm.nflex  # the coarse flexes' unfrozen bits, then the fine flexes' own
        s._unfrozen = tuple(
            np.concatenate([u, f[n:]])
            for u, f in zip(s._unfrozen, (fm.flex_contype, fm.flex_conaffinity), strict=True)
        )
        for r in self.refined:  # the parked coarse copy stays out even when unfreezing
            s._unfrozen[0][r.coarse_index.flex_id] = 0
            s._unfrozen[1][r.coarse_index.flex_id] = 0
        mujoco.mj_forward(fm, fd)
        s.monitor.sync(fd)
        self.active = True

    def _relax(self) -> tuple[dict[int, float], dict[int, int]]:
        """Relax the fine cloth; per refined towel, the largest displacement of a kept
        vertex and the deep contacts it is in."""
        s = self.scene
        kept = [s.vertices(r.towel)[r.mesh.is_coarse] for r in self.refined]
        steps = round(self.cfg.relax_time / s.model.opt.timestep)
        if steps:
            sleep = s.sleep_enabled
            s.set_sleep(False)
            flexes = [t.flex_id for k, t in enumerate(s.towels) if k in s.in_pile]
            ipc = self.cfg.relax_intersection_free
            frozen = list(s.frozen)
            if self.cfg.relax_frozen:
                refined = {r.towel for r in self.refined}
                held = sorted(set(frozen) | (set(s.in_pile) - refined))
                s.freeze(held)
            if ipc:  # under the drop's iteration budget too (a stalled relax is unstable)
                _set_ipc(s.model, flexes, True)
                s.monitor.max_iterations = s.cfg.physics.ipc_max_iterations
            try:
                s.step(steps)
            finally:
                if ipc:
                    s.monitor.max_iterations = None
                    _set_ipc(s.model, flexes, False)
                if self.cfg.relax_frozen and frozen:
                    s.freeze(frozen)  # back to the try's own frozen towels
                elif self.cfg.relax_frozen:
                    s.unfreeze()
                s.set_sleep(sleep)
                mujoco.mj_forward(s.model, s.data)
        shifts = {
            r.towel: float(np.linalg.norm(s.vertices(r.towel)[r.mesh.is_coarse] - k0, axis=1).max())
            for r, k0 in zip(self.refined, kept, strict=True)
        }
        return shifts, self._deep_contacts()

    def _flex_contacts(self, flexes: set[int]) -> tuple[np.ndarray, np.ndarray]:
        """The towel-towel contacts (flex against flex) touching ``flexes``: their flex
        pairs (n, 2) and ``dist`` (n,)."""
        d = self.scene.data
        if d.ncon == 0:
            return np.zeros((0, 2), dtype=int), np.zeros(0)
        pair = np.asarray(d.contact.flex)[: d.ncon]
        dist = np.asarray(d.contact.dist)[: d.ncon]
        keep = (pair >= 0).all(axis=1) & np.isin(pair, list(flexes)).any(axis=1)
        return pair[keep], dist[keep]

    def deepest_contact(self, flexes: set[int]) -> float:
        """The deepest towel-towel contact (its ``dist``, m; 0 if none) touching ``flexes``."""
        _, dist = self._flex_contacts(flexes)
        return float(min(0.0, dist.min())) if len(dist) else 0.0

    def _deep_contacts(self) -> dict[int, int]:
        """Per refined towel, its contacts deeper than both the cloth's thickness (times
        ``deep_contact``) and the deepest the coarse cloth had there before: what the
        patch added."""
        s = self.scene
        limit = min(-self.cfg.deep_contact * s.kind.thickness, self._coarse_deepest) - 1e-4
        of_flex = {r.index.flex_id: r.towel for r in self.refined}
        pair, dist = self._flex_contacts(set(of_flex))
        deep = {r.towel: 0 for r in self.refined}
        for f1, f2 in pair[dist < limit]:
            for f in {int(f1), int(f2)} & set(of_flex):
                deep[of_flex[f]] += 1
        return deep

    # -- the way back ------------------------------------------------------------------------
    def end(self) -> None:
        """Carry the state back onto the coarse model and switch the scene to it."""
        if not self.active:
            return
        self._leave(carry=True)
        self.refined = []

    def abandon(self) -> None:
        """Back to the coarse model without carrying the fine state (the caller restores a
        snapshot of the coarse scene, e.g. after an unstable step)."""
        if self.active:
            self._leave(carry=False)
        self.refined = []

    def _leave(self, carry: bool = False) -> None:
        s = self.scene
        fm, fd = s.model, s.data
        cm, cd, towels, monitor, unfrozen = self._coarse
        if carry:
            _copy_model_prefix(fm, cm)
            _copy_data_prefix(fd, cd)
            for r in self.refined:
                t = r.coarse_index
                kept = np.flatnonzero(r.mesh.is_coarse)
                order = r.mesh.coarse[kept]
                cd.qpos[t.qpos[order]] = fd.qpos[r.index.qpos[kept]]
                cd.qvel[t.dof[order]] = fd.qvel[r.index.dof[kept]]
                cm.body_gravcomp[t.body] = r.gravcomp
                cm.flex_contype[t.flex_id], cm.flex_conaffinity[t.flex_id] = r.contype
                _carry_plastic_to_coarse(fm, fd, r, cm, cd, t)
            for w in range(len(cd.warning)):  # the fine data counted from zero
                cd.warning[w].number += fd.warning[w].number
        s.model, s.data, s.towels, s.monitor, s._unfrozen = cm, cd, towels, monitor, unfrozen
        if carry:
            # the coarse data's trees still sleep where the pile slept before the try, but
            # the cloth moved meanwhile: wake them all (the next settle lets them sleep)
            s.set_sleep(False)
        mujoco.mj_forward(cm, cd)
        s.monitor.sync(cd)
        self.active = False

    def coarse_vertices(self, towel: int, fine_vertices: np.ndarray) -> np.ndarray:
        """The coarse vertices that fine vertices of ``towel`` were interpolated from (for
        moving what was bound to them onto the coarse cloth)."""
        r = next(r for r in self.refined if r.towel == towel)
        out: list[int] = []
        for v in np.asarray(fine_vertices, dtype=int):
            out += [c for c in coarse_support(r.mesh, int(v)) if c not in out]
        return np.array(sorted(out), dtype=int)


# -- helpers -----------------------------------------------------------------------------------
def _by_rest_centroid(coarse: TowelMesh, x: np.ndarray, inside, point, axis):
    """``wants`` for :func:`refine`: a triangle is wanted if its current centroid, the
    coarse positions interpolated at its rest centroid, is in the refinement region."""

    def wants(centroids: np.ndarray, _tri) -> np.ndarray:
        return inside(coarse.positions_at(x, centroids), point, axis)

    return wants


#: model arrays that towelsim changes at run time, copied between the coarse and fine model
_RUNTIME_MODEL = (
    "body_gravcomp",
    "body_invweight0",
    "dof_invweight0",
    "dof_M0",
    "dof_armature",
    "geom_friction",
    "geom_condim",
    "flex_contype",
    "flex_conaffinity",
    "flex_ipc",
    "eq_data",
    "eq_solref",
    "eq_solimp",
)
#: data arrays copied by prefix (the fine model's are the coarse model's, extended)
_PREFIX_DATA = (
    "qpos",
    "qvel",
    "act",
    "ctrl",
    "qacc_warmstart",
    "eq_active",
    "plastic",
    "mocap_pos",
    "mocap_quat",
    "qfrc_applied",
)


def _copy_model_prefix(src: mujoco.MjModel, dst: mujoco.MjModel) -> None:
    for name in _RUNTIME_MODEL:
        a, b = getattr(src, name), getattr(dst, name)
        n = min(len(a), len(b))
        b[:n] = a[:n]
    for name in (
        "timestep",
        "iterations",
        "tolerance",
        "impratio",
        "enableflags",
        "disableflags",
        "integrator",
        "solver",
        "cone",
        "sleep_tolerance",
    ):
        if hasattr(src.opt, name):
            setattr(dst.opt, name, getattr(src.opt, name))


def _copy_data_prefix(src: mujoco.MjData, dst: mujoco.MjData) -> None:
    dst.time = src.time
    for name in _PREFIX_DATA:
        a, b = getattr(src, name), getattr(dst, name)
        n = min(len(a), len(b))
        b[:n] = a[:n]


def _plastic_slice(m: mujoco.MjModel, f: int) -> slice:
    adr = int(m.flex_plasticadr[f]) if hasattr(m, "flex_plasticadr") else -1
    if adr < 0:
        return slice(0, 0)
    return slice(adr, adr + int(m.flex_edgenum[f]))


def _edges(m: mujoco.MjModel, f: int) -> np.ndarray:
    adr, num = int(m.flex_edgeadr[f]), int(m.flex_edgenum[f])
    return np.sort(m.flex_edge[adr : adr + num], axis=1)


def _edge_owner(mesh: TowelMesh, edges: np.ndarray) -> list[tuple[int, int] | None]:
    """For each fine edge, the coarse edge it lies on (sorted pair), or None (inside a
    coarse triangle): its vertices' coarse supports span at most that edge's two ends."""
    support = [set(coarse_support(mesh, v)) for v in range(len(mesh.flat))]
    out: list[tuple[int, int] | None] = []
    for a, b in edges:
        both = support[int(a)] | support[int(b)]
        out.append(tuple(sorted(both)) if len(both) == 2 else None)
    return out


def _carry_plastic_to_fine(cm, cd, t, fm, fd, r: _Refined) -> None:
    src, dst = _plastic_slice(cm, t.flex_id), _plastic_slice(fm, r.index.flex_id)
    if src.stop == src.start or dst.stop == dst.start:
        return
    coarse = {tuple(e): cd.plastic[src][k] for k, e in enumerate(_edges(cm, t.flex_id))}
    values = np.zeros(dst.stop - dst.start)
    for k, owner in enumerate(_edge_owner(r.mesh, _edges(fm, r.index.flex_id))):
        if owner is not None and owner in coarse:
            values[k] = coarse[owner]
    fd.plastic[dst] = values


def _carry_plastic_to_coarse(fm, fd, r: _Refined, cm, cd, t) -> None:
    src, dst = _plastic_slice(fm, r.index.flex_id), _plastic_slice(cm, t.flex_id)
    if src.stop == src.start or dst.stop == dst.start:
        return
    sums: dict[tuple[int, int], list[float]] = {}
    for k, owner in enumerate(_edge_owner(r.mesh, _edges(fm, r.index.flex_id))):
        if owner is not None:
            sums.setdefault(owner, []).append(float(fd.plastic[src][k]))
    values = cd.plastic[dst].copy()
    for k, e in enumerate(_edges(cm, t.flex_id)):
        if tuple(e) in sums:
            values[k] = float(np.mean(sums[tuple(e)]))
    cd.plastic[dst] = values
