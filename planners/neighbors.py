"""Exact k nearest neighbours of a voxelised 2.5D cloud, compiled.

The points are bucketed in a 2D grid over the working frame's (x, y) with the voxel size as
cell, cells in raster order (the column grid's own order, so a row of cells is one contiguous
run of points). The result is the exact kNN in 3D within ``max_radius``, nearest first, ties
by the smaller index: a function of the point set alone, not of the search order (with
``groups``, the sets are; the order inside a group is the search's).

The search, per point:

1. **Window.** Every point of the ``(2 r0 + 1)^2`` cells around the point's cell (``r0 = 3``
   for 20 neighbours on a 3 mm grid) is a candidate: seven contiguous runs, no per-cell loop.
   Candidates farther than ``tau`` (the previous point's k-th distance times 1.3, a guess that
   only decides how many candidates are sorted) are set aside; if fewer than ``k`` remain,
   all window candidates are kept.
2. **Sort.** The kept candidates are bucket-sorted on their squared distance (64 buckets over
   ``[0, tau]``; a top-down view puts the squared distances of a disc's points about uniformly
   there) and the nearly sorted result is finished by insertion sort, which is exact, up to
   the end of the bucket holding the k-th (the rest is never read). With ``groups``
   (:func:`knn_index`) only the buckets holding the ranks of the groups are insertion-sorted:
   a candidate in a lower bucket is nearer than one in a higher, so each group's members are
   then exact, and its last column is its farthest member, in an unspecified order inside.
3. **Proof.** Any point outside the window is farther horizontally than the window's border
   from the query; if the k-th distance found is below it, the k found are the k nearest.
   Otherwise (a point near a hole or the outline, 4-8 % of a pile) the window grows by one
   cell: the points of the new ring of cells are inserted into the k found (the k nearest of
   the window and the ring are the k nearest of the larger window), which proves nearly all
   of them (906 of 910 on a synthetic 848x480 pile, 1671 of 1698 at 640x480). The rest are
   redone by the plain ring-by-ring search, which stops on the same bound ring by ring.

A top-down view of a pile puts about one point in a cell, so a query sorts some 25 of its 48
window candidates: ~0.4 µs per point on one core, 8.5-9.5 ms for a 22,000-point pile (the
ring search with an insertion into the top-k list, our first version, took ~0.7 µs).

The planner takes the indices alone (:func:`knn_index`, int32): every distance it needs it
recomputes from the points as the search computed it (:func:`pair_dist2`), which costs less
than writing and reading back a distance matrix as large as the index. It takes them in
groups (its 20 nearest for the graph and the score, its 31 nearest for the normals), as sets:
the insertion sort inside the groups was a quarter of the 31-neighbour search (14.6 against
12.1 ms for a 22,275-point pile, one core; BENCHMARKS.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb
import numpy as np

#: grids larger than this many cells are coarsened (a cloud spread over tens of metres)
MAX_GRID_CELLS = 1 << 24
#: the guess of the k-th squared distance is the previous point's times this
_TAU_GROWTH = 1.3
_BUCKETS = 64
#: slack on the window border for the rounding of cell indices, metres
_BORDER_SLACK = 1e-9


def knn(
    points: np.ndarray, k: int, cell: float, max_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest other points of every point, nearest first (ties: smaller index).

    Returns:
        ``(index, dist2)``, both ``(M, k)``: int32 neighbour indices (``-1`` where fewer than
        ``k`` points lie within ``max_radius``) and float64 squared distances (``inf`` there),
        equal to :func:`pair_dist2` of the indices.
    """
    return _knn(points, k, cell, max_radius, True, _ranks(None, k))


