"""Felzenszwalb-Huttenlocher graph segmentation on an arbitrary weighted graph.

The algorithm of *Efficient Graph-Based Image Segmentation* (Felzenszwalb and Huttenlocher,
IJCV 2004), as in the authors' ``segment-graph.h``, on any graph rather than an image grid:

1. Sort the edges by weight, ascending (a stable sort: edges of equal weight keep their input
   order, so the result is a function of the input alone).
2. Start with every node its own component, ``Int(C) = 0`` and ``|C| = 1``.
3. For each edge ``(a, b, w)`` in that order, with ``C1 = find(a)`` and ``C2 = find(b)``
   distinct, merge them when ``w <= min(Int(C1) + k/|C1|, Int(C2) + k/|C2|)``. The merged
   component's ``Int`` is ``w`` (the largest edge of its minimum spanning tree, since edges
   come in ascending order).
4. The ``min_size`` pass: in the same order, merge the two ends of every edge whose components
   differ and either has fewer than ``min_size`` nodes.

The kernels are compiled with numba (``cache=True``); there is no per-edge Python loop.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from towelsim.errors import ConfigError, PlannerInputError

__all__ = ["felzenszwalb", "stable_argsort"]

_DIGIT_BITS = 11  # 2048 buckets: the counts stay in L1
_DIGITS = 1 << _DIGIT_BITS

#: graphs with at most this many nodes use the narrow packed form (see segment_packed)
NARROW_NODES = 1 << 16
#: the ``ends`` of a narrow packed graph: none
NO_ENDS = np.empty(0, dtype=np.int64)


def felzenszwalb(
    num_nodes: int, edges: np.ndarray, weights: np.ndarray, k: float, min_size: int = 0
) -> np.ndarray:
    """Segment a weighted graph; returns ``(num_nodes,)`` int64 labels ``0 .. M-1``.

    Labels are numbered in order of each component's first node. Weights are dissimilarities
    (lower merges first) and may be negative.

    Args:
        num_nodes: number of nodes; nodes are ``0 .. num_nodes - 1``.
        edges: ``(E, 2)`` integer node pairs (self-loops are allowed and ignored).
        weights: ``(E,)`` finite float weights.
        k: the scale constant of the threshold function ``T(C) = k / |C|`` (paper §2.3).
        min_size: components smaller than this are merged into a neighbour afterwards.

    Raises:
        PlannerInputError: malformed edges or weights.
        ConfigError: ``k`` negative or not finite, ``min_size`` negative.
    """
    edges, weights = _validate_graph(num_nodes, edges, weights)
    _validate_parameters(k, min_size)
    return segment_trusted(int(num_nodes), edges, weights, float(k), int(min_size))


def segment_trusted(
    num_nodes: int, edges: np.ndarray, weights: np.ndarray, k: float, min_size: int
) -> np.ndarray:
    """:func:`felzenszwalb` without the input checks, for callers that built a valid graph
    (contiguous int64 edges in range, finite float32/float64 weights)."""
    if weights.dtype == np.float32 and len(weights) < 1 << 32:
        if num_nodes <= NARROW_NODES:
            return segment_packed(num_nodes, NO_ENDS, narrow_keys(weights, edges), k, min_size)
        ends = edges[:, 0] | (edges[:, 1] << 32)
        return segment_packed(num_nodes, ends, packed_keys(weights), k, min_size)
    order = stable_argsort(weights)
    return _segment(num_nodes, edges, weights, order, k, min_size)


def segment_packed(
    num_nodes: int, ends: np.ndarray, packed: np.ndarray, k: float, min_size: int
) -> np.ndarray:
    """FH on a graph given as sortable keys of float32 weights, ``packed`` (overwritten).

    The weight of an edge is the float32 whose sortable key is the high 32 bits of its packed
    value. Sorting the packed values by those bits (a stable LSD radix sort) is then the
    stable sort of the weights, and the merge loop reads the weight back from the key
    (exactly: the key is a bijection, but for ``-0.0``, which becomes ``+0.0``, the same
    number). The low 32 bits say which nodes the edge joins, in one of two forms:

    * *narrow* (``ends`` empty, :data:`NO_ENDS`; graphs of at most :data:`NARROW_NODES`
      nodes, :func:`narrow_keys`): the nodes themselves, ``a << 16 | b``. The sorted values
      carry everything the merge loop needs, in the order it needs it.
    * *wide* (:func:`packed_keys`): the edge's index ``e``, and ``ends[e] = a | b << 32``
      (int64) holds its nodes: one more load per edge, from anywhere in ``ends``; about
      twice as slow in the merge loop.
    """
    return _segment_sorted(num_nodes, ends, _radix_sorted_high32(packed), k, min_size)


def packed_keys(weights: np.ndarray) -> np.ndarray:
    """``key(w_e) << 32 | e`` for float32 weights (the wide form of :func:`segment_packed`)."""
    return _packed_keys(np.ascontiguousarray(weights, dtype=np.float32).view(np.uint32))


def narrow_keys(weights: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``key(w_e) << 32 | a << 16 | b`` (the narrow form of :func:`segment_packed`) for
    float32 weights and ``(E, 2)`` edges between nodes below :data:`NARROW_NODES`."""
    bits = np.ascontiguousarray(weights, dtype=np.float32).view(np.uint32)
    return _narrow_keys(bits, np.ascontiguousarray(edges, dtype=np.int64))


