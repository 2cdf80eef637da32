"""The friction-limited pinch: how cloth caught between the pads is held (the default grasp
model, ``grasp_model="pinch"``).

MuJoCo's soft contacts scale their force with the mass of what they touch, so a 0.2 g towel
vertex cannot carry a 20 N grip: the pads pass through the cloth to their stop and the towel
slides out in the lift (``experiments/studies/grasp_lab.md``). The pinch models the hold directly,
in three steps, and lets Coulomb's law decide when it gives way:

* **Capture** (:func:`capture`). Once the fingers have closed, every flex triangle of the
  pile that crosses the box between the two pads' inner faces (within the pads' width and
  length, above their tips) is *pinched*. The cloth surface is tested, not its vertices: at
  a 3–5 cm mesh a closed pair of pads usually holds no vertex at all. Cloth under the tips is
  not between the pads. The box is widened across the closing axis by the cloth's collision
  radius, so cloth touching an inner face counts. This test is plain geometry (NumPy only,
  :mod:`towelsim.robot.capture`), so the planners' ground-truth labels can share it.
* **Hold** (:class:`Pinch`). Each pinched towel's crossing triangles' vertices are bound to
  the nearer pad's finger by MuJoCo ``connect`` equalities, anchored where the vertices are
  at that moment (nothing moves on binding). The equalities are made once, with the model
  (:func:`add_binding_pool`: one per vertex and finger, inactive), and switched with
  ``eq_active`` at run time, so nothing recompiles and saved piles load as they are.
* **Slip** (:meth:`Pinch.update`, every step). A pinched towel's capacity is
  ``F_n · Σ μ`` over its faces in the stack: ``mu_pad`` where a face touches a pad,
  ``mu_cloth`` where it touches another pinched towel, with ``F_n`` the grip force the
  gripper actuator exerts at that moment (``actuator_force``, not an assumed value). Its
  load is the tangential part (across the closing axis) of the summed constraint force of
  its bindings (``efc_force`` of the equality rows). While the load exceeds the capacity,
  the most loaded binding lets go, one per step, so a towel peels out; a towel with no
  binding left has slipped. Each release is recorded (time, towel, load, capacity).
  Opening the gripper releases everything (:meth:`Pinch.release_all`).

The friction coefficients come from published fabric data, never from success rates (see
:class:`PinchConfig`); no parameter of this model is tuned to the paper's results.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from towelsim.errors import ConfigError
from towelsim.robot.capture import PinchBox, capture, layer_position, stack_friction

#: Name of the binding of towel vertex body ``vertex`` to finger ``side`` (0: left, 1: right).
BINDING_NAME = "pinch/{side}/{vertex}"
#: The gripper counts as opening once its set point exceeds the opening by this much (m).
OPEN_THRESHOLD = 0.001


@dataclasses.dataclass(frozen=True)
class PinchConfig:
    """Parameters of the pinch model.

    Attributes:
        mu_pad: friction coefficient of terry on the gripper pads. 1.0: the pads' own
            friction in ``assets/ur5e`` (an elastomer pad), kept the same for both grasp
            models. Elastomer gripper coatings sliding on textiles give coefficients near
            and above 1 that depend on the rubber's hardness and roughness (Shahd, Hassouna,
            Abou-Hashema and Ali, "Investigation of friction coefficient of the surface of
            robotic gripper", J. Egypt. Soc. Tribology); rubber on dry surfaces is
            commonly near 1.
        mu_cloth: friction coefficient of terry on terry; ``None`` takes the towel kind's
            (0.6, Krasteva and Kandzhikova, see :mod:`towelsim.sim.towels`).
        solref, solimp: softness of the binding equalities. The reference time constant
            is twice the 5 ms step, as for the pads' contacts.
        capture_margin: widening of the capture box across the closing axis (m); ``None``
            takes the cloth's collision radius (cloth touching an inner face is pinched).
    """

    mu_pad: float = 1.0
    mu_cloth: float | None = None
    solref: tuple[float, float] = (0.01, 1.0)
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    capture_margin: float | None = None

    def validate(self) -> None:
        if self.mu_pad < 0 or (self.mu_cloth is not None and self.mu_cloth < 0):
            raise ConfigError(f"friction coefficients must be >= 0, got {self}")
        if self.capture_margin is not None and self.capture_margin < 0:
            raise ConfigError(f"capture_margin must be >= 0, got {self.capture_margin}")


# -- the model's binding pool ------------------------------------------------------------------
def add_binding_pool(
    spec: mujoco.MjSpec, fingers: tuple[str, str], vertex_bodies: list[str]
) -> None:
    """Add one inactive ``connect`` equality per (finger, towel vertex body) to a scene spec.

    Disabled equalities cost nothing in a step; :class:`Pinch` sets their anchors and
    softness and switches them on at run time."""
    for side, finger in enumerate(fingers):
        for body in vertex_bodies:
            spec.add_equality(
                name=BINDING_NAME.format(side=side, vertex=body),
                type=mujoco.mjtEq.mjEQ_CONNECT,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=finger,
                name2=body,
                active=False,
            )


@dataclasses.dataclass
class Release:
    """One binding let go: when, which towel, its load and capacity then (N)."""

    time: float
    towel: int
    load: float
    capacity: float
    bindings_left: int

    def to_dict(self) -> dict:
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in vars(self).items()}


class Pinch:
    """The pinch of one scene's gripper: capture, bindings, slip.

    Args:
        scene: a :class:`~towelsim.sim.scene.TowelScene` built with ``robot=True``.
        cfg: the model's parameters.
    """

    def __init__(self, scene, cfg: PinchConfig | None = None):
        self.scene = scene
        self.cfg = cfg or PinchConfig()
        self.cfg.validate()
        m = scene.model
        self.robot = scene.robot
        self.mu_cloth = scene.kind.friction if self.cfg.mu_cloth is None else self.cfg.mu_cloth
        margin = self.cfg.capture_margin
        self.margin = scene.kind.radius if margin is None else margin
        del m
        self.refresh()
        #: bound towel -> (eq ids, capacity's Σμ)
        self.bound: dict[int, tuple[list[int], float]] = {}
        self.releases: list[Release] = []
        self.captured: list[int] = []

    def refresh(self) -> None:
        """Look the binding pool up in the scene's model as it is now (again after the scene
        moved to another model, e.g. a fine patch's: :mod:`towelsim.sim.multires`)."""
        scene = self.scene
        m = scene.model
        # eq ids: [side, body] for the vertices of every towel
        bodies = np.concatenate([t.body for t in scene.towels]) if scene.towels else np.zeros(0)
        self._eq = np.full((2, m.nbody), -1, dtype=int)
        # the pool's equalities by what they connect (finger, vertex body), not by name: a
        # name lookup per vertex and side costs ~3,000 lookups a switch on 20 towels
        connect = np.flatnonzero(
            (m.eq_type == mujoco.mjtEq.mjEQ_CONNECT) & (m.eq_objtype == mujoco.mjtObj.mjOBJ_BODY)
        )
        for side in (0, 1):
            mine = connect[m.eq_obj1id[connect] == int(self.robot.fingers[side])]
            self._eq[side, m.eq_obj2id[mine]] = mine
        if len(bodies) and (self._eq[:, bodies.astype(int)] < 0).any():
            raise ConfigError("the scene has no pinch bindings: build it with robot=True")

    def bound_vertices(self, towel: int) -> list[tuple[int, int]]:
        """(finger side, towel vertex) of each of ``towel``'s bindings."""
        t = self.scene.towels[towel]
        local = {int(b): k for k, b in enumerate(t.body)}
        out = []
        for eq in self.bound.get(towel, ([], 0.0))[0]:
            side, body = np.argwhere(self._eq == eq)[0]
            out.append((int(side), local[int(body)]))
        return out

    def bind_vertices(self, towel: int, pairs: list[tuple[int, int]], mu: float) -> None:
        """Bind (finger side, vertex) pairs of ``towel`` where they are now, with the
        capacity's Σμ ``mu`` (moving a hold from one mesh of the towel to another)."""
        t = self.scene.towels[towel]
        eqs = [self._activate(side, int(t.body[k])) for side, k in pairs]
        if eqs:
            self.bound[towel] = (eqs, mu)
        mujoco.mj_forward(self.scene.model, self.scene.data)

    def _activate(self, side: int, body: int) -> int:
        """Switch on the binding of vertex ``body`` to finger ``side``, anchored where the
        vertex is now; its eq id."""
        m, d = self.scene.model, self.scene.data
        finger = int(self.robot.fingers[side])
        eq = int(self._eq[side, body])
        rot = d.xmat[finger].reshape(3, 3)
        m.eq_data[eq, 0:3] = rot.T @ (d.xpos[body] - d.xpos[finger])
        m.eq_data[eq, 3:6] = 0.0
        m.eq_solref[eq] = self.cfg.solref
        m.eq_solimp[eq, :3] = self.cfg.solimp
        d.eq_active[eq] = 1
        return eq

    # -- geometry of the gripper ---------------------------------------------------------
    def tcp_frame(self) -> tuple[np.ndarray, np.ndarray]:
        return self.robot.tcp_pose(self.scene.data)

    def box(self) -> PinchBox:
        """The space between the pads now, from the pad geoms (TCP frame)."""
        m, d = self.scene.model, self.scene.data
        p, r = self.tcp_frame()
        xs = []
        for g in self.robot.pads:
            centre = r.T @ (d.geom_xpos[g] - p)
            half_x = float(m.geom_size[g, 0])
            xs.append((centre[0], half_x))
        (c0, h0), (c1, h1) = sorted(xs)
        lo, hi = c0 + h0, c1 - h1
        if lo > hi:  # pressed past their stop (a soft joint limit) the pads overlap a little
            lo = hi = 0.5 * (lo + hi)
        g = int(self.robot.pads[0])
        return PinchBox(lo, hi, float(m.geom_size[g, 1]), 2.0 * float(m.geom_size[g, 2]))

    def _triangles(self, towel: int) -> tuple[np.ndarray, np.ndarray]:
        """(ntri, 3) vertex indices local to the towel and (ntri, 3, 3) world positions."""
        tri = self.scene.triangles(towel)
        return tri, self.scene.vertices(towel)[tri]

    # -- the pads' own friction ----------------------------------------------------------
    def engage_pads(self) -> None:
        """Before a grasp: the pads' contacts carry friction ``mu_pad``, as the pads' surface
        does while they descend and close (it can gather cloth between them)."""
        self.robot.set_pad_friction(self.scene.model, self.cfg.mu_pad)

    def _pads_frictionless(self) -> None:
        """Once cloth is bound the bindings are the pads' friction: their contacts push
        cloth but carry no friction of their own, which would count it twice."""
        self.robot.set_pad_friction(self.scene.model, 0.0)

    # -- capture and bind ------------------------------------------------------------------
    def capture(self) -> list[int]:
        """Bind every towel with cloth between the pads; returns the captured towels. A new
        capture starts a new record of releases."""
        self.release_all()
        self.releases, self.captured = [], []
        self._pads_frictionless()
        p, r = self.tcp_frame()
        box = self.box().widened(self.margin)
        reach = np.linalg.norm(box.half) + np.linalg.norm(box.center) + 0.1
        layers, owners, picked = [], [], {}
        for i in self.scene.in_pile:
            if i in self.scene.frozen:
                continue
            tri, world = self._triangles(i)
            near = np.linalg.norm(world.mean(axis=1) - p, axis=1) < reach
            if not near.any():
                continue
            local = (world[near] - p) @ r
            hit = capture(local, box)
            if hit.any():
                picked[i] = np.unique(tri[near][hit])
                layers.append(layer_position(local[hit], box))
                owners.append(np.full(hit.sum(), i))
        if not picked:
            return []
        mu = stack_friction(
            np.concatenate(layers), np.concatenate(owners), self.cfg.mu_pad, self.mu_cloth
        )
        for i, verts in picked.items():
            self._bind(i, verts, mu[i], p, r, box)
        self.captured = sorted(picked)
        mujoco.mj_forward(self.scene.model, self.scene.data)
        return self.captured

    def _bind(self, towel: int, verts: np.ndarray, mu: float, p, r, box: PinchBox) -> None:
        d = self.scene.data
        t = self.scene.towels[towel]
        mid = 0.5 * (box.x_lo + box.x_hi)
        left_is_low = self._side_of_low_pad()
        eqs = []
        for k in verts:
            body = int(t.body[k])
            x = float((d.xpos[body] - p) @ r[:, 0])
            side = left_is_low if x < mid else 1 - left_is_low
            eqs.append(self._activate(side, body))
        self.bound[towel] = (eqs, mu)

    def _side_of_low_pad(self) -> int:
        """Which finger (0: left, 1: right) is on the TCP's -x side."""
        p, r = self.tcp_frame()
        d = self.scene.data
        xs = [float((d.geom_xpos[g] - p) @ r[:, 0]) for g in self.robot.pads]
        return 0 if xs[0] < xs[1] else 1

    # -- slip ------------------------------------------------------------------------------
    def grip_force(self) -> float:
        """The force the gripper actuator exerts now (N), pressing the pads together."""
        return abs(float(self.scene.data.actuator_force[self.robot.gripper_actuator]))

    def loads(self) -> dict[int, tuple[float, np.ndarray, list[int]]]:
        """Per bound towel: its tangential load (N), each binding's tangential force and
        the bindings' eq ids (from ``efc_force`` of the equality rows)."""
        d = self.scene.data
        _, r = self.tcp_frame()
        x = r[:, 0]
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        ids = d.efc_id[rows]
        out = {}
        for towel, (eqs, _) in self.bound.items():
            forces = np.zeros((len(eqs), 3))
            for k, eq in enumerate(eqs):
                sel = rows[ids == eq]
                if len(sel) == 3:
                    forces[k] = d.efc_force[sel]
            tangential = forces - np.outer(forces @ x, x)
            out[towel] = (float(np.linalg.norm(tangential.sum(axis=0))), tangential, eqs)
        return out

    def capacity(self, towel: int) -> float:
        return self.grip_force() * self.bound[towel][1]

    def opening_commanded(self) -> bool:
        """Is the gripper told to open (its set point wider than the pads are now, by more
        than a millimetre)?"""
        d = self.scene.data
        target = float(d.ctrl[self.robot.gripper_actuator])
        return target > self.robot.opening(d) + OPEN_THRESHOLD

    def update(self) -> None:
        """After a step: let everything go if the gripper is opening, else let the most
        loaded binding of every overloaded towel go."""
        if not self.bound:
            return
        d = self.scene.data
        if self.opening_commanded():
            self.release_all()
            return
        for towel, (load, tangential, eqs) in self.loads().items():
            cap = self.capacity(towel)
            if load <= cap:
                continue
            k = int(np.argmax(np.linalg.norm(tangential, axis=1)))
            d.eq_active[eqs[k]] = 0
            del eqs[k]
            self.releases.append(Release(float(d.time), towel, load, cap, len(eqs)))
            if not eqs:
                del self.bound[towel]

    @property
    def held(self) -> list[int]:
        """Towels still bound to the pads."""
        return sorted(self.bound)

    def release_all(self) -> None:
        """Let everything go (the gripper opens)."""
        d = self.scene.data
        for eqs, _ in self.bound.values():
            d.eq_active[eqs] = 0
        self.bound = {}
