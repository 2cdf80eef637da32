"""Seeded pre-deformation of a flat towel before it is dropped.

A towel thrown into a basket is folded and wavy. We start every towel in a shape that is
an *isometry* of its flat rest state — folded and wrinkled without stretching — so the
elastic energy at release is bending only and the drop cannot blow up. Two operations:

1. **Folds**: 0–2 folds of 180° about random lines in the towel plane. Each fold reflects
   the vertices on one side of the line onto the other side, one layer gap higher.
2. **Waves** (towels drawn with no fold): an in-plane compression along a random direction
   taken up by a sinusoid out of the plane, with the material coordinate mapped through
   the sinusoid's arc length so that lengths along the compression direction are
   preserved. (A wave is not isometric across a rolled crease, so folded towels get none.)

The drop then adds the irregular wrinkles of Figures 9–10 by contact with the pile.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class CrumpleConfig:
    """Ranges of the random pre-deformation (uniform within each range).

    Attributes:
        max_folds: up to this many 180° folds (0 .. max_folds, uniform).
        fold_offset: fold line offset from the centre, as a fraction of the half-extent.
        wave_compression: ratio of compressed to material length along the wave direction.
        wave_length: wavelength of the out-of-plane wave in metres.
        layer_gap: vertical distance between fold layers, as a multiple of the thickness.
        fold_radius: radius of the rolled crease of the top layer, in mesh edge lengths;
            a crease tighter than the mesh would stretch the edges that cross it.
        max_strain: a shape whose mesh edges are strained more than this (where a wave
            crosses a crease) is rejected and drawn again, at most ``tries`` times; the
            last resort is a wave without folds, which is always within bounds.
    """

    max_folds: int = 2
    fold_offset: tuple[float, float] = (-0.2, 0.2)
    wave_compression: tuple[float, float] = (0.75, 0.95)
    wave_length: tuple[float, float] = (0.12, 0.25)
    layer_gap: float = 1.6
    fold_radius: float = 1.0
    max_strain: float = 0.08
    tries: int = 20


def fold(
    points: np.ndarray,
    rng: np.random.Generator | None,
    cfg: CrumpleConfig,
    gap: float,
    edge: float,
    angle: float | None = None,
    offset: float | None = None,
) -> np.ndarray:
    """Fold a layered sheet by 180° about a random line; returns new (N, 3) points.

    The crease is rolled, not sharp: each layer wraps around a half-cylinder about the fold
    line (radius ``fold_radius`` for the top layer, plus the depth below the top for the
    layers under it), so every layer keeps its lengths and the flap lands flat on top.
    ``angle`` (of the line's normal) and ``offset`` (of the line from the origin, m) are drawn
    from ``rng`` unless given.
    """
    xy = points[:, :2]
    angle = rng.uniform(0.0, np.pi) if angle is None else angle
    normal = np.array([np.cos(angle), np.sin(angle)])
    extent = np.abs(xy @ normal).max()
    offset = rng.uniform(*cfg.fold_offset) * extent if offset is None else offset
    s = xy @ normal - offset
    # Fold the smaller side onto the larger one so the towel stays on the pile.
    if (s > 0).sum() > (s < 0).sum():
        normal, s, offset = -normal, -s, -offset
    top = points[:, 2].max()
    centre_z = top + max(cfg.fold_radius * edge, 0.5 * gap)
    rho = centre_z - points[:, 2]
    theta = np.clip(s, 0.0, None) / rho
    wrapped = np.where(theta <= np.pi, rho * np.sin(np.minimum(theta, np.pi)), -(s - np.pi * rho))
    height = np.where(
        theta <= np.pi, centre_z - rho * np.cos(np.minimum(theta, np.pi)), centre_z + rho
    )
    flap = s > 0
    out = points.copy()
    out[flap, :2] += ((wrapped - s)[flap])[:, None] * normal
    out[flap, 2] = height[flap]
    return out


def _arc_length_inverse(s: np.ndarray, amplitude: float, k: float, span: float) -> np.ndarray:
    """Map material coordinate ``s`` to x so that the arc length of A sin(kx) from 0 is s."""
    x = np.linspace(-span, span, 4001)
    ds = np.sqrt(1.0 + (amplitude * k * np.cos(k * x)) ** 2)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(x))])
    arc -= np.interp(0.0, x, arc)
    return np.interp(s, arc, x)


def wave(points: np.ndarray, rng: np.random.Generator, cfg: CrumpleConfig) -> np.ndarray:
    """Compress along a random direction into an out-of-plane sinusoid (isometric)."""
    angle = rng.uniform(0.0, np.pi)
    d = np.array([np.cos(angle), np.sin(angle)])
    compression = rng.uniform(*cfg.wave_compression)
    wavelength = rng.uniform(*cfg.wave_length)
    k = 2.0 * np.pi / wavelength
    amplitude = _amplitude_for_compression(compression, k)
    phase = rng.uniform(0.0, wavelength)
    s = points[:, :2] @ d + phase
    span = np.abs(s).max() + wavelength
    x = _arc_length_inverse(s, amplitude, k, span)
    out = points.copy()
    out[:, :2] += (x - s)[:, None] * d
    out[:, 2] += amplitude * np.sin(k * x)
    return out


def _amplitude_for_compression(compression: float, k: float) -> float:
    """Amplitude A such that one period of A sin(kx) has length 1/compression periods."""
    amplitudes = np.linspace(0.0, 3.0 / k, 600)
    x = np.linspace(0.0, 2.0 * np.pi / k, 400)
    lengths = [np.trapezoid(np.sqrt(1 + (a * k * np.cos(k * x)) ** 2), x) for a in amplitudes]
    ratio = (2.0 * np.pi / k) / np.asarray(lengths)
    return float(np.interp(compression, ratio[::-1], amplitudes[::-1]))


def crumple(
    flat: np.ndarray,
    thickness: float,
    rng: np.random.Generator,
    cfg: CrumpleConfig | None = None,
    edges: np.ndarray | None = None,
) -> np.ndarray:
    """Pre-deform a flat towel.

    Args:
        flat: (N, 2) vertex coordinates of the flat towel, centred on the origin.
        thickness: towel thickness in metres (sets the gap between fold layers).
        rng: the random generator; the same state gives the same shape.
        cfg: ranges of the deformation.
        edges: (E, 2) mesh edges; if given, shapes straining them beyond
            ``cfg.max_strain`` are drawn again.

    Returns:
        (N, 3) vertex positions, centred in x-y, lowest point at z = 0.
    """
    cfg = cfg or CrumpleConfig()
    edge = _mean_edge(flat, edges)
    for attempt in range(cfg.tries + 1):
        folds = rng.integers(0, cfg.max_folds + 1) if attempt < cfg.tries else 0
        points = _shape(flat, thickness, rng, cfg, folds, edge)
        if edges is None or max_strain(flat, points, edges) <= cfg.max_strain:
            break
    points[:, :2] -= 0.5 * (points[:, :2].max(axis=0) + points[:, :2].min(axis=0))
    points[:, 2] -= points[:, 2].min()
    return points


def _shape(flat, thickness, rng, cfg, folds, edge) -> np.ndarray:
    points = np.column_stack([flat, np.zeros(len(flat))])
    for _ in range(folds):
        points = fold(points, rng, cfg, cfg.layer_gap * thickness, edge)
    # A wave is isometric on horizontal layers only, not across a rolled crease.
    return wave(points, rng, cfg) if folds == 0 else points


def _mean_edge(flat: np.ndarray, edges: np.ndarray | None) -> float:
    """Mean rest edge length; without edges, the nearest-neighbour spacing of a grid."""
    if edges is not None:
        return float(np.linalg.norm(flat[edges[:, 0]] - flat[edges[:, 1]], axis=1).mean())
    d = np.abs(flat[1:] - flat[:-1]).max(axis=1)
    return float(np.median(d[d > 0]))


def max_strain(flat: np.ndarray, points: np.ndarray, edges: np.ndarray) -> float:
    """Largest relative change of an edge length between the flat and the deformed mesh."""
    rest = np.linalg.norm(flat[edges[:, 0]] - flat[edges[:, 1]], axis=1)
    now = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    return float(np.max(np.abs(now / rest - 1.0)))


def yaw_rotation(angle: float) -> np.ndarray:
    """3x3 rotation about the world z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