@nb.njit(cache=True)
def _narrow_keys(bits, edges):  # pragma: no cover - compiled
    out = np.empty(bits.shape[0], dtype=np.uint64)
    for e in range(bits.shape[0]):
        out[e] = narrow_value(sortable_key32(bits[e]), edges[e, 0], edges[e, 1])
    return out


@nb.njit(cache=True, inline="always")
def narrow_value(key, a, b):  # pragma: no cover - compiled
    """The packed value of an edge ``(a, b)`` with weight key ``key``, narrow form."""
    return (np.uint64(key) << np.uint64(32)) | (np.uint64(a) << np.uint64(16)) | np.uint64(b)


@nb.njit(cache=True, inline="always")
def _pair(value, ends):  # pragma: no cover - compiled
    """The two nodes of a packed edge value, in either form."""
    if ends.shape[0] == 0:
        a = (value >> np.uint64(16)) & np.uint64(0xFFFF)
        return np.int32(a), np.int32(value & np.uint64(0xFFFF))
    pair = ends[value & np.uint64(0xFFFFFFFF)]
    return np.int32(pair & 0xFFFFFFFF), np.int32(pair >> 32)


def packed_weights(packed: np.ndarray) -> np.ndarray:
    """The float32 weights back from :func:`packed_keys` values (in their order)."""
    return _packed_weights(packed).view(np.float32)


@nb.njit(cache=True)
def _packed_weights(packed):  # pragma: no cover - compiled
    out = np.empty(packed.shape[0], dtype=np.uint32)
    for i in range(packed.shape[0]):
        out[i] = _key_to_float32(np.uint32(packed[i] >> np.uint64(32)))
    return out


@nb.njit(cache=True, inline="always")
def sortable_key32(b):  # pragma: no cover - compiled
    """The unsigned key of float32 bits ``b``, in the order of the floats (``-0.0`` is ``0``)."""
    if b == np.uint32(0x80000000):
        b = np.uint32(0)
    if b >> np.uint32(31):
        return np.uint32(~b & np.uint32(0xFFFFFFFF))
    return np.uint32(b | np.uint32(0x80000000))


@nb.njit(cache=True, inline="always")
def _key_to_float32(key):  # pragma: no cover - compiled
    """Inverse of :func:`sortable_key32`, as float32 bits."""
    if key >> np.uint32(31):
        return np.uint32(key & np.uint32(0x7FFFFFFF))
    return np.uint32(~key & np.uint32(0xFFFFFFFF))


@nb.njit(cache=True)
def _packed_keys(bits):  # pragma: no cover - compiled
    out = np.empty(bits.shape[0], dtype=np.uint64)
    for e in range(bits.shape[0]):
        out[e] = (np.uint64(sortable_key32(bits[e])) << np.uint64(32)) | np.uint64(e)
    return out


