"""Polytope weights: vertex order, convexity, clipping, and the 1-parameter formula."""
import numpy as np
import pytest

from suspension_core.polytope import polytope_weights, vertex_coordinates


def test_one_parameter_matches_method_formula() -> None:
    bounds = np.array([[0.1, 0.9]])
    alpha = polytope_weights(np.array([0.3]), bounds)
    assert alpha == pytest.approx([(0.9 - 0.3) / 0.8, (0.3 - 0.1) / 0.8])


def test_weights_reproduce_the_point_and_sum_to_one() -> None:
    rng = np.random.default_rng(1)
    bounds = np.array([[0.1, 0.9], [-1.0, 2.0], [3.0, 4.0]])
    corners = vertex_coordinates(bounds)
    for _ in range(20):
        rho = rng.uniform(bounds[:, 0], bounds[:, 1])
        alpha = polytope_weights(rho, bounds)
        assert alpha.shape == (8,) and np.all(alpha >= 0) and alpha.sum() == pytest.approx(1.0)
        assert alpha @ corners == pytest.approx(rho)


def test_vertex_order_and_corners() -> None:
    bounds = np.array([[0.0, 1.0], [10.0, 20.0]])
    assert vertex_coordinates(bounds).tolist() == [[0, 10], [1, 10], [0, 20], [1, 20]]
    for i, corner in enumerate(vertex_coordinates(bounds)):
        expected = np.zeros(4)
        expected[i] = 1.0
        assert polytope_weights(corner, bounds) == pytest.approx(expected)


def test_clipping_and_no_parameter() -> None:
    bounds = np.array([[0.1, 0.9]])
    assert polytope_weights(np.array([5.0]), bounds) == pytest.approx([0.0, 1.0])
    assert polytope_weights(np.array([-5.0]), bounds) == pytest.approx([1.0, 0.0])
    assert polytope_weights(np.zeros(0), np.zeros((0, 2))).tolist() == [1.0]
    with pytest.raises(ValueError):
        polytope_weights(np.array([0.5, 0.5]), bounds)
