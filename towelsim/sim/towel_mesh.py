"""A towel's mesh as data, and its local refinement by longest-edge bisection (NumPy only).

A :class:`TowelMesh` is the flat (rest) triangulation of one towel: vertex coordinates in
the towel's own plane, triangles, and for every vertex where it came from: one of the
coarse mesh's vertices (kept, so its state maps one to one) or the midpoint of an edge of
the mesh it was refined from. :func:`refine` splits the triangles a caller marks by
*longest-edge propagation path* bisection (Rivara, "New longest-edge algorithms for the
refinement and/or improvement of unstructured triangulations", IJNME 40, 1997): a triangle
is split at the midpoint of its longest edge, after the neighbour across that edge has
been split until the edge is its longest too, so the mesh stays conforming (no hanging
vertex), the triangles keep their winding, and the smallest angle is at least half the
coarse mesh's. On a grid of right isosceles triangles (MuJoCo's ``grid`` flexcomp) every
bisection yields right isosceles triangles again, and refinement grades itself: triangles
next to a refined patch are split at most one level less, which makes the transition ring.

Every new vertex lies on an edge of the mesh it was made from, so a field given on the
coarse vertices (position, velocity) is carried to it by linear interpolation along that
edge, i.e. by barycentric interpolation on the coarse triangle, in rest coordinates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from towelsim.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class TowelMesh:
    """The rest triangulation of one towel.

    Attributes:
        flat: (n, 2) rest coordinates of the vertices (m).
        triangles: (t, 3) vertex indices, counter-clockwise as the coarse mesh's.
        coarse: (n,) the coarse vertex each vertex is, -1 for a vertex made by refinement.
        parents: (n, 2) the two vertices whose edge midpoint a new vertex is (-1 for coarse
            vertices); parents come before their children.
        tri_parent: (t,) the coarse triangle each triangle lies in.
    """

    flat: np.ndarray
    triangles: np.ndarray
    coarse: np.ndarray
    parents: np.ndarray
    tri_parent: np.ndarray

    @classmethod
    def from_triangles(cls, flat: np.ndarray, triangles: np.ndarray) -> TowelMesh:
        """A coarse mesh: every vertex is its own coarse vertex."""
        flat = np.asarray(flat, dtype=float)
        triangles = np.asarray(triangles, dtype=int)
        if flat.ndim != 2 or flat.shape[1] != 2 or triangles.ndim != 2 or triangles.shape[1] != 3:
            raise ConfigError("a towel mesh needs (n, 2) coordinates and (t, 3) triangles")
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(flat)):
            raise ConfigError("triangle indices out of range")
        n = len(flat)
        return cls(
            flat=flat,
            triangles=triangles,
            coarse=np.arange(n),
            parents=np.full((n, 2), -1),
            tri_parent=np.arange(len(triangles)),
        )

    @property
    def is_coarse(self) -> np.ndarray:
        return self.coarse >= 0

    def edges(self) -> np.ndarray:
        """(e, 2) unique undirected edges, sorted pairs."""
        e = np.concatenate(
            [self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]]
        )
        return np.unique(np.sort(e, axis=1), axis=0)

    def areas(self) -> np.ndarray:
        """(t,) rest areas of the triangles (positive: counter-clockwise)."""
        a, b, c = (self.flat[self.triangles[:, k]] for k in range(3))
        return 0.5 * (
            (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        )

    def longest_edges(self) -> np.ndarray:
        """(t,) the length of each triangle's longest edge."""
        p = self.flat[self.triangles]
        lengths = np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)
        return lengths.max(axis=1)

    def positions_at(self, x: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The cloth at rest points: vertex positions ``x`` (n, 3) interpolated
        barycentrically at flat ``points`` (m, 2), each in the triangle that holds it best
        (the least negative barycentric coordinate, so a point just outside still maps)."""
        tri_xy = self.flat[self.triangles]  # (t, 3, 2)
        a, b, c = tri_xy[:, 0], tri_xy[:, 1], tri_xy[:, 2]
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        px = np.asarray(points, dtype=float)[:, None, :] - a[None]
        l1 = (px[..., 0] * (c[:, 1] - a[:, 1]) - px[..., 1] * (c[:, 0] - a[:, 0])) / det
        l2 = ((b[:, 0] - a[:, 0]) * px[..., 1] - (b[:, 1] - a[:, 1]) * px[..., 0]) / det
        l0 = 1.0 - l1 - l2
        t = np.argmax(np.minimum(np.minimum(l0, l1), l2), axis=1)
        k = np.arange(len(px))
        w = np.stack([l0[k, t], l1[k, t], l2[k, t]], axis=1)
        return np.einsum("nk,nkd->nd", w, np.asarray(x)[self.triangles[t]])

    def interpolate(self, coarse_values: np.ndarray) -> np.ndarray:
        """A field on the coarse vertices (nc, ...) carried to every vertex: kept vertices
        take their own value, new ones the mean of their parents' (in creation order)."""
        coarse_values = np.asarray(coarse_values, dtype=float)
        out = np.empty((len(self.flat), *coarse_values.shape[1:]))
        kept = self.is_coarse
        out[kept] = coarse_values[self.coarse[kept]]
        for v in np.flatnonzero(~kept):  # parents precede children
            a, b = self.parents[v]
            out[v] = 0.5 * (out[a] + out[b])
        return out

    def min_angle(self) -> float:
        """The smallest interior angle of any triangle (radians)."""
        p = self.flat[self.triangles]
        angles = []
        for k in range(3):
            u = p[:, (k + 1) % 3] - p[:, k]
            w = p[:, (k + 2) % 3] - p[:, k]
            cos = np.einsum("ij,ij->i", u, w) / (
                np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1)
            )
            angles.append(np.arccos(np.clip(cos, -1.0, 1.0)))
        return float(np.min(angles))