@nb.njit(cache=True)
def _radix_sorted_high32(values):  # pragma: no cover - compiled
    """uint64 ``values`` sorted by their high 32 bits, stably (LSD, 3 passes of 11 bits; all
    histograms in one read; a pass where every value has the same digit is skipped). The
    result is ``values`` itself or its scratch array, whichever the last pass wrote (not
    copying it back saves a pass over 1.9 MB for a pile); ``values`` is overwritten."""
    n = values.shape[0]
    if n < 2:
        return values
    counts = np.zeros((3, _DIGITS + 1), dtype=np.int64)
    mask = np.uint64(_DIGITS - 1)
    for i in range(n):
        v = values[i] >> np.uint64(32)
        for p in range(3):
            counts[p, ((v >> np.uint64(p * _DIGIT_BITS)) & mask) + 1] += 1
    scratch = np.empty(n, dtype=np.uint64)
    src, dst = values, scratch
    for p in range(3):
        shift = np.uint64(32 + p * _DIGIT_BITS)
        digit0 = (src[0] >> shift) & mask
        if counts[p, digit0 + 1] == n:
            continue
        offsets = counts[p]
        for d in range(_DIGITS):
            offsets[d + 1] += offsets[d]
        for i in range(n):
            v = src[i]
            d = (v >> shift) & mask
            dst[offsets[d]] = v
            offsets[d] += 1
        src, dst = dst, src
    return src


@nb.njit(cache=True)
def _segment_sorted(num_nodes, ends, packed, k, min_size):  # pragma: no cover - compiled
    """The two FH passes over edges in ``packed`` order; int32 union-find, path halving.

    The ``min_size`` pass reads only the edges the first pass refused between two components
    (kept in order over the merged ones, in ``packed`` itself): an edge merged, or found
    inside one component, stays inside one, since components only grow. The same joins in
    the same order, over 13,052 instead of 233,366 edges for a pile (-1.4 ms of 4.0)."""
    parent = np.arange(num_nodes, dtype=np.int32)
    rank = np.zeros(num_nodes, dtype=np.int8)
    size = np.ones(num_nodes, dtype=np.int32)
    threshold = np.full(num_nodes, k)
    weight = np.empty(1, dtype=np.uint32)
    as_float = weight.view(np.float32)
    refused = 0
    for i in range(packed.shape[0]):
        v = packed[i]
        a, b = _pair(v, ends)
        ra = _find(parent, a)
        rb = _find(parent, b)
        if ra == rb:
            continue
        weight[0] = _key_to_float32(np.uint32(v >> np.uint64(32)))
        w = np.float64(as_float[0])
        if w <= threshold[ra] and w <= threshold[rb]:
            root = _join(parent, rank, size, ra, rb)
            threshold[root] = w + k / size[root]
        else:
            packed[refused] = v  # refused <= i: only values already read are overwritten
            refused += 1
    for i in range(refused):
        a, b = _pair(packed[i], ends)
        ra = _find(parent, a)
        rb = _find(parent, b)
        if ra != rb and (size[ra] < min_size or size[rb] < min_size):
            _join(parent, rank, size, ra, rb)
    return _relabel(parent)


def stable_argsort(values: np.ndarray) -> np.ndarray:
    """``np.argsort(values, kind="stable")`` for float32/float64, by an LSD radix sort.

    ``-0.0`` and ``+0.0`` are equal, as in a comparison sort. NaN is not allowed.
    """
    values = np.ascontiguousarray(values)
    if values.dtype == np.float32:
        packed = _radix_sorted_high32(packed_keys(values))
        return (packed & np.uint64(0xFFFFFFFF)).astype(np.int64)
    bits = np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)
    return _radix_argsort(_sortable_keys64(bits), 6)


@nb.njit(cache=True)
def _sortable_keys64(bits):  # pragma: no cover - compiled
    keys = np.empty(bits.shape[0], dtype=np.uint64)
    sign = np.uint64(1) << np.uint64(63)
    for i in range(bits.shape[0]):
        b = bits[i]
        if b == sign:
            b = np.uint64(0)
        keys[i] = ~b if b & sign else b | sign
    return keys


