"""The concave/convex criterion (paper §2.1) and the edge weights, Eqs. (1) and (2) (§2.2).

**The criterion** (after LCCP, Stein et al. 2014). For neighbours ``p_i, p_j`` with normals
``n_i, n_j`` pointing outward from the towel (toward the camera), let ``d = p_i - p_j`` and
``alpha_i``, ``alpha_j`` the angles of ``n_i``, ``n_j`` to ``d``. The connection is *convex*
when ``alpha_i < alpha_j``, i.e. ``(n_i - n_j) . (p_i - p_j) > 0``: on a ridge the normals
splay apart, each tilting away from the other point. It is *concave* when the product is
negative (the normals converge, as in a valley). The bias ``beta = |alpha_i - alpha_j|`` with
``beta_thresh = 15°``: the paper wants distinct convexity only, so a convex connection with
``beta < beta_thresh`` counts as flat, i.e. not convex ("which is the opposite of [24]").

**The weights.** Eq. (2) gives ``w = +n_i . n_j`` to concave-or-flat connections (product
``< 0`` or ``beta < beta_thresh``) and ``w = -n_i . n_j`` to the distinct convex ones;
Eq. (1) swaps the roles (``+`` for convex-or-flat, ``-`` for distinct concave).

**Why this reading yields convex wrinkles.** Felzenszwalb-Huttenlocher treats weights as
dissimilarities: edges are merged in ascending order and a component absorbs an edge only if
``w <= Int(C) + k/|C|``. Under Eq. (2) every distinct convex connection has ``w = -cos(angle)
<= -cos(15°) < 0``, below every flat or concave one (``w = +cos(angle) > 0``, about ``+1`` on a
flat patch). So the convex connections are merged first, into components whose internal
difference ``Int`` is negative; once such a component has more than about ``k/2`` points its
threshold ``Int + k/|C|`` is below ``+1`` and no flat edge can join it: the convex bands stand
apart from the flat surface around them (on a Gaussian fold, exactly the band ``|s| < sigma``
where it is convex; see ``tests/test_convexity.py``). Eq. (1) does the same for concave bands.
This is §2.2's statement that Eq. (2) segments convex wrinkles and Eq. (1) concave ones. (A
strongly bent band of the other kind has weights ``cos(angle)`` below the flat ones' and may
stand apart too; the candidate's ``N_convex / N_total`` then rules it out.) With normals into
the towel, or with weights read as similarities, the roles would swap.

All per-edge work is one compiled pass over the kNN lists; :func:`connection` is the literal
Python form (with the angles) that the tests compare the kernel against.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import segmentation

#: Eq. (2) segments convex wrinkles (the paper's choice); Eq. (1) concave ones
CONVEX_EQUATION = 2
CONCAVE_EQUATION = 1


def connection(p_i, p_j, n_i, n_j, beta_thresh: float) -> tuple[bool, bool, float]:
    """The criterion for one pair: ``(convex, concave, beta)``; ``beta`` in radians.

    ``convex`` and ``concave`` are the *distinct* cases (``beta >= beta_thresh``); a pair that
    is neither is flat. ``beta_thresh`` is in radians.
    """
    arrays = (np.asarray(v, dtype=float) for v in (p_i, p_j, n_i, n_j))
    return _connection(*arrays, beta_thresh)


def edge_weight(p_i, p_j, n_i, n_j, beta_thresh: float, equation: int = CONVEX_EQUATION) -> float:
    """The weight of one connection by Eq. (1) or Eq. (2); ``beta_thresh`` in radians."""
    convex, concave, _ = connection(p_i, p_j, n_i, n_j, beta_thresh)
    dot = float(np.dot(n_i, n_j))
    distinct = convex if equation == CONVEX_EQUATION else concave
    return -dot if distinct else dot


def _connection(p_i, p_j, n_i, n_j, beta_thresh):
    """The criterion literally, with the angles: the reference for the compiled kernel."""
    d = p_i - p_j
    length = float(np.linalg.norm(d))
    if length == 0.0:
        return False, False, 0.0
    ci, cj = float(n_i @ d) / length, float(n_j @ d) / length
    alpha_i = math.acos(min(max(ci, -1.0), 1.0))
    alpha_j = math.acos(min(max(cj, -1.0), 1.0))
    beta = abs(alpha_i - alpha_j)
    distinct = beta >= beta_thresh
    return distinct and ci > cj, distinct and ci < cj, beta


def neighborhood_convexity(
    points: np.ndarray, normals: np.ndarray, neighbors: np.ndarray, beta_thresh: float, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The criterion over every kNN pair, and the Algorithm-2 score of every point.

    Args:
        beta_thresh: radians.
        n: N of Algorithm 2, the first ``n`` neighbours enter the score.

    Returns:
        ``(convex, concave, scores)``: ``(M, K)`` distinct convex / concave flags of the pair
        ``(p, neighbors[p, t])`` (``False`` for padding) and ``(M,)`` scores
        ``sum(angle(n_p, n_q) for convex q among the first n) / n_found``.
    """
    return _neighborhood_kernel(points, normals, neighbors, beta_thresh, n)


