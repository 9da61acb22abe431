"""Convex-polygon H-forms shared by the runtime and the compiler."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def halfplanes(vertices: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Return the H-form ``N x <= h`` of a convex CCW polygon, with unit outward normals.

    Edge ``i`` runs from vertex ``i`` to ``i + 1``; its outward normal is the edge turned
    by -90 degrees, so ``N x - h`` is the signed distance to each edge's line.

    Args:
        vertices: convex polygon, CCW, shape ``(m, 2)``.

    Returns:
        ``(normals, offsets)`` of shapes ``(m, 2)`` and ``(m,)``.

    Raises:
        ValueError: ``vertices`` is not of shape (m, 2).
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"expected vertices of shape (m, 2), got {v.shape}")
    e = np.roll(v, -1, axis=0) - v  # (m, 2)
    normals = np.stack([e[:, 1], -e[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, v)  # (m,)
    return normals, offsets
