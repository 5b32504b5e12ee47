"""The published plant models (:mod:`intuitive_control.plants.literature`) as scenarios, each
written as the README teaches.

For a model ``(A, B)`` with n states and m inputs:

* case ``unknown-ab``: the controller is told neither ``A`` nor ``B``;
* reference model ``Am = A - B K`` with ``K`` the LQR gain of ``Q = 10 I``, ``R = I``
  (:data:`REFERENCE_Q`), and ``Bm = B L*`` with the symmetric positive definite
  ``L* = I + 11' / (2m)`` (eigenvalues 1 and 1.5; 1.5 for one input), ``sign_L = 1``;
* two weight pairs: ``Q1 = I, R1 = I`` and ``Q2`` diagonal, geometric from 0.3 to 5 over the
  states, ``R2 = 0.5 I``;
* initial state ``(1, ..., 1) / sqrt(n)``;
* every other setting at its default, except the sample rate where the model's fastest mode
  asks for more than 1 kHz (:func:`.classes.sample_rate_for`).
"""

from __future__ import annotations

import numpy as np

from ..method.design import lqr_gain
from ..method.settings import WeightPair
from ..plants.literature import PUBLISHED_MODELS, PublishedModel
from .classes import sample_rate_for
from .draw import Draw

__all__ = ["REFERENCE_Q", "published_case", "published_cases", "reference_L"]

#: The reference gain is the LQR gain of ``Q = REFERENCE_Q I``, ``R = I``.
REFERENCE_Q = 10.0


def reference_L(m: int) -> np.ndarray:
    """``L* = I + 11' / (2m)``: symmetric positive definite, eigenvalues 1 and 1.5.

    Parameters
    ----------
    m : int
        Number of inputs.
    """
    return np.eye(m) + np.ones((m, m)) / (2.0 * m)


def published_case(model: PublishedModel) -> dict:
    """A published model as a scenario dict for ``parse_scenario``.

    Parameters
    ----------
    model : PublishedModel
        One of :data:`~intuitive_control.plants.literature.PUBLISHED_MODELS`.

    Returns
    -------
    dict
        Named ``lit-<key>``; the description names the COMPleib example and its kind, then
        the traits (sizes, stability, ``integrating``, ``stiff``, ``lightly-damped``, and
        ``fs=`` when the sample rate is raised).
    """
    A, B = model.A, model.B
    n, m = B.shape
    K = lqr_gain(A, B, WeightPair(REFERENCE_Q * np.eye(n), np.eye(m)))
    weights = [{"Q": 1.0, "R": 1.0}, {"Q": np.geomspace(0.3, 5.0, n).tolist(), "R": 0.5}]
    d = Draw(
        A=A,
        B=B,
        Am=A - B @ K,
        weights=weights,
        x0=np.ones(n) / np.sqrt(n),
        case="unknown-ab",
        eigs=np.linalg.eigvals(A),
        L=reference_L(m),
    )
    rate = sample_rate_for(d.A, d.B, d.Am, d.weights)
    traits = [*d.traits(), *([f"fs={rate:g}"] if rate is not None else [])]
    description = f"published {model.key} ({model.kind}, COMPleib): {', '.join(traits)}"
    return d.scenario(model.name, description, rate)


def published_cases() -> list[dict]:
    """Every published model as a scenario dict, in the order of ``PUBLISHED_MODELS``."""
    return [published_case(model) for model in PUBLISHED_MODELS]