def border_points(points: np.ndarray, neighbors: np.ndarray, n: int, ratio: float) -> np.ndarray:
    """Points on the border of the cloud (its outline, or a hole's): one-sided neighbourhoods.

    A point is on the border when the centroid of its first ``n`` neighbours is offset from it,
    in the horizontal plane, by more than ``ratio`` times their mean horizontal distance (about
    0 inside a uniform cloud, 0.64 for a half-disc), or when it has fewer than ``n``
    neighbours. The border is then grown by one neighbourhood: a point with a border point
    among its first ``n`` neighbours is on the border too (its neighbourhood reaches across).
    """
    return _grow(_border_kernel(points, neighbors, n, ratio), neighbors, n)


@nb.njit(cache=True)
def _grow(mask, neighbors, n):  # pragma: no cover - compiled
    out = mask.copy()
    for p in range(mask.shape[0]):
        if mask[p]:
            continue
        for t in range(min(n, neighbors.shape[1])):
            q = neighbors[p, t]
            if q >= 0 and mask[q]:
                out[p] = True
                break
    return out


@nb.njit(cache=True)
def _border_kernel(points, neighbors, n, ratio):  # pragma: no cover - compiled
    m = points.shape[0]
    border = np.zeros(m, dtype=np.bool_)
    for p in range(m):
        sx = sy = dist = 0.0
        found = 0
        for t in range(min(n, neighbors.shape[1])):
            q = neighbors[p, t]
            if q < 0:
                break
            dx = points[q, 0] - points[p, 0]
            dy = points[q, 1] - points[p, 1]
            sx += dx
            sy += dy
            dist += math.sqrt(dx * dx + dy * dy)
            found += 1
        if found < n:
            border[p] = True
        else:
            border[p] = math.sqrt(sx * sx + sy * sy) > ratio * dist
    return border


@nb.njit(cache=True)
def _neighborhood_kernel(points, normals, neighbors, beta_thresh, n):  # pragma: no cover
    """Per pair, with ``c_i = n_i . d / |d|`` and ``c_j = n_j . d / |d|`` (``d = p_i - p_j``):
    the angles are ``alpha = acos(c)``, so with ``big = max(c_i, c_j)`` (the smaller angle)
    and ``small = min(c_i, c_j)``, ``beta >= beta_thresh`` iff ``alpha_big + t <= pi`` (i.e.
    ``big >= -cos t``) and ``small <= cos(alpha_big + t) = big cos t - sqrt(1 - big^2) sin t``:
    no ``acos``; both sides times ``|d|`` and squared (:func:`_criterion`), no division or
    square root either. The side (convex when
    ``c_i > c_j``) is then a flag, not a branch: on a noisy
    surface it is a coin toss, and a mispredicted branch per pair cost 40 % of the kernel."""
    m, k = neighbors.shape
    convex = np.zeros((m, k), dtype=np.bool_)
    concave = np.zeros((m, k), dtype=np.bool_)
    scores = np.zeros(m)
    cos_t, sin_t = math.cos(beta_thresh), math.sin(beta_thresh)
    for p in range(m):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        total = 0.0
        found = 0
        for t in range(k):
            q = neighbors[p, t]
            if q < 0:
                break
            dx, dy, dz = px - points[q, 0], py - points[q, 1], pz - points[q, 2]
            apart, is_convex, is_concave = _criterion(
                dx, dy, dz, nx, ny, nz, normals, q, cos_t, sin_t
            )
            if not apart:
                continue
            convex[p, t] = is_convex
            concave[p, t] = is_concave
            if t < n:
                found += 1
                if is_convex:
                    dot = nx * normals[q, 0] + ny * normals[q, 1] + nz * normals[q, 2]
                    total += math.acos(min(max(dot, -1.0), 1.0))
        scores[p] = total / max(found, 1)
    return convex, concave, scores


