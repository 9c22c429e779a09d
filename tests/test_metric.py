"""The kinetic metric and the contact frame."""

import numpy as np
import pytest

from hybrid import ContactFrame
from hybrid._metric import check_mass_matrix, check_vector


def test_normal_is_metric_gradient():
    A = np.array([[2.0, 0.5], [0.5, 1.0]])
    grad = np.array([1.0, -2.0])
    frame = ContactFrame.from_metric(A, grad)
    np.testing.assert_allclose(A @ frame.N, grad)
    assert frame.norm2 == pytest.approx(grad @ np.linalg.solve(A, grad))
    # the unit normal has metric norm 1 and the split is A-orthogonal
    assert frame.dot(frame.n, frame.n) == pytest.approx(1.0)
    vn, vt = frame.split(np.array([0.3, 0.7]))
    assert frame.dot(vn, vt) == pytest.approx(0.0, abs=1e-14)
    assert frame.normal_speed(vt) == pytest.approx(0.0, abs=1e-14)


@pytest.mark.parametrize("A, match", [
    (np.ones((2, 3)), "square"),
    (np.array([[1.0, 0.2], [0.0, 1.0]]), "symmetric"),
    (np.array([[1.0, 2.0], [2.0, 1.0]]), "positive definite"),
    (np.array([[np.nan, 0.0], [0.0, 1.0]]), "finite"),
])
def test_bad_mass_matrix_is_named(A, match):
    with pytest.raises(ValueError, match=match):
        check_mass_matrix(A)


def test_zero_gradient_at_impact_is_rejected():
    with pytest.raises(ValueError, match="`grad_f` must be nonzero"):
        ContactFrame.from_metric(np.eye(2), np.zeros(2))


def test_check_vector_names_argument():
    with pytest.raises(ValueError, match=r"`q0` must be finite; got nan at index 1"):
        check_vector([0.0, np.nan], "q0")
    with pytest.raises(ValueError, match=r"`v0` must have shape \(2,\)"):
        check_vector([0.0, 1.0, 2.0], "v0", 2)