def refine(
    mesh: TowelMesh,
    wants: Callable[[np.ndarray, np.ndarray], np.ndarray],
    spacing: float,
    max_triangles: int = 200_000,
) -> TowelMesh:
    """Bisect the triangles ``wants`` marks until their longest edge is at most ``spacing``
    times √2 (the legs of right isosceles triangles then at most ``spacing``).

    Args:
        mesh: the mesh to refine (a coarse one, or one refined before).
        wants: ``wants(flat_centroids, vertex_field_index)`` -> (t,) bool: which triangles
            (given by their rest centroids, and their vertex indices) should be finer. It is
            asked again after every pass, with the new triangles.
        spacing: the target leg length (m).
        max_triangles: a guard against a runaway refinement.
    """
    if spacing <= 0:
        raise ConfigError(f"refinement spacing must be positive, got {spacing}")
    flat = [tuple(p) for p in mesh.flat]
    coarse = list(mesh.coarse)
    parents = [tuple(p) for p in mesh.parents]
    tris = [list(t) for t in mesh.triangles]
    tri_parent = list(mesh.tri_parent)
    alive = [True] * len(tris)
    edge_tris: dict[tuple[int, int], set[int]] = {}
    for i, t in enumerate(tris):
        for e in _tri_edges(t):
            edge_tris.setdefault(e, set()).add(i)
    midpoints: dict[tuple[int, int], int] = {}
    limit = spacing * np.sqrt(2.0) * (1.0 + 1e-9)

    lengths: dict[tuple[int, int], float] = {}

    def length(e):
        key = (e[0], e[1]) if e[0] < e[1] else (e[1], e[0])
        value = lengths.get(key)
        if value is None:
            (ax, ay), (bx, by) = flat[key[0]], flat[key[1]]
            value = lengths[key] = round(float(np.hypot(ax - bx, ay - by)), 12)
        return value

    def longest(i):
        t = tris[i]
        # ties (a square's two diagonals cannot occur in one triangle; equal legs can)
        # broken by the edge's vertex ids, so both neighbours choose the same edge
        best, best_key = None, None
        for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            key = (length(e), (min(e), max(e)))
            if best_key is None or key > best_key:
                best, best_key = e, key
        return best

    def midpoint(a, b):
        key = (min(a, b), max(a, b))
        if key not in midpoints:
            (ax, ay), (bx, by) = flat[a], flat[b]
            flat.append((0.5 * (ax + bx), 0.5 * (ay + by)))
            coarse.append(-1)
            parents.append(key)
            midpoints[key] = len(flat) - 1
        return midpoints[key]

    def split(i, a, b):
        """Split live triangle i at the midpoint of its edge (a, b)."""
        t = tris[i]
        k = [x for x in t if x not in (a, b)][0]
        m = midpoint(a, b)
        # keep the winding: rotate t so that it reads (a, b, k) or (b, a, k)
        r = t.index(a)
        if t[(r + 1) % 3] == b:
            new = [[a, m, k], [m, b, k]]
        else:
            new = [[b, m, k], [m, a, k]]
        alive[i] = False
        for e in _tri_edges(t):
            edge_tris[e].discard(i)
        for n in new:
            tris.append(n)
            tri_parent.append(tri_parent[i])
            alive.append(True)
            for e in _tri_edges(n):
                edge_tris.setdefault(e, set()).add(len(tris) - 1)

    def bisect(i):
        """Rivara's LEPP: split triangle i along its longest edge, conformingly."""
        while alive[i]:
            e = tuple(sorted(longest(i)))
            others = [j for j in edge_tris.get(e, ()) if j != i and alive[j]]
            if not others:  # a boundary edge
                split(i, *e)
                return
            j = others[0]
            if tuple(sorted(longest(j))) == e:
                split(i, *e)
                split(j, *e)
                return
            bisect(j)  # make e the neighbour's longest edge first

    while True:
        live = [i for i in range(len(tris)) if alive[i]]
        if len(live) > max_triangles:
            raise ConfigError(f"refinement past {max_triangles} triangles; a coarser spacing?")
        tri = np.array([tris[i] for i in live])
        pts = np.array(flat)
        marked = np.asarray(wants(pts[tri].mean(axis=1), tri), dtype=bool)
        big = np.array([length(longest(i)) > limit for i in live])
        todo = [live[k] for k in np.flatnonzero(marked & big)]
        if not todo:
            break
        for i in todo:
            if alive[i]:
                bisect(i)
    live = [i for i in range(len(tris)) if alive[i]]
    return TowelMesh(
        flat=np.array(flat),
        triangles=np.array([tris[i] for i in live], dtype=int),
        coarse=np.array(coarse, dtype=int),
        parents=np.array(parents, dtype=int),
        tri_parent=np.array([tri_parent[i] for i in live], dtype=int),
    )


