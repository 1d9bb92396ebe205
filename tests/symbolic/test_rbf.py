"""RBF basis (6): values against hand computation; centre generators."""
import math

import casadi as ca
import numpy as np
import pytest

from nnbs.symbolic import RBFBasis, diagonal_centres, grid_centres


def test_values_by_hand():
    basis = RBFBasis(centres=[[0.0, 0.0], [1.0, -1.0]], widths=[1.0, 0.5], bias=True)
    theta = np.array(basis(ca.DM([1.0, 1.0]))).ravel()
    # ||X - c1||^2 = 2, b = 1 -> exp(-1); ||X - c2||^2 = 4, b = 0.5 -> exp(-4 / 0.5) = exp(-8)
    assert theta == pytest.approx([math.exp(-1.0), math.exp(-8.0), 1.0], rel=1e-15)
    assert basis.size == 3 and basis.nodes == 2 and basis.dim == 2


def test_scalar_width_and_symbolic_input():
    basis = RBFBasis(centres=[[0.5]], widths=2.0)
    X = ca.SX.sym("X")
    f = ca.Function("theta", [X], [basis(X)])
    assert float(f(2.5)) == pytest.approx(math.exp(-4.0 / 8.0), rel=1e-15)


def test_generators():
    diag = diagonal_centres(9, -2.0, 2.0, 2)
    assert diag.shape == (9, 2)
    assert np.all(diag[:, 0] == diag[:, 1])
    assert diag[:, 0] == pytest.approx([-2, -1.5, -1, -0.5, 0, 0.5, 1, 1.5, 2])
    grid = grid_centres(3, 0.0, 1.0, 2)
    assert grid.tolist() == [[0, 0], [0, 0.5], [0, 1], [0.5, 0], [0.5, 0.5], [0.5, 1],
                             [1, 0], [1, 0.5], [1, 1]]


@pytest.mark.parametrize("kwargs, match", [
    (dict(centres=np.zeros((0, 2)), widths=1.0), "at least one"),
    (dict(centres=[[0.0]], widths=0.0), "widths"),
    (dict(centres=[[0.0]], widths=-1.0), "widths"),
    (dict(centres=[[float("nan")]], widths=1.0), "finite"),
])
def test_bad_basis(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RBFBasis(**kwargs)


def test_wrong_input_dimension():
    with pytest.raises(ValueError, match="dim"):
        RBFBasis(centres=[[0.0, 0.0]], widths=1.0)(ca.DM([1.0]))