def knn_index(
    points: np.ndarray,
    k: int,
    cell: float,
    max_radius: float,
    groups: Sequence[int] | None = None,
    origin: np.ndarray | None = None,
) -> np.ndarray:
    """The indices of :func:`knn` alone (the planner's hot path: it needs no distance that
    it does not recompute exactly, and 3.5 MB fewer written for a pile).

    Args:
        groups: ``None`` for rows nearest first, as :func:`knn`. Else ranks ``r`` (``1..k``;
            ``k`` is always one) at which a row is partitioned rather than sorted: for every
            ``r``, the first ``r`` entries are the ``r`` nearest (the same set as
            :func:`knn`'s, ties by the smaller index) and entry ``r - 1`` is the ``r``-th
            nearest (with fewer than ``r`` found, the last found is the farthest); between
            two ranks the order is unspecified (deterministic).
        origin: ``(x, y)`` lower corner of the search's grid, at or below every point's
            (default: the points' lower bounds). The column grid's own
            (:attr:`preprocess.Frame.grid_origin`) puts every point in its cell in stored
            order, and the search then reads the points without an index (-1.1 ms of 12.6
            for a pile). The result does not depend on it (with ``groups``, only the order
            inside a group).
    """
    return _knn(points, k, cell, max_radius, False, _ranks(groups, k), origin)[0]