def _tri_edges(t) -> list[tuple[int, int]]:
    return [tuple(sorted((t[0], t[1]))), tuple(sorted((t[1], t[2]))), tuple(sorted((t[2], t[0])))]


def coarse_support(mesh: TowelMesh, v: int) -> list[int]:
    """The coarse vertices vertex ``v`` was interpolated from (itself if it is one)."""
    if mesh.coarse[v] >= 0:
        return [int(mesh.coarse[v])]
    out: list[int] = []
    for p in mesh.parents[v]:
        out += [c for c in coarse_support(mesh, int(p)) if c not in out]
    return out


def lumped_masses(coarse: TowelMesh, fine: TowelMesh, coarse_masses: np.ndarray) -> np.ndarray:
    """Vertex masses of ``fine`` (refined from ``coarse``) that keep the coarse ones where
    nothing was refined and conserve the towel's mass.

    Each coarse vertex's mass is spread over its coarse triangles by area; a coarse
    triangle's mass goes to the triangles refined from it by area, and each of those gives a
    third to each of its vertices. A coarse triangle left whole gives every vertex back the
    share it took from it, so away from the refinement every vertex keeps its coarse mass.
    """
    m = np.asarray(coarse_masses, dtype=float)
    area = coarse.areas()
    incident = np.zeros(len(coarse.flat))
    np.add.at(incident, coarse.triangles.ravel(), np.repeat(area, 3))
    share = m[coarse.triangles] * (area[:, None] / incident[coarse.triangles])  # (t, 3)
    tri_mass = share.sum(axis=1)
    pieces = np.bincount(fine.tri_parent, minlength=len(coarse.triangles))
    fine_area = fine.areas()
    where = np.full(len(coarse.flat), -1)
    where[fine.coarse[fine.is_coarse]] = np.flatnonzero(fine.is_coarse)
    out = np.zeros(len(fine.flat))
    for f, (tri, t) in enumerate(zip(fine.triangles, fine.tri_parent, strict=True)):
        if pieces[t] == 1:  # the coarse triangle itself: its vertices' own shares
            np.add.at(out, where[coarse.triangles[t]], share[t])
        else:
            out[tri] += tri_mass[t] * fine_area[f] / area[t] / 3.0
    return out
