"""The bending correction per mesh spacing: the cloth's bending stiffness made the same on
every mesh, as the cited cantilever test measures it.

MuJoCo's 2D flex bends through a per-triangle Crouzeix-Raviart (CR₁) stiffness, which
converges at first order in the spacing: the simulated ASTM D1388 cantilever
(:func:`towelsim.sim.material_tests.cantilever_test`) reads a towel's bending length ``c``
at 0.64 of the cited value when the 2c overhang is one cell long, 0.76 at two cells and
0.91 at six. The cloth's stiffness, and with it how it folds and wrinkles, then changes
with the mesh for a reason that has nothing to do with resolving the wrinkles.

With the correction on (``SceneConfig.bending_correction``), each triangle's bending
stiffness is multiplied by ``g(N)³``, where ``N = 2c / h`` is the number of cells of the
triangle's size ``h = sqrt(2 A_rest)`` (the leg of a grid's right triangle) that span the
cantilever's overhang, and ``g(N) = c_in / c`` is the bending length the simulation must be
given for its cantilever to read the cited ``c`` (:data:`CANTILEVER_CALIBRATION`, measured
by ``python -m towelsim.experiments.studies.bending_correction`` on the D1388 strip, 25 mm
wide, for both towel kinds). The two kinds, of other ``c``, thickness and weight, give the
same ``g`` at the same ``N`` within 0.2 %, so ``g`` is a function of ``N`` alone. The
flexural rigidity goes as ``c³``. Between the measured ``N``, ``g`` is interpolated
linearly in ``1 / N`` (``square_towel``'s ``N`` = 5 and 7, which the table does not hold,
are predicted within 0.05 %); beyond the finest it goes to 1 at first order (``g - 1``
proportional to ``1 / N``, which the table follows: ``square_towel``'s 10 cells and
``towel``'s 12, at 5 mm, within 0.5 %); below one cell a span (``h > 2 c``) it is held at
its one-cell value.

Only stiffness changes: the rest angles, the masses, the membrane, the damping's time
constant and the bending yield's curvature are those of the plain cloth, and the
correction is 1 in the limit of a fine mesh, where both clothes are the same. It reads the
cited bending length (``TowelKind.bending_length``) and a calibration of the simulator, and
no success rate. NumPy only, except :func:`correct_model`, which edits a compiled model.
"""

from __future__ import annotations

import numpy as np

from towelsim.sim.towels import TowelKind

#: ``(N, g)``: cells of the overhang (``N = 2 c / h``, square cells) and the bending length
#: the simulation needs over the cited one for the cantilever to read the cited value within
#: 0.5 %, measured under MuJoCo 4.2.0 (``experiments/results/bending_correction/``: the
#: ``towel`` kind's rows, ``N = round(2 c / spacing)``; ``square_towel``'s agree within 0.2 %)
CANTILEVER_CALIBRATION: tuple[tuple[int, float], ...] = (
    (1, 1.5833),
    (2, 1.3199),
    (3, 1.2151),
    (4, 1.1571),
    (6, 1.0997),
    (8, 1.0692),
)


def _table() -> tuple[np.ndarray, np.ndarray]:
    n = np.array([row[0] for row in CANTILEVER_CALIBRATION], dtype=float)
    g = np.array([row[1] for row in CANTILEVER_CALIBRATION], dtype=float)
    return n, g


def bending_length_factor(cells) -> np.ndarray:
    """``g(N)``: the bending length to give a cloth whose cells span the cantilever's
    overhang ``N`` times, over the cited one (N > 0; an array or a number)."""
    n = np.asarray(cells, dtype=float)
    if np.any(~np.isfinite(n)) or np.any(n <= 0):
        raise ValueError(f"cells per overhang must be positive and finite, got {cells}")
    tn, tg = _table()
    u, tu = 1.0 / n, 1.0 / tn  # tu falls: np.interp needs it rising
    g = np.interp(u, tu[::-1], tg[::-1])  # held at the ends
    return np.where(n > tn[-1], 1.0 + (tg[-1] - 1.0) * tn[-1] * u, g)


def element_spacing(rest: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Each triangle's size ``sqrt(2 A)`` in rest coordinates (the leg of a right
    isosceles triangle of that area: a grid's spacing)."""
    v = np.asarray(rest, dtype=float)[np.asarray(triangles)]
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    if np.any(area <= 0):
        raise ValueError("a degenerate (zero-area) triangle has no spacing")
    return np.sqrt(2.0 * area)


def rigidity_factors(kind: TowelKind, rest: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The multiplier of each triangle's bending stiffness, ``g(2 c / h)³``."""
    h = element_spacing(rest, triangles)
    return bending_length_factor(2.0 * kind.bending_length / h) ** 3


def uniform_rigidity_factor(kind: TowelKind, spacing: float) -> float:
    """The multiplier on a uniform grid of ``spacing`` (m)."""
    if spacing <= 0:
        raise ValueError(f"spacing must be positive, got {spacing}")
    return float(bending_length_factor(2.0 * kind.bending_length / spacing) ** 3)


def correct_model(model, flexes, kind: TowelKind) -> dict[int, np.ndarray]:
    """Scale the bending stiffness of ``flexes`` (ids of 2D, non-interpolated flexes of a
    compiled ``mujoco.MjModel``) in place, each triangle by its :func:`rigidity_factors`;
    their rest shape is read from the vertex bodies' positions (the flat, parked cloth).
    Returns the factors per flex. Call it once per compiled model: the factors multiply."""
    out = {}
    for f in flexes:
        f = int(f)
        if model.flex_dim[f] != 2 or model.flex_interp[f] != 0:
            raise ValueError(f"flex {f} is not a 2D non-interpolated flex")
        vadr, vnum = model.flex_vertadr[f], model.flex_vertnum[f]
        rest = model.body_pos[model.flex_vertbodyid[vadr : vadr + vnum]]
        eadr, enum = model.flex_elemdataadr[f], model.flex_elemnum[f]
        tri = model.flex_elem[eadr : eadr + 3 * enum].reshape(-1, 3)
        factors = rigidity_factors(kind, rest, tri)
        # flex_bending (MuJoCo 4.2): one rest angle per edge, then the upper triangle of
        # each triangle's 3 x 3 CR1 stiffness (6 numbers)
        start = int(model.flex_bendingadr[f] + model.flex_edgenum[f])
        block = model.flex_bending[start : start + 6 * enum].reshape(enum, 6)  # a view
        block *= factors[:, None]
        out[f] = factors
    return out