@nb.njit(cache=True, inline="always")
def _criterion(dx, dy, dz, nx, ny, nz, normals, q, cos_t, sin_t):  # pragma: no cover
    """``(apart, convex, concave)`` of the pair ``(p, q)``, ``d = p - q``, ``n_p = (nx, ny,
    nz)`` (see :func:`_neighborhood_kernel` for the algebra); ``apart`` is False for two
    points at the same place (no criterion)."""
    d2 = dx * dx + dy * dy + dz * dz
    if d2 == 0.0:
        return False, False, False
    # the cosines times |d| (the tests hold for c |d|, scaled by |d| > 0): two divisions
    # fewer per pair, -15 % of the pair pass, where the divider and sqrt unit is the limit
    ci = nx * dx + ny * dy + nz * dz
    cj = normals[q, 0] * dx + normals[q, 1] * dy + normals[q, 2] * dz
    big, small = max(ci, cj), min(ci, cj)
    # and squared, without |d| or the root: big >= -cos t |d| is big >= 0 or big^2 <= cos^2 t
    # d2 (cos t >= 0; for t > 90 degrees big >= 0 and big^2 >= cos^2 t d2); small <= big cos t
    # - sin t sqrt(d2 - big^2) is gap = big cos t - small >= 0 and gap^2 >= sin^2 t (d2 -
    # big^2), sin t >= 0 (-0.45 ms of 7.3 for a pile, the same flags on it)
    gap = big * cos_t - small
    rest = max(0.0, d2 - big * big)
    bound = cos_t * cos_t * d2
    if cos_t >= 0.0:
        facing = (big >= 0.0) | (big * big <= bound)
    else:
        facing = (big >= 0.0) & (big * big >= bound)
    distinct = facing & (gap >= 0.0) & (gap * gap >= rest * (sin_t * sin_t))
    return True, distinct & (ci > cj), distinct & (ci < cj)


def pair_pass(
    points: np.ndarray,
    normals: np.ndarray,
    neighbors: np.ndarray,
    beta_thresh: float,
    n: int,
    graph_neighbors: int,
    equation: int,
    border_ratio: float,
):
    """:func:`neighborhood_convexity`, the unexpanded :func:`border_points` test and
    :func:`graph_packed` in one pass over the kNN pairs (each pair's points, normals and
    offsets are read once): the planner's hot path. Bit-identical to the three functions.

    Returns ``(convex, concave, scores, border, ends, packed)``; ``border`` is
    :func:`border_points` before its growth by one neighbourhood (:func:`grow_border`).
    """
    narrow = neighbors.shape[0] <= segmentation.NARROW_NODES
    return _pair_pass_kernel(
        points,
        normals,
        neighbors,
        beta_thresh,
        n,
        graph_neighbors,
        equation == CONVEX_EQUATION,
        border_ratio,
        narrow,
    )


def grow_border(border: np.ndarray, neighbors: np.ndarray, n: int) -> np.ndarray:
    """The growth step of :func:`border_points`."""
    return _grow(border, neighbors, n)