@nb.njit(cache=True)
def _radix_argsort(keys, passes):  # pragma: no cover - compiled
    n = keys.shape[0]
    order = np.arange(n)
    if n == 0:
        return order
    scratch = np.empty(n, dtype=np.int64)
    counts = np.empty(_DIGITS + 1, dtype=np.int64)
    mask = np.uint64(_DIGITS - 1)
    for p in range(passes):
        shift = np.uint64(p * _DIGIT_BITS)
        counts[:] = 0
        for i in range(n):
            counts[((keys[i] >> shift) & mask) + 1] += 1
        if counts[((keys[0] >> shift) & mask) + 1] == n:
            continue  # every key has the same digit: the pass is the identity
        for d in range(_DIGITS):
            counts[d + 1] += counts[d]
        for i in range(n):
            idx = order[i]
            digit = (keys[idx] >> shift) & mask
            scratch[counts[digit]] = idx
            counts[digit] += 1
        order, scratch = scratch, order
    return order


@nb.njit(cache=True, inline="always")
def _find(parent, x):  # pragma: no cover - compiled
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@nb.njit(cache=True, inline="always")
def _join(parent, rank, size, a, b):  # pragma: no cover - compiled
    if rank[a] > rank[b]:
        parent[b] = a
        size[a] += size[b]
        return a
    parent[a] = b
    size[b] += size[a]
    if rank[a] == rank[b]:
        rank[b] += 1
    return b


@nb.njit(cache=True)
def _segment(num_nodes, edges, weights, order, k, min_size):  # pragma: no cover - compiled
    parent = np.arange(num_nodes)
    rank = np.zeros(num_nodes, dtype=np.int32)
    size = np.ones(num_nodes, dtype=np.int64)
    threshold = np.full(num_nodes, k)
    for e in order:
        a = _find(parent, edges[e, 0])
        b = _find(parent, edges[e, 1])
        w = weights[e]
        if a != b and w <= threshold[a] and w <= threshold[b]:
            root = _join(parent, rank, size, a, b)
            threshold[root] = w + k / size[root]
    for e in order:
        a = _find(parent, edges[e, 0])
        b = _find(parent, edges[e, 1])
        if a != b and (size[a] < min_size or size[b] < min_size):
            _join(parent, rank, size, a, b)
    return _relabel(parent)


@nb.njit(cache=True)
def _relabel(parent):  # pragma: no cover - compiled
    n = parent.shape[0]
    label_of_root = np.full(n, -1, dtype=np.int64)
    labels = np.empty(n, dtype=np.int64)
    next_label = 0
    for i in range(n):
        root = _find(parent, i)
        if label_of_root[root] < 0:
            label_of_root[root] = next_label
            next_label += 1
        labels[i] = label_of_root[root]
    return labels


def _validate_graph(num_nodes, edges, weights) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(num_nodes, (int, np.integer)) or num_nodes < 0:
        raise PlannerInputError(f"num_nodes must be a non-negative int, got {num_nodes!r}")
    edges = np.asarray(edges)
    weights = np.asarray(weights)
    if edges.size == 0:
        edges = edges.reshape(0, 2)
    if edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu":
        raise PlannerInputError(
            f"edges must be an (E, 2) int array, got {edges.shape} {edges.dtype}"
        )
    if weights.shape != (edges.shape[0],) or weights.dtype.kind not in "fiu":
        raise PlannerInputError(
            f"weights must be a float array of shape ({edges.shape[0]},), got {weights.shape}"
        )
    if edges.size and (edges.min() < 0 or edges.max() >= num_nodes):
        raise PlannerInputError(f"edges must index nodes 0..{num_nodes - 1}")
    if not np.isfinite(weights).all():
        raise PlannerInputError("weights must be finite")
    if weights.dtype.kind in "iu":
        weights = weights.astype(np.float64)
    return np.ascontiguousarray(edges, dtype=np.int64), np.ascontiguousarray(weights)


def _validate_parameters(k: float, min_size: int) -> None:
    if not (isinstance(k, (int, float, np.number)) and math.isfinite(k) and k >= 0):
        raise ConfigError(f"k must be a finite number >= 0, got {k!r}")
    if not isinstance(min_size, (int, np.integer)) or min_size < 0:
        raise ConfigError(f"min_size must be an int >= 0, got {min_size!r}")
