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