def pair_dist2(points: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Squared distances ``|p_q - p_p|^2`` of the pairs ``(p, index[p, t])`` (``inf`` for
    ``-1``), computed as the search computes them, so bit-identical to :func:`knn`'s."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    return _pair_dist2(points, np.ascontiguousarray(index))


def _ranks(groups: Sequence[int] | None, k: int) -> np.ndarray:
    """The kernel's ranks: empty for fully sorted rows, else the sorted distinct ranks."""
    if groups is None:
        return np.empty(0, dtype=np.int64)
    ranks = sorted({int(r) for r in groups} | {k})
    if ranks[0] < 1 or ranks[-1] > k:
        raise ValueError(f"knn groups must be ranks in 1..{k}, got {tuple(groups)}")
    return np.asarray(ranks, dtype=np.int64)


def _knn(points, k, cell, max_radius, with_dist2, ranks, origin=None):
    m = len(points)
    if m == 0 or k == 0:
        return np.full((m, k), -1, dtype=np.int32), np.full((m, k), np.inf)
    points = np.ascontiguousarray(points, dtype=np.float64)
    lo, hi = _xy_bounds(points)
    if origin is not None:
        origin = np.asarray(origin, dtype=np.float64)
        if origin.shape != (2,) or not np.all(origin <= lo):
            raise ValueError(f"knn origin must be an (x, y) at or below every point, {origin}")
        lo = origin
    extent = hi - lo
    cells = (extent[0] / cell + 1) * (extent[1] / cell + 1)
    if cells > MAX_GRID_CELLS:
        cell *= math.sqrt(cells / MAX_GRID_CELLS)
    grid = _grid(points, cell, lo)
    # a None is a type of its own to numba: the search is compiled apart for sorted rows
    # (``ranks`` None) and for points in cell order (``window`` None, no index read); as
    # run-time flags these cost 2 ms of 12 (measured)
    window = None if _in_cell_order(grid[1]) else grid[1]
    ranks = ranks if len(ranks) else None
    return _knn_kernel(points, k, cell, lo, max_radius, with_dist2, ranks, grid, window)


@nb.njit(cache=True)
def _pair_dist2(points, index):  # pragma: no cover - compiled
    out = np.empty(index.shape)
    for p in range(index.shape[0]):
        for t in range(index.shape[1]):
            q = index[p, t]
            if q < 0:
                out[p, t] = np.inf
                continue
            dx, dy, dz = (
                points[q, 0] - points[p, 0],
                points[q, 1] - points[p, 1],
                points[q, 2] - points[p, 2],
            )
            out[p, t] = dx * dx + dy * dy + dz * dz
    return out


@nb.njit(cache=True)
def _xy_bounds(points):  # pragma: no cover - compiled
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for p in range(points.shape[0]):
        for a in range(2):
            lo[a] = min(lo[a], points[p, a])
            hi[a] = max(hi[a], points[p, a])
    return lo, hi


@nb.njit(cache=True)
def _grid(points, cell, origin):  # pragma: no cover - compiled
    """Counting sort into a raster grid (cell ``cj * nx + ci``): CSR ``start``, ``members``."""
    m = points.shape[0]
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    nx = 1
    ny = 1
    for p in range(m):
        ci[p] = np.int64((points[p, 0] - origin[0]) / cell)
        cj[p] = np.int64((points[p, 1] - origin[1]) / cell)
        nx = max(nx, ci[p] + 1)
        ny = max(ny, cj[p] + 1)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for p in range(m):
        start[cj[p] * nx + ci[p] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(m, dtype=np.int64)
    for p in range(m):
        c = cj[p] * nx + ci[p]
        members[fill[c]] = p
        fill[c] += 1
    return start, members, ci, cj, nx, ny


@nb.njit(cache=True, inline="always")
def _before(d_a, q_a, d_b, q_b):  # pragma: no cover - compiled
    """The neighbour order: nearer first, then the smaller index."""
    return d_a < d_b or (d_a == d_b and q_a < q_b)


@nb.njit(cache=True)
def _insert(best_i, best_d, count, k, q, d):  # pragma: no cover - compiled
    """Insert neighbour ``q`` at squared distance ``d`` into the sorted top-k lists."""
    if count == k and not _before(d, q, best_d[k - 1], best_i[k - 1]):
        return count
    pos = count if count < k else k - 1
    while pos > 0 and _before(d, q, best_d[pos - 1], best_i[pos - 1]):
        best_d[pos] = best_d[pos - 1]
        best_i[pos] = best_i[pos - 1]
        pos -= 1
    best_d[pos] = d
    best_i[pos] = q
    return min(count + 1, k)


@nb.njit(cache=True)
def _border(px, py, i0, j0, r, cell, origin):  # pragma: no cover - compiled
    """Horizontal distance from ``(px, py)`` to the outside of the ``(2r+1)^2`` block."""
    bx = min(px - (origin[0] + (i0 - r) * cell), origin[0] + (i0 + r + 1) * cell - px)
    by = min(py - (origin[1] + (j0 - r) * cell), origin[1] + (j0 + r + 1) * cell - py)
    return max(min(bx, by) - _BORDER_SLACK, 0.0)


@nb.njit(cache=True)
def _max_ring(cell, max_radius):  # pragma: no cover - compiled
    return np.int64(math.ceil(max_radius / cell)) + 1


@nb.njit(cache=True)
def _in_cell_order(members):  # pragma: no cover - compiled
    for s in range(members.shape[0]):
        if members[s] != s:
            return False
    return True


@nb.njit(cache=True)
def _knn_kernel(
    points, k, cell, origin, max_radius, with_dist2, ranks, grid, window
):  # pragma: no cover - compiled
    m = points.shape[0]
    start, members, ci, cj, nx, ny = grid
    # every row is written in full below: pre-filling them is a pass over 3.5 MB (a pile)
    # that the rest of the planner pays for in evicted cache
    index = np.empty((m, k), dtype=np.int32)
    dist2 = np.empty((m if with_dist2 else 0, k))
    ring_i = np.empty(k, dtype=np.int64)
    ring_d = np.empty(k)
    max_r2 = max_radius * max_radius
    r0 = min(np.int64(math.ceil((math.sqrt(k + 1) + 1) / 2)), _max_ring(cell, max_radius))
    occupancy = 1
    for c in range(nx * ny):
        occupancy = max(occupancy, start[c + 1] - start[c])
    r1 = min(r0 + 1, _max_ring(cell, max_radius))  # the fallback window
    cap = max(occupancy * (2 * r1 + 1) ** 2, k)  # the k found are copied back into sort_*
    near_d, near_i = np.empty(cap), np.empty(cap, dtype=np.int64)
    sort_d, sort_i = np.empty(cap), np.empty(cap, dtype=np.int64)
    buckets = np.empty(cap, dtype=np.int64)
    counts = np.empty(_BUCKETS + 1, dtype=np.int64)
    tau = max_r2
    for p in range(m):
        t2 = min(tau, max_r2)
        n = _window(points, p, r0, t2, start, window, ci, cj, nx, ny, near_d, near_i)
        if n < k and t2 < max_r2:  # the guess was too small: every window candidate
            t2 = max_r2
            n = _window(points, p, r0, t2, start, window, ci, cj, nx, ny, near_d, near_i)
        _bucket_sort(near_d, near_i, n, t2, sort_d, sort_i, buckets, counts, k, ranks)
        found = min(n, k)
        border = _border(points[p, 0], points[p, 1], ci[p], cj[p], r0, cell, origin)
        if not ((found == k and sort_d[k - 1] < border * border) or border >= max_radius):
            # near a hole or the outline: the k nearest of the window, merged with the ring
            # of cells one farther out (the k nearest of the larger window); the merge
            # wants them sorted
            if ranks is not None:
                _insertion_sort(sort_d, sort_i, 0, found)
            for t in range(found):
                ring_i[t] = sort_i[t]
                ring_d[t] = sort_d[t]
            if r1 > r0:
                found = _add_ring(
                    points, p, r1, k, max_r2, start, members, ci, cj, nx, ny, ring_i, ring_d, found
                )
                border = _border(points[p, 0], points[p, 1], ci[p], cj[p], r1, cell, origin)
            if not ((found == k and ring_d[k - 1] < border * border) or border >= max_radius):
                # the windows may miss a neighbour: search ring by ring
                found = _ring_query(
                    points,
                    p,
                    k,
                    cell,
                    origin,
                    max_radius,
                    start,
                    members,
                    ci,
                    cj,
                    nx,
                    ny,
                    ring_i,
                    ring_d,
                )
            for t in range(found):
                sort_i[t] = ring_i[t]
                sort_d[t] = ring_d[t]
        for t in range(found):  # element by element: a slice copy costs a view per point
            index[p, t] = sort_i[t]
        for t in range(found, k):  # fewer than k within max_radius
            index[p, t] = -1
        if with_dist2:
            for t in range(k):
                dist2[p, t] = sort_d[t] if t < found else np.inf
        tau = sort_d[k - 1] * _TAU_GROWTH if found == k else max_r2
    return index, dist2


@nb.njit(cache=True, inline="always")
def _window(points, p, r0, t2, start, members, ci, cj, nx, ny, out_d, out_i):  # pragma: no cover
    """:func:`_gather`, or :func:`_gather_direct` where ``members`` is None (compiled apart)."""
    if members is None:
        return _gather_direct(points, p, r0, t2, start, ci, cj, nx, ny, out_d, out_i)
    return _gather(points, p, r0, t2, start, members, ci, cj, nx, ny, out_d, out_i)


@nb.njit(cache=True)
def _gather(points, p, r0, t2, start, members, ci, cj, nx, ny, out_d, out_i):  # pragma: no cover
    """The other points of the window around ``p`` within ``sqrt(t2)``, into ``out``; a row
    of the window is one contiguous run of points, written without a branch."""
    px, py, pz = points[p, 0], points[p, 1], points[p, 2]
    i_lo, i_hi = max(ci[p] - r0, 0), min(ci[p] + r0, nx - 1)
    n = 0
    for j in range(max(cj[p] - r0, 0), min(cj[p] + r0, ny - 1) + 1):
        for s in range(start[j * nx + i_lo], start[j * nx + i_hi + 1]):
            q = members[s]
            dx, dy, dz = points[q, 0] - px, points[q, 1] - py, points[q, 2] - pz
            d = dx * dx + dy * dy + dz * dz
            out_d[n], out_i[n] = d, q
            n += (d <= t2) & (q != p)
    return n


@nb.njit(cache=True)
def _gather_direct(points, p, r0, t2, start, ci, cj, nx, ny, out_d, out_i):  # pragma: no cover
    """:func:`_gather` for points in cell order (``members[s] = s``): no index to read. (A
    branch on that inside one loop was as slow as reading the index.)"""
    px, py, pz = points[p, 0], points[p, 1], points[p, 2]
    i_lo, i_hi = max(ci[p] - r0, 0), min(ci[p] + r0, nx - 1)
    n = 0
    for j in range(max(cj[p] - r0, 0), min(cj[p] + r0, ny - 1) + 1):
        for q in range(start[j * nx + i_lo], start[j * nx + i_hi + 1]):
            dx, dy, dz = points[q, 0] - px, points[q, 1] - py, points[q, 2] - pz
            d = dx * dx + dy * dy + dz * dz
            out_d[n], out_i[n] = d, q
            n += (d <= t2) & (q != p)
    return n


@nb.njit(cache=True)
def _add_ring(
    points, p, r, k, max_r2, start, members, ci, cj, nx, ny, best_i, best_d, count
):  # pragma: no cover - compiled
    """Insert the points of the cells at Chebyshev distance ``r`` from ``p``'s cell (within
    ``max_r2``) into the sorted top-k lists holding ``count`` entries; returns the count."""
    px, py, pz = points[p, 0], points[p, 1], points[p, 2]
    i0, j0 = ci[p], cj[p]
    i_lo, i_hi = max(i0 - r, 0), min(i0 + r, nx - 1)
    for j in range(max(j0 - r, 0), min(j0 + r, ny - 1) + 1):
        row = j * nx
        whole = j == j0 - r or j == j0 + r
        for side in range(1 if whole else 2):
            if whole:
                a, b = i_lo, i_hi
            else:
                a = b = i0 - r if side == 0 else i0 + r
                if a < 0 or a >= nx:
                    continue
            for s in range(start[row + a], start[row + b + 1]):
                q = members[s]
                dx, dy, dz = points[q, 0] - px, points[q, 1] - py, points[q, 2] - pz
                d = dx * dx + dy * dy + dz * dz
                if d <= max_r2:
                    count = _insert(best_i, best_d, count, k, q, d)
    return count


@nb.njit(cache=True, inline="always")
def _bucket(d, scale):  # pragma: no cover - compiled
    return min(np.int64(d * scale), _BUCKETS - 1)


@nb.njit(cache=True)
def _bucket_sort(d, q, n, top, out_d, out_q, buckets, counts, k, ranks):  # pragma: no cover
    """Sort ``(d, q)[:n]`` (``d`` in ``[0, top]``) into ``out`` by buckets, then finish by
    insertion: the first ``k`` entirely (``ranks`` None), or only the bucket holding each rank
    of ``ranks`` (see :func:`knn_index`)."""
    counts[:] = 0
    scale = _BUCKETS / top if top > 0 else 0.0
    for a in range(n):
        b = _bucket(d[a], scale)
        buckets[a] = b
        counts[b + 1] += 1
    for b in range(_BUCKETS):
        counts[b + 1] += counts[b]
    for a in range(n):
        pos = counts[buckets[a]]
        counts[buckets[a]] = pos + 1
        out_d[pos], out_q[pos] = d[a], q[a]
    if ranks is None:
        # what follows the bucket of the k-th is farther than the first k, and never read
        end = min(n, k)
        if end > 0:
            last = _bucket(out_d[end - 1], scale)
            while end < n and _bucket(out_d[end], scale) == last:
                end += 1
        _insertion_sort(out_d, out_q, 0, end)
        return
    for r in ranks:
        at = min(r, n) - 1  # fewer than r: the group is all of them, its last the farthest
        if at < 0:
            break
        _sort_bucket_at(out_d, out_q, n, at, scale)
        if r >= n:
            break


@nb.njit(cache=True)
def _sort_bucket_at(out_d, out_q, n, at, scale):  # pragma: no cover - compiled
    """Insertion-sort the run of ``out[:n]`` in the bucket of position ``at``."""
    b = _bucket(out_d[at], scale)
    lo = at
    while lo > 0 and _bucket(out_d[lo - 1], scale) == b:
        lo -= 1
    hi = at + 1
    while hi < n and _bucket(out_d[hi], scale) == b:
        hi += 1
    _insertion_sort(out_d, out_q, lo, hi)


@nb.njit(cache=True)
def _insertion_sort(out_d, out_q, lo, hi):  # pragma: no cover - compiled
    """Sort ``out[lo:hi]`` in the neighbour order (:func:`_before`)."""
    for a in range(lo + 1, hi):
        da, qa = out_d[a], out_q[a]
        b = a
        while b > lo and _before(da, qa, out_d[b - 1], out_q[b - 1]):
            out_d[b], out_q[b] = out_d[b - 1], out_q[b - 1]
            b -= 1
        out_d[b], out_q[b] = da, qa


@nb.njit(cache=True)
def _ring_query(
    points, p, k, cell, origin, max_radius, start, members, ci, cj, nx, ny, best_i, best_d
):  # pragma: no cover - compiled
    """The k nearest of ``p`` by rings of cells around its own, into ``best_i``/``best_d``."""
    px, py, pz = points[p, 0], points[p, 1], points[p, 2]
    i0, j0 = ci[p], cj[p]
    max_r2 = max_radius * max_radius
    count = 0
    for r in range(_max_ring(cell, max_radius) + 1):
        for i in range(max(i0 - r, 0), min(i0 + r, nx - 1) + 1):
            on_edge = i == i0 - r or i == i0 + r
            j = j0 - r
            while j <= j0 + r:
                if 0 <= j < ny:
                    c = j * nx + i
                    for s in range(start[c], start[c + 1]):
                        q = members[s]
                        dx, dy, dz = points[q, 0] - px, points[q, 1] - py, points[q, 2] - pz
                        d = dx * dx + dy * dy + dz * dz
                        if q != p and d <= max_r2:
                            count = _insert(best_i, best_d, count, k, q, d)
                j += 1 if on_edge or r == 0 else 2 * r
        border = _border(px, py, i0, j0, r, cell, origin)
        if border >= max_radius or (count == k and best_d[k - 1] < border * border):
            break
    return count


def knn_of(
    points: np.ndarray, queries: np.ndarray, k: int, cell: float, max_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`knn` for the points ``queries`` (indices into ``points``) only: the same rows."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    queries = np.ascontiguousarray(queries, dtype=np.int64)
    if len(points) == 0 or k == 0:
        return np.full((len(queries), k), -1, dtype=np.int32), np.full((len(queries), k), np.inf)
    lo, hi = _xy_bounds(points)
    extent = hi - lo
    cells = (extent[0] / cell + 1) * (extent[1] / cell + 1)
    if cells > MAX_GRID_CELLS:
        cell *= math.sqrt(cells / MAX_GRID_CELLS)
    return _query_kernel(points, queries, k, cell, lo, max_radius)


@nb.njit(cache=True)
def _query_kernel(points, queries, k, cell, origin, max_radius):  # pragma: no cover - compiled
    start, members, ci, cj, nx, ny = _grid(points, cell, origin)
    index = np.full((queries.shape[0], k), -1, dtype=np.int32)
    dist2 = np.full((queries.shape[0], k), np.inf)
    for u in range(queries.shape[0]):
        _ring_query(
            points,
            queries[u],
            k,
            cell,
            origin,
            max_radius,
            start,
            members,
            ci,
            cj,
            nx,
            ny,
            index[u],
            dist2[u],
        )
    return index, dist2
