"""A lumped ring housing shared by the transfer and virtual-bench tests (a plain module)."""

from __future__ import annotations

import numpy as np


def ring_housing(feet: bool = True, n_nodes: int = 24):
    """Scalar (radial) ring of point masses with neighbour springs and a weak foundation; two
    stiff feet at 210 / 330 deg break the axisymmetry. Returns (omega, zeta, phi, node angles).
    """
    m, kc, kg, kfoot = 0.5, 4e8, 2e7, 5e9
    th = 2 * np.pi * np.arange(n_nodes) / n_nodes
    k = np.zeros((n_nodes, n_nodes))
    for i in range(n_nodes):
        j = (i + 1) % n_nodes
        k[[i, j], [i, j]] += kc
        k[i, j] -= kc
        k[j, i] -= kc
        k[i, i] += kg
    if feet:
        for a in (210.0, 330.0):
            i = int(np.argmin(np.abs(np.angle(np.exp(1j * (th - np.radians(a)))))))
            k[i, i] += kfoot
    w2, v = np.linalg.eigh(k / m)
    return np.sqrt(w2), np.full(n_nodes, 0.02), v / np.sqrt(m), th


def kernel(theta, nodes, kappa: float = 4.0):
    """Smooth load spreading of a force at ring angle theta over the nodes (weights sum 1),
    shape (n_theta, n_nodes)."""
    e = np.exp(kappa * np.cos(np.subtract.outer(np.atleast_1d(theta), nodes)))
    return e / e.sum(axis=-1, keepdims=True)
