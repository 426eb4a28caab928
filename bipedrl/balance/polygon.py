"""Support polygon and the safety zones Z0 ⊂ Z1 ⊂ Z2 of Sect. 3.3 (Fig. 3b). Numpy, and one
compiled kernel for batches of metric rows.

The support polygon is the convex hull, in world (x, y), of the sole corners in contact:
the foot in SSP, the hull of both feet (with the common tangents) in DSP. The safety zones
are the polygon shrunk inwards by a margin; ``signed_distance`` is the ZMP margin of the
output contract (positive inside, negative outside, m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedrl.jit import kernel

CONTACT_MIN_N = 1.0
"""A foot with a sole-normal force below this (N) is not part of the support polygon."""


@dataclass(frozen=True)
class SafetyZones:
    """Inward margins of the safety zones from the support-polygon edge, m (Z0 innermost)."""

    z0: float = 0.04
    """Margin of Z0, the innermost zone, m (the sole is 0.12 m wide: Z0 is 0.04 m wide in SSP)."""
    z1: float = 0.025
    """Margin of Z1, m."""
    z2: float = 0.01
    """Margin of Z2, the outermost zone, m."""

    def __post_init__(self) -> None:
        if not self.z0 > self.z1 > self.z2 >= 0.0:
            raise ValueError(
                f"SafetyZones needs z0 > z1 > z2 >= 0 (Z0 ⊂ Z1 ⊂ Z2), got "
                f"z0={self.z0}, z1={self.z1}, z2={self.z2}"
            )

    def margins(self) -> tuple[float, float, float]:
        return (self.z0, self.z1, self.z2)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(m, 2) convex hull of (n, 2) points, counter-clockwise, no repeated vertex
    (Andrew's monotone chain; collinear points dropped). m = 1 or 2 for degenerate input."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x, y
    if len(pts) <= 2:
        return pts
    lower: list[np.ndarray] = []
    for q in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], q) <= 0.0:
            lower.pop()
        lower.append(q)
    upper: list[np.ndarray] = []
    for q in pts[::-1]:
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], q) <= 0.0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def _dist_to_segments(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from q (2,) to the nearest of the segments a[i]→b[i], (k, 2) each."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    d = a + t[:, None] * ab - q
    return float(np.sqrt(np.einsum("ij,ij->i", d, d)).min())


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance of ``point`` (2,) to the edge of a convex CCW ``polygon`` (m, 2), m.

    Positive inside (the distance to the nearest edge), 0 on the edge, negative outside (minus
    the distance to the polygon). A degenerate polygon (a point or a segment) has no inside.
    nan for an empty polygon or a nan point (no ZMP).
    """
    q = np.asarray(point, dtype=float)
    V = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(V) == 0 or not np.all(np.isfinite(q)):
        return float("nan")
    if len(V) == 1:
        return -float(np.hypot(*(q - V[0])))
    W = np.roll(V, -1, axis=0)
    if len(V) == 2:
        return -_dist_to_segments(q, V[:1], V[1:])
    e = W - V  # (m, 2) CCW edges: the inside is on their left
    L = np.hypot(e[:, 0], e[:, 1])
    left = (e[:, 0] * (q[1] - V[:, 1]) - e[:, 1] * (q[0] - V[:, 0])) / L  # (m,)
    if np.all(left >= 0.0):
        return float(left.min())
    return -_dist_to_segments(q, V, W)


_PAIRS = np.array([(i, j) for i in range(8) for j in range(i + 1, 8)])  # (28, 2) of 8 corners


def signed_distance_batch(points: np.ndarray, mask: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Vectorised :func:`signed_distance` of ``z`` (n, 2) to the hull of the masked ``points``
    (n, 8, 2) (the sole corners of both feet, ``mask`` (n, 8) = in contact), m.

    The hull edges are found without building the hull: a pair (a, b) of contact points is an
    edge when all contact points lie on one side of the line ab (edge normal u, support value
    h(u) = max_k u·p_k reached at a). Inside, the distance is min over edges (h(u) − u·z)
    (exact); outside it is minus the distance to the nearest edge segment (exact). Rows with
    fewer than 3 non-collinear contact points, or a nan z, give nan. Used on batches of metric
    rows, off the control step (the writer's and the summaries' Z1 columns): compiled,
    :func:`_signed_distance_rows` (≈ 1 µs a row; its numpy form
    ``tests/reference_kernels.signed_distance_batch``, the same
    arithmetic in numpy, took ≈ 160 µs a row, as much as a control step — tested equal to the
    bit).
    """
    P = np.ascontiguousarray(points, dtype=float)  # (n, 8, 2)
    M = np.ascontiguousarray(mask, dtype=np.bool_)  # (n, 8)
    Z = np.ascontiguousarray(z, dtype=float)  # (n, 2)
    out = np.empty(len(Z))
    _signed_distance_rows(P, M, Z, out)
    return out


@kernel
def _signed_distance_rows(P, M, z, out):  # pragma: no cover - compiled
    """``tests/reference_kernels.signed_distance_batch`` row by row into ``out`` (n,), the
    same arithmetic
    (each candidate edge's normal, support value, inner and outer distance)."""
    n, m = P.shape[0], P.shape[1]
    for r in range(n):
        z0, z1 = z[r, 0], z[r, 1]
        inside, dist, edges = np.inf, np.inf, 0
        for i in range(m):
            for j in range(i + 1, m):
                if not (M[r, i] and M[r, j]):
                    continue
                a0, a1 = P[r, i, 0], P[r, i, 1]
                e0, e1 = P[r, j, 0] - a0, P[r, j, 1] - a1
                L = np.hypot(e0, e1)
                if not L > 1e-9:
                    continue
                for s in (1.0, -1.0):  # both orientations of the line ab
                    u0, u1 = e1 / L, -e0 / L
                    if s < 0.0:
                        u0, u1 = -u0, -u1
                    h = -np.inf
                    for k in range(m):
                        if M[r, k]:
                            h = max(h, u0 * P[r, k, 0] + u1 * P[r, k, 1])
                    if not u0 * a0 + u1 * a1 >= h - 1e-9:
                        continue  # a contact point lies outside the line: not an edge
                    edges += 1
                    inside = min(inside, h - (u0 * z0 + u1 * z1))
                    L2 = e0 * e0 + e1 * e1
                    t = ((z0 - a0) * e0 + (z1 - a1) * e1) / (L2 if L2 > 0 else 1.0)
                    t = min(max(t, 0.0), 1.0)
                    dist = min(dist, np.hypot(a0 + t * e0 - z0, a1 + t * e1 - z1))
        if edges >= 3 and np.isfinite(z0) and np.isfinite(z1):
            out[r] = inside if inside >= 0.0 else -dist
        else:
            out[r] = np.nan