@nb.njit(cache=True)
def _pair_pass_kernel(
    points, normals, neighbors, beta_thresh, n, graph_neighbors, by_convex, ratio, narrow
):  # pragma: no cover - compiled
    m, k = neighbors.shape
    convex = np.zeros((m, k), dtype=np.bool_)
    concave = np.zeros((m, k), dtype=np.bool_)
    scores = np.zeros(m)
    border = np.zeros(m, dtype=np.bool_)
    cos_t, sin_t = math.cos(beta_thresh), math.sin(beta_thresh)
    kg = min(graph_neighbors, k)
    nb_ = min(n, k)
    # the graph buffers as in _graph_kernel: returned from a helper, the float32 scratch and
    # its uint32 view cost 2-10 % in the edge loop (measured), so they are set up here
    ends = np.empty(0 if narrow else m * kg, dtype=np.int64)
    packed = np.empty(m * kg, dtype=np.uint64)
    weight = np.empty(1, dtype=np.float32)
    bits = weight.view(np.uint32)
    farthest = _farthest(points, neighbors, kg)
    e = 0
    for p in range(m):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        total = 0.0
        found = 0
        sx = sy = spread = 0.0
        listed = 0
        for t in range(k):
            q = neighbors[p, t]
            if q < 0:
                break
            dx, dy, dz = px - points[q, 0], py - points[q, 1], pz - points[q, 2]
            if t < nb_:  # the border test's sums, as _border_kernel adds them (q - p)
                hx, hy = points[q, 0] - px, points[q, 1] - py
                sx += hx
                sy += hy
                spread += math.sqrt(hx * hx + hy * hy)
                listed += 1
            apart, is_convex, is_concave = _criterion(
                dx, dy, dz, nx, ny, nz, normals, q, cos_t, sin_t
            )
            dot = nx * normals[q, 0] + ny * normals[q, 1]
            dot += nz * normals[q, 2]
            if apart:
                convex[p, t] = is_convex
                concave[p, t] = is_concave
                if t < n:
                    found += 1
                    if is_convex:
                        total += math.acos(min(max(dot, -1.0), 1.0))
            if t < kg:  # as in _graph_kernel, written out: a shared helper measured 4-10 % slower
                d2 = dx * dx + dy * dy + dz * dz  # the search's own sum, to the bit
                repeat = (q < p) & _listed(neighbors, farthest, q, p, d2, kg)
                distinct = convex[p, t] if by_convex else concave[p, t]
                weight[0] = -dot if distinct else dot
                key = segmentation.sortable_key32(bits[0])
                if narrow:
                    packed[e] = segmentation.narrow_value(key, p, q)
                else:
                    ends[e] = p | (q << 32)
                    packed[e] = (np.uint64(key) << np.uint64(32)) | np.uint64(e)
                e += not repeat
        scores[p] = total / max(found, 1)
        border[p] = listed < n or math.sqrt(sx * sx + sy * sy) > ratio * spread
    return convex, concave, scores, border, ends[: 0 if narrow else e], packed[:e]


def graph_edges(
    points: np.ndarray,
    neighbors: np.ndarray,
    normals: np.ndarray,
    convex: np.ndarray,
    concave: np.ndarray,
    graph_neighbors: int,
    equation: int = CONVEX_EQUATION,
) -> tuple[np.ndarray, np.ndarray]:
    """The kNN graph (first ``graph_neighbors`` neighbours) and its weights by Eq. (1)/(2).

    The graph is undirected: a pair found from both ends appears once, in the order of the
    first end's list (point by point, nearest first). The squared distance of a pair,
    recomputed from ``points`` exactly as the kNN search computed it, makes "is p in q's
    list" an O(1) test except for exact ties.
    Returns ``(edges (E, 2) int64, weights (E,) float32)``.
    """
    ends, packed = graph_packed(
        points, neighbors, normals, convex, concave, graph_neighbors, equation
    )
    weights = segmentation.packed_weights(packed)
    if len(ends) == 0:  # the narrow form: the nodes are in the packed values
        low = (packed & np.uint64(0xFFFFFFFF)).astype(np.int64)
        return np.stack([low >> 16, low & 0xFFFF], axis=1), weights
    return np.stack([ends & 0xFFFFFFFF, ends >> 32], axis=1), weights


