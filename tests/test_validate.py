"""The shared argument checks: bools, strings and NaN are never numbers; messages name the
argument."""

import math

import numpy as np
import pytest

from hybrid._validate import (
    check_bool,
    check_callable,
    check_index,
    check_int,
    check_interval,
    check_positive,
    check_real,
    check_scalar_output,
    check_span,
    real_values,
    reraise_call_error,
)


@pytest.mark.parametrize("x", [True, np.bool_(False), "1.0", b"1", [1.0], np.ones(2), None,
                               1 + 2j, math.nan])
def test_check_real_rejects_what_is_not_a_real_number(x):
    with pytest.raises(ValueError, match="`x` must be"):
        check_real(x, "x")


@pytest.mark.parametrize("x", [3, np.int64(3), np.float32(3.0), np.array(3.0)])
def test_check_real_accepts_real_scalars(x):
    assert check_real(x, "x") == 3.0 and type(check_real(x, "x")) is float


def test_check_real_rejects_infinity_unless_allowed():
    with pytest.raises(ValueError, match="`x` must be finite; got inf"):
        check_real(math.inf, "x")
    assert check_real(math.inf, "x", finite=False) == math.inf


def test_check_positive_allows_infinity_only_on_request():
    with pytest.raises(ValueError, match="`M` must be positive and finite; got inf"):
        check_positive(math.inf, "M")
    assert check_positive(math.inf, "M", allow_inf=True) == math.inf


@pytest.mark.parametrize(("x", "ok"), [(0.0, False), (1e-300, True), (1.0, True), (1.0 + 1e-16,
                                                                                 True)])
def test_check_interval_open_ends(x, ok):
    if ok:
        assert check_interval(x, "r", 0.0, 1.0, open_lo=True) == x
    else:
        with pytest.raises(ValueError, match=r"`r` must lie in \(0, 1\]"):
            check_interval(x, "r", 0.0, 1.0, open_lo=True)


@pytest.mark.parametrize("x", [True, 2.5, "3", 0])
def test_check_int_rejects_bools_fractions_strings_and_small_values(x):
    with pytest.raises(ValueError, match="`k` must be an integer >= 1"):
        check_int(x, "k", 1)


def test_check_int_accepts_integral_floats():
    assert check_int(4.0, "k", 1) == 4


@pytest.mark.parametrize("x", [True, 1.0, -1, "0"])
def test_check_index_accepts_only_non_negative_ints(x):
    with pytest.raises(ValueError, match="`i` must be a non-negative int"):
        check_index(x, "i")


@pytest.mark.parametrize("x", [1, 0, "yes", None])
def test_check_bool_accepts_only_bools(x):
    with pytest.raises(ValueError, match="`flag` must be a bool"):
        check_bool(x, "flag")


def test_span_near_1e16_is_not_resolved():
    # consecutive floats near 1e16 are 2 apart: (1e16, 1e16 + 10) holds 5 of them
    assert np.spacing(1e16) == 2.0
    with pytest.raises(ValueError, match="consecutive floats there are 2 apart"):
        check_span((1e16, 1e16 + 10.0))


def test_span_of_2_to_the_20_floats_is_resolved():
    t0 = 1e6
    t1 = t0 + 2**20 * np.spacing(t0)
    assert check_span((t0, t1)) == (t0, t1)


@pytest.mark.parametrize("span", [(0.0, 0.0), (1.0, 0.0), (0.0, math.nan), (False, True),
                                  "ab", (0.0, 1.0, 2.0), 5.0])
def test_bad_spans_are_named(span):
    with pytest.raises(ValueError, match="`t_span` must"):
        check_span(span)


@pytest.mark.parametrize(("raw", "match"), [(np.ones(2), "got shape \\(2,\\)"),
                                            ("x", "got 'x'"), (None, "got None"),
                                            (True, "got True"), (math.inf, "finite value")])
