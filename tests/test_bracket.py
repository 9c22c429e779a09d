"""The Illinois bracket: a sign change refined by the modified regula falsi rule."""

import numpy as np
import pytest

from hybrid._bracket import IllinoisBracket, IllinoisBrackets


def _iterations(fun, root, update):
    """Trials until one lies within 4e-16 of `root` (at most 100)."""
    lo, hi = 0.0, 1.0
    bracket = IllinoisBracket(lo, hi, fun(lo), fun(hi))
    for k in range(1, 101):
        t = bracket.secant()
        value = fun(t)
        if abs(t - root) <= 4e-16 or value == 0.0:
            return k
        update(bracket, t, value)
    return 101


def _regula_falsi(bracket, t, value):
    """Plain regula falsi: the end on the trial's side moves, no halving."""
    if (value < 0.0) == (bracket.flo < 0.0):
        bracket.lo, bracket.flo = t, value
    else:
        bracket.hi, bracket.fhi = t, value


@pytest.mark.parametrize("fun, root", [
    (lambda x: x**10 - 0.5, 0.5 ** 0.1),          # convex: regula falsi keeps hi fixed
    (lambda x: np.cos(x) - x, 0.7390851332151607),  # the Dottie number
    (lambda x: np.exp(x) - 2.0, np.log(2.0)),
])
def test_illinois_converges_where_regula_falsi_stalls(fun, root):
    """The Illinois rule reaches the root to round-off in at most 12 trials on [0, 1], in
    fewer trials than plain regula falsi (11 against 29 on x¹⁰ − ½, whose hi never moves)."""
    illinois = _iterations(fun, root, IllinoisBracket.update)
    plain = _iterations(fun, root, _regula_falsi)
    assert illinois <= 12 and illinois < plain


def test_bracket_keeps_the_sign_change():
    """After every update the values at the two ends have opposite signs and lo < hi."""
    fun = lambda x: x**3 - 0.2  # noqa: E731
    bracket = IllinoisBracket(0.0, 1.0, fun(0.0), fun(1.0))
    for _ in range(15):
        t = bracket.secant()
        assert bracket.lo < t < bracket.hi
        bracket.update(t, fun(t))
        assert bracket.flo < 0.0 < bracket.fhi and bracket.lo <= 0.2 ** (1 / 3) <= bracket.hi


def test_the_other_end_is_halved_after_two_moves_on_one_side():
    bracket = IllinoisBracket(0.0, 1.0, -1.0, 4.0)
    bracket.update(0.1, -0.5)
    assert (bracket.flo, bracket.fhi) == (-0.5, 4.0)
    bracket.update(0.2, -0.25)
    assert (bracket.lo, bracket.flo, bracket.fhi) == (0.2, -0.25, 2.0)
    bracket.update(0.5, 1.0)
    assert (bracket.hi, bracket.fhi, bracket.flo) == (0.5, 1.0, -0.25)


def test_the_low_end_is_halved_after_two_moves_of_the_high_end():
    bracket = IllinoisBracket(0.0, 1.0, -4.0, 1.0)
    bracket.update(0.9, 0.5)
    bracket.update(0.8, 0.25)
    assert (bracket.hi, bracket.fhi, bracket.flo) == (0.8, 0.25, -2.0)


def test_secant_falls_back_to_the_midpoint_on_equal_values():
    assert IllinoisBracket(0.0, 2.0, 1.0, 1.0).secant() == 1.0


@pytest.mark.parametrize("fun", [lambda x: x**10 - 0.5, lambda x: np.cos(x) - x,
                                 lambda x: np.exp(x) - 2.0, lambda x: 0.3 - x])
def test_array_brackets_follow_the_scalar_iterates(fun):
    """IllinoisBrackets on shifted copies of a bracket takes exactly the scalar's trials."""
    shifts = np.array([0.0, 0.01, -0.02])
    many = IllinoisBrackets(shifts, 1.0 + shifts, fun(0.0) + 0 * shifts, fun(1.0) + 0 * shifts)
    ones = [IllinoisBracket(s, 1.0 + s, fun(0.0), fun(1.0)) for s in shifts]
    idx = np.arange(shifts.size)
    for _ in range(12):
        trials = many.secant(idx)
        assert np.array_equal(trials, [b.secant() for b in ones])
        values = fun(trials - shifts)
        many.update(idx, trials, values)
        for b, t, v in zip(ones, trials, values):
            b.update(float(t), float(v))
        assert np.array_equal(many.flo, [b.flo for b in ones])
        assert np.array_equal(many.fhi, [b.fhi for b in ones])


def test_array_brackets_move_only_the_brackets_given():
    many = IllinoisBrackets([0.0, 0.0], [1.0, 1.0], [-1.0, -1.0], [1.0, 1.0])
    many.update(np.array([1]), np.array([0.5]), np.array([-0.25]))
    assert many.lo.tolist() == [0.0, 0.5] and many.flo.tolist() == [-1.0, -0.25]
