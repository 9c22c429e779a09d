"""Dense output stored as piecewise Chebyshev polynomials."""

import numpy as np
import pytest
from scipy.integrate import DOP853, RK45

from hybrid._dense import PiecewiseChebyshev, lobatto_nodes


@pytest.mark.parametrize("solver, degree", [(DOP853, 7), (RK45, 4)])
def test_scipy_dense_output_is_represented_exactly(solver, degree):
    s = solver(lambda t, y: np.array([y[1], -np.sin(y[0])]), 0.0, np.array([1.0, 0.0]), 10.0,
               rtol=1e-6, atol=1e-9)
    s.step()
    sol = s.dense_output()
    m = max(8, degree + 1)
    nodes = s.t_old + (s.t - s.t_old) * lobatto_nodes(m)
    pc = PiecewiseChebyshev(2)
    pc.append(s.t_old, s.t, sol(nodes).T)
    t = np.linspace(s.t_old, s.t, 37)
    np.testing.assert_allclose(pc(t), sol(t).T, rtol=1e-13, atol=1e-14)


def test_right_limit_at_shared_break_point_and_validity_end():
    pc = PiecewiseChebyshev(1)
    x = lobatto_nodes(8)
    pc.append(0.0, 2.0, (2.0 * x)[:, None], end=1.0)  # y = t on [0, 1] (domain [0, 2])
    pc.append(1.0, 2.0, np.full((8, 1), 5.0))          # y = 5 on [1, 2]
    assert pc(0.5)[0] == pytest.approx(0.5)
    assert pc(1.0)[0] == pytest.approx(5.0)  # right limit
    assert pc.span == (0.0, 2.0)
    again = PiecewiseChebyshev.from_arrays(*pc.to_arrays().values())
    np.testing.assert_allclose(again(np.array([0.25, 1.5])), pc(np.array([0.25, 1.5])))
    with pytest.raises(ValueError, match="`t` must lie in the simulated span"):
        pc(-1.0)


def _ramp(pc, a, b, slope):
    """Append y = slope·t on [a, b] (degree 1: represented exactly)."""
    x = a + (b - a) * lobatto_nodes(8)
    pc.append(a, b, (slope * x)[:, None])


def test_fill_value_in_the_gaps_between_pieces():
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    _ramp(pc, 3.0, 4.0, 2.0)
    np.testing.assert_allclose(pc(np.array([0.5, 1.5, 2.5, 3.5, 4.5]), fill=0.0)[:, 0],
                               [0.0, 1.5, 0.0, 7.0, 0.0], rtol=1e-14)


def test_end_of_a_piece_before_a_gap_is_the_right_limit():
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    _ramp(pc, 3.0, 4.0, 2.0)
    assert pc(2.0, fill=-1.0)[0] == -1.0


def test_end_of_the_record_is_covered_from_the_left():
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    assert pc(2.0, fill=0.0)[0] == pytest.approx(2.0, rel=1e-14)
    assert pc(2.0, fill=0.0, closed_at=5.0)[0] == 0.0


def test_without_fill_a_gap_is_an_error():
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="`t` must lie in the simulated span"):
        pc(0.5)


@pytest.mark.parametrize("t", ["late", True, np.array([[1.0]]), np.nan])
def test_bad_times_are_named(t):
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="`t` must be"):
        pc(t)


def test_pieces_must_be_appended_in_time_order():
    pc = PiecewiseChebyshev(1)
    _ramp(pc, 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="appended in time order"):
        _ramp(pc, 1.5, 3.0, 1.0)


@pytest.mark.parametrize(("arrays", "match"), [
    ((np.zeros(2), np.ones(2), np.ones(2), np.zeros((3, 4, 1))), "must have shape \\(3,\\)"),
    ((np.zeros(1), np.ones(1), np.full(1, 2.0), np.zeros((1, 4, 1))), "a <= end <= b"),
    ((np.zeros(2), np.ones(2), np.ones(2), np.zeros((2, 4, 1))), "without overlap"),
    ((np.zeros(1), np.ones(1), np.ones(1), np.full((1, 4, 1), np.nan)), "`C` must be finite"),
    ((np.zeros(1, dtype=int), np.ones(1), np.ones(1), np.zeros((1, 4, 1))), "`a` must be a float"),
])
def test_inconsistent_arrays_are_rejected(arrays, match):
    with pytest.raises(ValueError, match=match):
        PiecewiseChebyshev.from_arrays(*arrays)