def test_callback_output_must_be_a_finite_scalar(raw, match):
    with pytest.raises(ValueError, match=f"`s` must return .*{match}.* at t=0.5"):
        check_scalar_output(raw, "`s`", 0.5)


def test_callback_output_accepts_one_element_arrays():
    assert check_scalar_output(np.array([[2.5]]), "`s`", 0.0) == 2.5


def test_check_enum_takes_members_and_values_and_names_the_argument():
    from hybrid import JacobianMethod, Restitution
    from hybrid._validate import check_enum
    assert check_enum("fd", JacobianMethod, "method") is JacobianMethod.FD
    assert check_enum(Restitution.STRONGE, Restitution, "restitution") is Restitution.STRONGE
    with pytest.raises(ValueError, match=r"^`restitution` must be 'newton', 'poisson' or "
                       r"'stronge' \(or a hybrid\.Restitution\); got 'routh'\.$"):
        check_enum("routh", Restitution, "restitution")
    with pytest.raises(ValueError, match=r"`method` must be 'variational' or 'fd' .*got \[1\]"):
        check_enum([1], JacobianMethod, "method")


@pytest.mark.parametrize("raw", [np.complex128(2.5), 2.5 + 0j, np.array([2.5 + 1j])],
                         ids=["numpy", "python", "array"])
def test_callback_output_must_not_be_complex(raw):
    """numpy's float conversion drops the imaginary part (a Python complex raised instead)."""
    with pytest.raises(ValueError, match=r"^`s` returned complex values at t=0.5 \(e.g. .*2.5"
                                         r".*\); it must return real floats"):
        check_scalar_output(raw, "`s`", 0.5)


@pytest.mark.parametrize("raw", [[1.0, 2.0], np.array([1, 2]), np.float32([1.0, 2.0])])
def test_real_values_converts_real_numbers(raw):
    out = real_values(raw, "`f`", 0.0)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, [1.0, 2.0])


def test_real_values_does_not_copy_a_float_array():
    raw = np.array([1.0, 2.0])
    assert real_values(raw, "`f`", 0.0) is raw


@pytest.mark.parametrize("raw, match", [
    (np.array([1.0, 2.0 + 3j]), r"^`f` of x returned complex values at t=0.25 \(e.g. .*2\+3j.*\)"),
    ([[1.0], [2.0, 3.0]], r"^`f` of x must return real floats; got \[\[1.0\], \[2.0, 3.0\]\] "
                          r"at t=0.25\.$"),
    ([object()], r"^`f` of x must return real floats; got \[<object"),
], ids=["complex", "ragged", "object"])
def test_real_values_names_what_is_not_real(raw, match):
    with pytest.raises(ValueError, match=match):
        real_values(raw, "`f`", 0.25, lambda: " of x")


def test_check_callable_checks_the_signature_it_can_inspect():
    assert check_callable(max, "f", "f(t, q)") is max  # a builtin without a signature
    with pytest.raises(ValueError, match=r"^`f` must have the signature f\(t, q\); got a "
                                         r"callable taking 3 arguments \(a, b, c\)\.$"):
        check_callable(lambda a, b, c: 0, "f", "f(t, q)")
    assert check_callable(None, "f", "f(t, q)", optional=True) is None
    with pytest.raises(ValueError, match=r"^`f` must be None or callable as f\(t, q\); got "
                                         r"float\.$"):
        check_callable(1.0, "f", "f(t, q)", optional=True)


def test_call_errors_are_renamed_only_for_callables_that_cannot_be_inspected():
    err = TypeError("max expected at least 1 argument, got 0")
    with pytest.raises(ValueError, match=r"^`f` must have the signature f\(t, q\); calling it "
                                         r"so at t=0.5 raised TypeError: max expected at least 1 "
                                         r"argument, got 0$") as info:
        reraise_call_error(err, max, "f", "f(t, q)", 0.5)
    assert info.value.__cause__ is err
    with pytest.raises(TypeError) as info:
        reraise_call_error(err, lambda t, q: 0, "f", "f(t, q)", 0.5)
    assert info.value is err
