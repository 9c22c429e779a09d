"""Argument checks shared by the whole package.

Each returns the clean value or raises an error that names the argument and says what was
expected: a ValueError, as everywhere in ``hybrid`` (bad input is a ValueError naming the
argument). Booleans are never numbers here (``True`` is not e = 1, nor one impact), strings are
never parsed, and NaN is never a valid value.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable
from typing import NoReturn

import numpy as np

__all__ = ["all_finite", "check_bool", "check_callable", "check_enum", "check_index", "check_int",
           "check_interval", "check_nonnegative", "check_optional_positive", "check_positive",
           "check_real",
           "check_scalar_output", "check_span", "check_str", "check_vector", "not_vectorized",
           "real_values", "reraise_call_error"]

#: a time span must hold at least this many representable floats (see :func:`check_span`)
SPAN_RESOLUTION = 2 ** 20


def _is_bool(x) -> bool:
    return isinstance(x, (bool, np.bool_))


def _show(x) -> str:
    text = repr(x)
    return text if len(text) <= 80 else text[:77] + "..."


def _real(x, name: str, what: str) -> float:
    """`x` as a float, possibly NaN or infinite (the type checks of :func:`check_real`)."""
    if _is_bool(x) or isinstance(x, (str, bytes)) or np.ndim(x) != 0:
        raise ValueError(f"`{name}` must be {what}; got {_show(x)}.")
    if isinstance(x, np.ndarray):
        x = x[()]
    if not isinstance(x, numbers.Real):
        raise ValueError(f"`{name}` must be {what}; got {_show(x)} "
                         f"(of type {type(x).__name__}).")
    return float(x)


def check_real(x, name: str, what: str = "a real number", *, finite: bool = True) -> float:
    """`x` as a float.

    Parameters
    ----------
    x : object
        The value to check: a real number (Python or numpy scalar, or a 0-d array).
    name : str
        The argument's name, used in the message.
    what : str
        What was expected, e.g. ``"a real number >= 0"``.
    finite : bool
        Reject ±inf too (NaN is always rejected).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If `x` is a bool, a string, not a scalar, not a real number, NaN, or (when `finite`)
        infinite.
    """
    value = _real(x, name, what)
    if math.isnan(value) or (finite and math.isinf(value)):
        raise ValueError(f"`{name}` must be finite; got {value!r}.")
    return value


def check_positive(x, name: str, *, allow_inf: bool = False) -> float:
    """`x` as a float > 0 (finite unless `allow_inf`; NaN, bools and strings rejected)."""
    value = _real(x, name, "a positive real number")
    if not value > 0.0:
        raise ValueError(f"`{name}` must be positive; got {value!r}.")
    if not allow_inf and math.isinf(value):
        raise ValueError(f"`{name}` must be positive and finite; got {value!r}.")
    return value


def check_optional_positive(x, name: str) -> float | None:
    """None, or `x` as a positive finite float."""
    return None if x is None else check_positive(x, name)


def check_nonnegative(x, name: str) -> float:
    """`x` as a finite float >= 0."""
    value = check_real(x, name, "a real number >= 0")
    if value < 0.0:
        raise ValueError(f"`{name}` must be >= 0; got {value!r}.")
    return value


def check_interval(x, name: str, lo: float, hi: float, *, open_lo: bool = False,
                   open_hi: bool = False) -> float:
    """`x` as a float in the interval from `lo` to `hi` (closed unless `open_lo`/`open_hi`)."""
    text = f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}"
    value = _real(x, name, f"a real number in {text}")
    inside = (lo < value if open_lo else lo <= value) and (value < hi if open_hi else value <= hi)
    if not inside:
        raise ValueError(f"`{name}` must lie in {text}; got {_show(x)}.")
    return value


def check_int(x, name: str, minimum: int) -> int:
    """`x` as an int >= `minimum` (integral floats accepted, bools not)."""
    ok = not _is_bool(x) and (isinstance(x, (int, np.integer)) or (
        isinstance(x, (float, np.floating)) and float(x).is_integer()))
    if not ok or int(x) < minimum:
        raise ValueError(f"`{name}` must be an integer >= {minimum}; got {_show(x)}.")
    return int(x)


def check_index(x, name: str) -> int:
    """`x` as a non-negative int index (an int or numpy integer: no floats, no bools)."""
    if _is_bool(x) or not isinstance(x, (int, np.integer)) or x < 0:
        raise ValueError(f"`{name}` must be a non-negative int; got {_show(x)}.")
    return int(x)


def check_bool(x, name: str) -> bool:
    """`x` as a bool (``True``/``False`` or a numpy bool; no 0/1, no strings)."""
    if not _is_bool(x):
        raise ValueError(f"`{name}` must be a bool (True or False); got {_show(x)}.")
    return bool(x)


def check_enum(x, cls, name: str):
    """`x` as a member of the enum `cls`: a member, or the value of one (e.g. a string).

    Raises ``ValueError("`name` must be 'a', 'b' or 'c' (or a hybrid.Cls); got ...")``.
    """
    if isinstance(x, cls):
        return x
    try:
        return cls(x)
    except (ValueError, TypeError):
        values = [repr(m.value) for m in cls]
        choices = values[0] if len(values) == 1 else ", ".join(values[:-1]) + " or " + values[-1]
        raise ValueError(f"`{name}` must be {choices} (or a hybrid.{cls.__name__}); "
                         f"got {x!r}.") from None


def check_str(x, name: str) -> str:
    """`x` itself, which must be a str."""
    if not isinstance(x, str):
        raise ValueError(f"`{name}` must be a str; got {type(x).__name__}.")
    return x


def _signature(fn) -> inspect.Signature | None:
    """The signature of `fn`, or None when it cannot be inspected (some builtins, extensions)."""
    try:
        return inspect.signature(fn)
    except (TypeError, ValueError):
        return None


def _arguments(signature: str) -> list[str]:
    """The argument names of a signature text: ``"gap(t, q)"`` -> ``["t", "q"]``."""
    inner = signature[signature.index("(") + 1:signature.rindex(")")]
    return [arg.strip() for arg in inner.split(",") if arg.strip()]


def _taking(sig: inspect.Signature) -> str:
    """How many positional arguments a callable of signature `sig` takes, and which."""
    positional = [p for p in sig.parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = sum(p.default is p.empty for p in positional)
    count = str(required) if required == len(positional) else f"{required} to {len(positional)}"
    shown = sig.replace(parameters=[p.replace(annotation=p.empty) for p in sig.parameters.values()],
                        return_annotation=sig.empty)
    return f"a callable taking {count} argument{'' if count == '1' else 's'} {shown}"


def check_callable(x, name: str, signature: str, *, optional: bool = False) -> Callable | None:
    """`x` itself, which must be callable as `signature` (e.g. ``"gap(t, q)"``).

    When the signature of `x` can be inspected (Python functions, lambdas, partials, methods,
    numba functions), it must accept the arguments of `signature` by position; when it
    cannot (some builtins and extension types), its first call is checked instead: see
    :func:`reraise_call_error`.

    Parameters
    ----------
    x : object
        The user's callable.
    name : str
        The argument's name, used in the message.
    signature : str
        How the library calls it, e.g. ``"force(t, q, v)"``.
    optional : bool
        Accept None too (then returned as is).

    Returns
    -------
    callable or None

    Raises
    ------
    ValueError
        If `x` is not callable (nor None when `optional`), or if its inspected signature
        cannot take the arguments of `signature`.
    """
    if x is None and optional:
        return None
    if not callable(x):
        either = "None or " if optional else ""
        raise ValueError(f"`{name}` must be {either}callable as {signature}; "
                         f"got {type(x).__name__}.")
    sig = _signature(x)
    if sig is not None:
        try:
            sig.bind(*_arguments(signature))
        except TypeError:
            raise ValueError(f"`{name}` must have the signature {signature}; got "
                             f"{_taking(sig)}.") from None
    return x


def _where(where) -> str:
    return where() if callable(where) else where


def reraise_call_error(err: TypeError, fn, name: str, signature: str, t,
                       where="") -> NoReturn:
    """Re-raise `err`, a TypeError raised by calling the user's `fn` as `signature`.

    :func:`check_callable` checks the signatures it can inspect up front: a TypeError from
    such a callable was raised inside it, and is re-raised as it is. A callable whose
    signature cannot be inspected is checked here, at its first call: a TypeError there
    most likely says that it takes other arguments, and becomes a ValueError naming it.

    Parameters
    ----------
    err : TypeError
        What the call raised.
    fn : callable
        The user's callable.
    name : str
        Its argument name, e.g. ``"gap"``.
    signature : str
        How it was called, e.g. ``"gap(t, q)"``.
    t : float or ndarray
        The time (or times) of the call, for the message.
    where : str or callable returning str
        Context after the name, e.g. ``" of constraint 'floor'"`` (a callable is only called
        when there is an error to report).

    Raises
    ------
    TypeError
        `err` itself, when the signature of `fn` was checked up front.
    ValueError
        Naming `fn` and `signature`, from `err`, when it could not be.
    """
    if _signature(fn) is not None:
        raise err
    raise ValueError(f"`{name}`{_where(where)} must have the signature {signature}; calling "
                     f"it so at t={float(np.min(t)):.17g} raised TypeError: {err}") from err


_FLOAT = np.dtype(float)


def real_values(raw, name: str, t=None, where="", *, returned: bool = True) -> np.ndarray:
    """What a user's callable returned (or a constant), as a float array, not copied if float.

    numpy would drop the imaginary part of complex values silently (with a ComplexWarning
    at most): complex values are an error here.

    Parameters
    ----------
    raw : object
        What the callable `name` returned, or the constant `name`.
    name : str
        How to name it in the message, e.g. ``"`force`"``.
    t : float or ndarray, optional
        The time (or times) of the call, for the message.
    where : str or callable returning str
        Context after the name, e.g. ``" of constraint 'floor'"`` (a callable is only called
        when there is an error to report).
    returned : bool
        Whether `raw` is a callable's output (False: the constant `name`), for the message.

    Returns
    -------
    ndarray of float

    Raises
    ------
    ValueError
        If `raw` holds complex values, or values that are not real numbers.
    """
    try:
        arr = np.asarray(raw)
        if arr.dtype is _FLOAT:
            return arr
        if arr.dtype.kind != "c":
            return np.asarray(arr, dtype=float)
    except (TypeError, ValueError) as err:
        what = "return real floats" if returned else "be real numbers"
        at = "" if t is None else f" at t={float(np.min(t)):.17g}"
        raise ValueError(f"{name}{_where(where)} must {what}; got {_show(raw)}{at}.") from err
    flat = arr.ravel()
    example = _show(flat[int(np.argmax(flat.imag != 0))] if flat.size else arr)
    at = "" if t is None else f" at t={float(np.min(t)):.17g}"
    fix = "take the real part (numpy.real) if the imaginary part is round-off."
    if not returned:
        raise ValueError(f"{name} must be real; got complex values (e.g. {example}): {fix}")
    raise ValueError(f"{name}{_where(where)} returned complex values{at} (e.g. {example}); "
                     f"it must return real floats: {fix}")


def not_vectorized(name: str, err: BaseException, contract: str, fix: str) -> ValueError:
    """The error for a callable declared vectorized that failed on arrays (`err`).

    Parameters
    ----------
    name : str
        How to name the callable, e.g. ``"`gap` of constraint 'floor'"``.
    err : BaseException
        What calling it on arrays raised (e.g. math.sin's "only 0-dimensional arrays can be
        converted to Python scalars").
    contract : str
        What a vectorized one does, e.g. ``"accept an array x and return an array of the
        same shape"``.
    fix : str
        What to do instead, e.g. ``"pass vectorized=False"``.

    Returns
    -------
    ValueError
        To raise from `err`.
    """
    return ValueError(f"{name} is not vectorized: calling it on arrays raised "
                      f"{type(err).__name__}: {err}. It must {contract}: use numpy's functions "
                      f"(numpy.sin, not math.sin), or {fix}.")


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of the float array `a` is finite, cheaply and without warnings.

    A small array is summed as Python floats first (faster than a numpy reduction at that
    size): the sum is finite when every term is, unless it overflows, which numpy's test
    then decides.

    Parameters
    ----------
    a : ndarray of float

    Returns
    -------
    bool
    """
    if a.size <= 64 and math.isfinite(sum(a.ravel().tolist())):
        return True
    return bool(np.isfinite(a).all())


def check_scalar_output(raw, name: str, t: float) -> float:
    """The value a user's callback returned at time `t`, as a finite float.

    Parameters
    ----------
    raw : object
        What the callback returned.
    name : str
        How to name the callback in the message, e.g. ``"`function` of event 'apex'"``.
    t : float
        Time of the evaluation, for the message.

    Raises
    ------
    ValueError
        If `raw` is not a real scalar (a vector, a string, None, complex values) or is NaN or
        ±inf.
    """
    arr = None
    if raw is not None and not isinstance(raw, (str, bytes)) and not _is_bool(raw):
        arr = real_values(raw, name, t)
    if arr is None or arr.size != 1:
        got = f"shape {arr.shape}" if arr is not None and arr.size != 1 else _show(raw)
        raise ValueError(f"{name} must return a real scalar; got {got} at t={float(t):.17g}.")
    value = float(arr.reshape(()))
    if not math.isfinite(value):
        raise ValueError(f"{name} must return a finite value; got {value} at t={float(t):.17g}.")
    return value


def check_vector(x, name: str, n: int | None = None) -> np.ndarray:
    """`x` as a finite float array of shape (n,)."""
    if isinstance(x, (str, bytes)):
        raise ValueError(f"`{name}` must be an array of real numbers; got {_show(x)}.")
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be an array of real numbers; got {_show(x)}.") from None
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"`{name}` must have shape {want}; got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"`{name}` must be finite; got {arr[bad]} at index {bad}.")
    return arr


def check_span(span, name: str = "t_span") -> tuple[float, float]:
    """`span` as an increasing pair of finite floats (t0, t1) that floating point resolves.

    The span must hold at least ``SPAN_RESOLUTION`` (2²⁰) representable floats: near
    t = 1e16 consecutive floats are 2 apart, so (1e16, 1e16 + 10) cannot be simulated (an
    impact time could not even be represented); shift the time origin instead.

    Parameters
    ----------
    span : (float, float)
    name : str
        The argument's name, used in the message.

    Returns
    -------
    (float, float)

    Raises
    ------
    ValueError
        If `span` is not a pair of real numbers (bools and strings rejected), is not finite,
        not increasing, or too short for the floating-point spacing at its times.
    """
    if isinstance(span, (str, bytes)) or np.ndim(span) != 1 or len(span) != 2:
        raise ValueError(f"`{name}` must be a pair (t0, t1); got {_show(span)}.")
    t0, t1 = (check_real(x, name, "a pair of finite real numbers (t0, t1)") for x in span)
    if not t1 > t0:
        raise ValueError(f"`{name}` must be increasing (t0 < t1); got {_show(span)}.")
    spacing = np.spacing(max(abs(t0), abs(t1)))
    if (t1 - t0) < SPAN_RESOLUTION * spacing:
        raise ValueError(
            f"`{name}` = ({t0!r}, {t1!r}) is not resolved in floating point: consecutive "
            f"floats there are {spacing:.3g} apart, so the span holds only "
            f"{(t1 - t0) / spacing:.3g} of them (at least {SPAN_RESOLUTION} needed); shift "
            "the time origin.")
    return t0, t1
