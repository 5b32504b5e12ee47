"""Direction sets on the unit sphere for the signed distance to a reachable set.

A coarse and a fine set of quasi-uniform directions (Sobol points mapped to the sphere, always
with ``+-e_i``), extra directions on the strata where the support function has kinks, and the
nearest-neighbour graphs the hill climb of the fine stage walks on.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import ndtri

from .support import SupportFunction

__all__ = ["DirectionSets", "sobol", "sphere_directions", "stage_sizes"]


def sobol(d: int, seed_seq: np.random.SeedSequence):
    """A scrambled Sobol generator in ``[0, 1)^d`` seeded from ``seed_seq``.

    Parameters
    ----------
    d : int
        Dimension.
    seed_seq : numpy.random.SeedSequence
        Seed of the scrambling.
    """
    from scipy.stats import qmc

    gen = np.random.default_rng(seed_seq)
    try:
        return qmc.Sobol(d, scramble=True, rng=gen)
    except TypeError:  # SciPy < 1.15
        return qmc.Sobol(d, scramble=True, seed=gen)


def sphere_directions(n: int, count: int, seed_seq: np.random.SeedSequence) -> np.ndarray:
    """About ``count`` quasi-uniform unit vectors in R^n, always including ``+-e_i``.

    Parameters
    ----------
    n : int
        Dimension.
    count : int
        Number of directions besides ``+-e_i`` (rounded up to a power of 2 for n >= 3).
    seed_seq : numpy.random.SeedSequence
        Seed of the Sobol scrambling (n >= 3).
    """
    eye = np.eye(n)
    axes = np.vstack([eye, -eye])
    if n == 1:
        return axes
    if n == 2:
        ang = (np.arange(count) + 0.5) * (2 * np.pi / count)
        dirs = np.column_stack([np.cos(ang), np.sin(ang)])
    else:
        m = 1 << max(1, math.ceil(math.log2(count)))
        u = sobol(n, seed_seq).random(m)
        g = ndtri(np.clip(u, 1e-12, 1 - 1e-12))
        dirs = g / np.linalg.norm(g, axis=1, keepdims=True)
    return np.vstack([axes, dirs])


def stage_sizes(n: int) -> tuple[int, int, int, int]:
    """(coarse count, fine count, fine neighbours, coarse-to-fine seeds) by dimension.

    Parameters
    ----------
    n : int
        Dimension.
    """
    if n <= 1:
        return 2, 2, 1, 1
    if n == 2:
        return 64, 2048, 2, 64
    if n == 3:
        return 256, 8192, 12, 64
    if n == 4:
        return 512, 16384, 24, 64
    return 1024, 32768, 32, 64


def _kink_generators(sf: SupportFunction) -> np.ndarray:
    """Generators whose ``|l' g|`` terms make the support function kinked.

    Inputs with ``A b_j = 0`` (their integral is a segment, e.g. ``A = 0``) and the axes of a
    box ``X0`` mapped to the horizon; their orthogonal complements are sampled densely.
    """
    gens = []
    scaleA = 1.0 + np.linalg.norm(sf.A)
    for j in range(sf.m):
        b = sf.B[:, j]
        nb = np.linalg.norm(b)
        if sf.uw[j] > 0 and nb > 0 and np.linalg.norm(sf.A @ b) <= 1e-12 * scaleA * nb:
            gens.append(b / nb)
    if sf.w0 is not None:
        M = sf.phi[-1]
        gens.extend((M / np.linalg.norm(M, axis=0)).T)
    unique: list[np.ndarray] = []
    for g in gens:
        if all(abs(g @ u) < 1 - 1e-9 for u in unique):
            unique.append(g)
    return np.array(unique).reshape(-1, sf.n)


def _strata_directions(n: int, gens: np.ndarray, fine: bool, seed_seq) -> list[np.ndarray]:
    """Directions on the orthogonal complements of the subsets of ``gens``."""
    out = []
    subsets = [
        S
        for size in range(1, min(len(gens), n - 1) + 1)
        for S in itertools.combinations(range(len(gens)), size)
    ]
    seeds = seed_seq.spawn(max(1, len(subsets)))
    seen = set()
    for S, child in zip(subsets, seeds, strict=False):
        G = gens[list(S)]
        _, sv, vt = np.linalg.svd(G)
        rank = int(np.sum(sv > 1e-9))
        if rank < len(S):
            continue
        null = vt[rank:]  # orthonormal basis of the complement, (n - rank, n)
        key = tuple(np.round(np.abs(null.T @ null).ravel(), 9))
        if key in seen:
            continue
        seen.add(key)
        dsub = n - rank
        count = stage_sizes(dsub)[1 if fine else 0]
        out.append(sphere_directions(dsub, count, child) @ null)
    return out


class DirectionSets:
    """The coarse and fine direction sets of one reachable set, with their support values.

    Parameters
    ----------
    sf : SupportFunction
        The support functions of the slices.
    seed : int
        Seed of the direction sets and of the calibration points.

    Attributes
    ----------
    coarse, fine : ndarray
        Unit directions (rows) of the two stages.
    coarse_aug : ndarray
        ``coarse`` with a zero column appended (for one matrix product per stage).
    fine_neighbours : ndarray
        Indices of the nearest fine directions of each fine direction (itself first).
    coarse_to_fine : ndarray
        Indices of the nearest fine directions of each coarse direction.
    h_coarse, h_fine : ndarray
        Support values of every slice in those directions, shape (D, panels + 1).
    excess : ndarray
        How far each slice sticks out of the last one, ``max(h_k - h_T, 0)`` over ``fine``.
    eps_phases : tuple of float
        Smoothing levels of the Newton continuation (``(0.0,)`` without kinks).
    calibration_seed : numpy.random.SeedSequence
        Seed of the calibration points.
    """

    def __init__(self, sf: SupportFunction, seed: int):
        n = sf.n
        dA, dB, kB, kAB = stage_sizes(n)
        ss = np.random.SeedSequence(seed)
        sA, sB, sT, sKA, sKB = ss.spawn(5)
        gens = _kink_generators(sf)
        self.eps_phases = (1e-2, 1e-4, 1e-6, 1e-8) if len(gens) else (0.0,)
        strata_a = _strata_directions(n, gens, False, sKA) if len(gens) else []
        strata_b = _strata_directions(n, gens, True, sKB) if len(gens) else []
        LA = np.vstack([sphere_directions(n, dA, sA), *strata_a])
        LB = np.vstack([sphere_directions(n, dB, sB), *strata_b])
        self.coarse, self.fine = LA, LB
        self.coarse_aug = np.hstack([LA, np.zeros((len(LA), 1))])
        treeB = cKDTree(LB)
        kB = min(kB, len(LB) - 1)
        kAB = min(max(kAB, 2 * len(LB) // len(LA)), len(LB))
        self.fine_neighbours = treeB.query(LB, k=kB + 1)[1].reshape(len(LB), kB + 1)
        self.coarse_to_fine = treeB.query(LA, k=kAB)[1].reshape(len(LA), kAB)
        self.calibration_seed = sT
        self.h_coarse = sf.all_slices(LA)
        self.h_fine = sf.all_slices(LB)
        excess = (self.h_fine - self.h_fine[:, -1:]).max(axis=0)
        self.excess = np.maximum(excess, 0.0)
