"""Bad input gets a clear ConfigError naming what is wrong."""

import numpy as np
import pytest

from intuitive_control import ConfigError, LinearPlant, ReferenceModel, WeightPair
from intuitive_control.plants import HARRIER_A, HARRIER_B


def test_plant_shapes_and_values():
    with pytest.raises(ConfigError, match="square"):
        LinearPlant(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(ConfigError, match="same number of rows"):
        LinearPlant(np.eye(3), np.ones((2, 1)))
    with pytest.raises(ConfigError, match="NaN"):
        LinearPlant([[np.nan, 0], [0, 1]], [[0], [1]])
    with pytest.raises(ConfigError, match="matrix of numbers"):
        LinearPlant([["a", 0], [0, 1]], [[0], [1]])


def test_unstabilizable_pair_is_rejected_stable_uncontrollable_mode_is_not():
    # unstable mode at +1 not reachable from the input
    with pytest.raises(ConfigError, match="not stabilizable"):
        LinearPlant([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]])
    # an uncontrollable but stable mode is fine
    LinearPlant([[-1.0, 0.0], [0.0, 1.0]], [[0.0], [1.0]])
    LinearPlant(HARRIER_A, HARRIER_B)


def test_reference_model_must_be_hurwitz():
    with pytest.raises(ConfigError, match="Hurwitz"):
        ReferenceModel(np.array([[0.1, 0.0], [0.0, -1.0]]))
    ref = ReferenceModel(-np.eye(2))
    assert np.allclose(ref.Am.T @ ref.P + ref.P @ ref.Am, -np.eye(2))


def test_weights():
    with pytest.raises(ConfigError, match="positive semidefinite"):
        WeightPair(np.diag([1.0, -1.0]), np.eye(1))
    with pytest.raises(ConfigError, match="positive definite"):
        WeightPair(np.eye(2), np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="symmetric"):
        WeightPair(np.array([[1.0, 1.0], [0.0, 1.0]]), np.eye(1))
    WeightPair(np.zeros((2, 2)), np.eye(1))  # Q = 0 is semidefinite