def graph_packed(
    points: np.ndarray,
    neighbors: np.ndarray,
    normals: np.ndarray,
    convex: np.ndarray,
    concave: np.ndarray,
    graph_neighbors: int,
    equation: int = CONVEX_EQUATION,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`graph_edges` as :func:`segmentation.segment_packed` takes it, in one pass:
    ``(ends, packed)`` in the narrow form (``ends`` empty) for clouds of at most
    ``segmentation.NARROW_NODES`` points, else in the wide form."""
    distinct = convex if equation == CONVEX_EQUATION else concave
    narrow = neighbors.shape[0] <= segmentation.NARROW_NODES
    points = np.ascontiguousarray(points, dtype=np.float64)
    return _graph_kernel(points, neighbors, normals, distinct, graph_neighbors, narrow)


@nb.njit(cache=True)
def _graph_kernel(
    points, neighbors, normals, distinct, graph_neighbors, narrow
):  # pragma: no cover
    m = neighbors.shape[0]
    kg = min(graph_neighbors, neighbors.shape[1])
    ends = np.empty(0 if narrow else m * kg, dtype=np.int64)
    packed = np.empty(m * kg, dtype=np.uint64)
    weight = np.empty(1, dtype=np.float32)
    bits = weight.view(np.uint32)
    farthest = _farthest(points, neighbors, kg)
    e = 0
    for p in range(m):
        for t in range(kg):
            q = neighbors[p, t]
            if q < 0:
                break
            # a pair listed from both ends was added from q's list: written, then overwritten
            # (no branch: q < p is a coin toss)
            repeat = (q < p) & _listed(neighbors, farthest, q, p, _dist2(points, p, q), kg)
            dot = normals[p, 0] * normals[q, 0] + normals[p, 1] * normals[q, 1]
            dot += normals[p, 2] * normals[q, 2]
            weight[0] = -dot if distinct[p, t] else dot
            key = segmentation.sortable_key32(bits[0])
            if narrow:
                packed[e] = segmentation.narrow_value(key, p, q)
            else:
                ends[e] = p | (q << 32)
                packed[e] = (np.uint64(key) << np.uint64(32)) | np.uint64(e)
            e += not repeat
    return ends[: 0 if narrow else e], packed[:e]


@nb.njit(cache=True, inline="always")
def _dist2(points, p, q):  # pragma: no cover - compiled
    """``|p_p - p_q|^2`` summed as the kNN search sums it (so equal to its distances)."""
    dx, dy, dz = (
        points[p, 0] - points[q, 0],
        points[p, 1] - points[q, 1],
        points[p, 2] - points[q, 2],
    )
    return dx * dx + dy * dy + dz * dz


@nb.njit(cache=True)
def _farthest(points, neighbors, kg):  # pragma: no cover - compiled
    """Squared distance of each point's last listed neighbour among the first ``kg``
    (``-1`` for a point with none)."""
    out = np.full(neighbors.shape[0], -1.0)
    for p in range(neighbors.shape[0]):
        for t in range(kg - 1, -1, -1):
            q = neighbors[p, t]
            if q >= 0:
                out[p] = _dist2(points, p, q)
                break
    return out


@nb.njit(cache=True)
def _listed(neighbors, farthest, p, q, d2, kg):  # pragma: no cover - compiled
    """Whether ``q`` (at squared distance ``d2``) is among the first ``kg`` neighbours of ``p``;
    ``farthest[p]`` is the squared distance of the last of them."""
    last = farthest[p]
    if d2 != last:
        return d2 < last
    for t in range(kg):  # a tie with the farthest listed: look
        if neighbors[p, t] == q:
            return True
    return False
