"""Compiled exact flights: the plain stretches of an exact run in one numba kernel (optional).

With the ``fast`` extra (numba) installed, :class:`~hybrid._exact.ExactRun` hands the *plain*
stretches of a run — one constraint with a Newton law and no tangent, a constant mass matrix,
the constant acceleration of :class:`~hybrid.ParabolicFlow`, callables that numba compiles —
to :func:`_plain_flights`, which does there what the exact path does in Python, impact after
impact, with the same detector and the same numbers:

* the same windows (τ = 0, the geometric head from 1000 δ/ḟ₊ to h, the grid h, 2h, ...), the
  same crossing test (a sign change; an interval whose Hermite interpolant of (g, ġ) may
  dip below half its smaller end value is left to Python, which tests it on the true gap),
  then the windows h·(W ... 2W), h·(2W ... 3W), ..., the same secant refinement safeguarded
  by the bracket's Illinois point, to a few ulp;
* Newton's law in the metric of A, v⁺ = v − (1 + e) (∇f·(v − w)) / (∇fᵀA⁻¹∇f) A⁻¹∇f
  (:class:`~hybrid.Newton`, eq. (1.2) of the paper's §1);
* it stops *before* any flight that is not plain, leaving it to the Python exact path (and so
  to the engine): a slow approach (a graze), a slow or resting separation, a hop that would
  need the head to start beyond h, the first sample at round-off, a possible dip, an
  accumulating sequence about to be declared Zeno (it counts shrinking intervals exactly as
  :class:`~hybrid._engine._zeno.ZenoMonitor` does), the end of the span, `max_k` impacts.

The user's callables are compiled as they are: a plain function of (t, q) (or a
``functools.partial`` of one, with positional-or-keyword parameters after t and q) written in
the numpy that numba supports, for scalar t and q of shape (n,). Whatever does not compile,
or gives another value than the Python callable at the start, runs in Python.
"""

from __future__ import annotations

import functools
import inspect
import math
import types
from typing import Any

import numpy as np

from . import _exact

numba: Any
try:  # the optional `fast` extra
    import numba
except ImportError:  # pragma: no cover - exercised by the tests without numba
    numba = None

__all__ = ["CompiledConstraint", "available", "compile_constraint", "is_warm",
           "plain_flights"]

_EPS = float(np.finfo(float).eps)
#: compiled user functions by the Python function (None: does not compile)
_JIT: dict = {}
#: the (gap, gradient, velocity) functions whose kernel has run in this process
_WARM: set = set()


def available() -> bool:
    """Whether numba is installed (the ``fast`` extra)."""
    return numba is not None


def _split(fn, nargs: int):
    """(function, parameter tuple) of a plain function or a partial of one, else None.

    The parameters are the partial's keywords, in the order of the function's signature after
    its first `nargs` arguments (t, q); all must be positional-or-keyword numbers or arrays.
    """
    params: tuple = ()
    if isinstance(fn, functools.partial):
        if fn.args:
            return None
        func, keywords = fn.func, dict(fn.keywords)
    else:
        func, keywords = fn, {}
    if not inspect.isfunction(func):
        return None
    sig = list(inspect.signature(func).parameters.values())
    if len(sig) != nargs + len(keywords) or any(
            p.kind is not inspect.Parameter.POSITIONAL_OR_KEYWORD for p in sig):
        return None
    try:
        params = tuple(_typable(keywords[p.name]) for p in sig[nargs:])
    except (KeyError, TypeError):
        return None
    return func, params


def _typable(x):
    if isinstance(x, (bool, np.bool_)):
        raise TypeError
    if isinstance(x, (int, float, np.integer, np.floating)):
        return float(x)
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return np.ascontiguousarray(x)
    raise TypeError


def _functions(c) -> tuple:
    return tuple(getattr(fn, "func", fn) for fn in (
        c.gap, c.gradient, c.velocity if c.velocity is not None else _zero_velocity))


def is_warm(c) -> bool:
    """Whether the kernel for the callables of constraint `c` is compiled in this process."""
    return numba is not None and _functions(c) in _WARM


def _jit(func):
    if func not in _JIT:
        _JIT[func] = numba.njit(func) if numba is not None else None
    return _JIT[func]


class CompiledConstraint:
    """The compiled gap, gradient and surface velocity of one constraint, with parameters."""

    def __init__(self, gap, pg, grad, pgr, vel, pv):
        self.gap, self.pg, self.grad, self.pgr, self.vel, self.pv = gap, pg, grad, pgr, vel, pv
        self.key: tuple = ()


def _zero_velocity(t, q):
    return np.zeros_like(q)


def compile_constraint(c, t, q) -> CompiledConstraint | None:
    """The compiled callables of constraint `c`, checked against Python at (t, q), or None.

    None without numba, for callables that are not plain functions (or partials of them),
    that numba does not compile, or whose compiled values differ from the Python ones.
    """
    if numba is None:
        return None
    parts = []
    for fn in (c.gap, c.gradient, c.velocity if c.velocity is not None else _zero_velocity):
        split = _split(fn, 2)
        if split is None:
            return None
        parts.append((_jit(split[0]), split[1]))
    out = CompiledConstraint(*(x for part in parts for x in part))
    try:
        f = float(out.gap(t, q, *out.pg))
        g = np.asarray(out.grad(t, q, *out.pgr), dtype=float)
        w = np.asarray(out.vel(t, q, *out.pv), dtype=float)
    except Exception:  # numba's typing errors: not compilable as written
        return None
    ok = (math.isclose(f, c.gap_value(t, q), rel_tol=1e-13, abs_tol=1e-300)
          and g.shape == q.shape and np.allclose(g, c.gradient_value(t, q), rtol=1e-13, atol=0)
          and w.shape == q.shape and np.allclose(w, c.surface_velocity(t, q), rtol=1e-13,
                                                 atol=0))
    if ok:
        out.key = _functions(c)
    return out if ok else None


def plain_flights(cc: CompiledConstraint, state, settings, zeno, out):
    """Run :func:`_plain_flights` (see the module docstring); returns the impacts done.

    Parameters
    ----------
    cc : CompiledConstraint
    state : tuple
        (t, q, v, a, sep, floor): the post-impact state, the acceleration, ḟ₊ and the floor
        of the impact just made.
    settings : tuple
        (A, A⁻¹, e, h, t_end, max_k, time_scale, contact_vtol, zeno_impacts,
        zeno_speed_ratio, first_window).
    zeno : tuple
        (last_t, last_dt, run, run_speed) of the constraint's ZenoMonitor (NaN for None).
    out : tuple of ndarray
        t (K,), q, v⁻, v⁺ (K, n), P_n, ḟ₊, resolution (K,): filled up to the count returned.
    """
    k = _KERNEL[0](cc.gap, cc.pg, cc.grad, cc.pgr, cc.vel, cc.pv, *state, *settings, *zeno,
                   *out)
    _WARM.add(cc.key)
    return k


def _plain_flights(gap, pg, grad, pgr, vel, pv, t, q, v, a, sep, floor,  # noqa: C901
                   A, Ainv, e, h, t_end, max_k, time_scale, contact_vtol, zeno_impacts,
                   zeno_ratio, window, z_last_t, z_last_dt, z_run, z_run_speed, out_t, out_q,
                   out_vm, out_vp, out_pn, out_sep, out_res):
    """Plain exact flights from a post-impact state: the number of impacts done (≤ max_k)."""
    S = window.shape[0]
    n = q.shape[0]
    head = 8
    W = S - head - 1  # the grid samples of a window (later windows: W + 1 samples from W h)
    taus = window.copy()
    G = np.empty(S)
    D = np.empty(S)
    q = q.copy()
    v = v.copy()
    qs = np.empty(n)
    zeno = np.array([z_last_t, z_last_dt, float(z_run), z_run_speed])
    k = 0
    while k < max_k:
        first = 1e3 * floor / sep
        if not first < h:
            return k
        first = max(first, 1e-9 * h)
        for j in range(head):
            taus[1 + j] = first * (h / first) ** (j / head)
        for j in range(head + 1, S):
            taus[j] = window[j]
        first_window = True
        m = S
        base = 0
        tau_hit = -1.0
        while tau_hit < 0.0:
            # sample by sample, each interval tested as soon as both its ends are known
            j0 = 1 if first_window else 0
            for j in range(m):
                tau = taus[j]
                for i in range(n):
                    qs[i] = q[i] + v[i] * tau + 0.5 * a[i] * (tau * tau)
                G[j] = gap(t + tau, qs, *pg)
                gr = grad(t + tau, qs, *pgr)
                w = vel(t + tau, qs, *pv)
                d = 0.0
                for i in range(n):
                    d += gr[i] * (v[i] + a[i] * tau - w[i])
                D[j] = d
                if not (math.isfinite(G[j]) and math.isfinite(D[j])):
                    return k  # Python raises the callable's error
                if first_window and j == 1 and G[1] <= floor:
                    return k  # the first sample still at round-off
                if j <= j0:
                    continue
                lo, hi = taus[j - 1], taus[j]
                gl, gr_ = G[j - 1], G[j]
                dt = hi - lo
                a1, b1 = D[j - 1] * dt, D[j] * dt
                if gr_ <= 0.0:
                    tau_hit = _refine(gap, pg, _parabola_at, (q, v, a), qs, t, lo, hi, gl,
                                      gr_, a1, b1, _gap_scale(q))
                    break
                if _dip_candidates(gl, gr_, a1, b1) and _dip_minimum_scalar(gl, gr_, a1, b1)[0]:
                    return k  # a possible dip: Python tests it on the true gap
            if tau_hit < 0.0:
                if taus[m - 1] >= t_end - t:
                    return k  # the end of the span: Python's last flight
                base += W  # the next window: h·(base ... base + W), as in Python
                m = W + 1
                for j in range(m):
                    taus[j] = h * (base + j)
                first_window = False
        if t + tau_hit > t_end:
            return k
        T = t + tau_hit
        Q = q + v * tau_hit + 0.5 * a * (tau_hit * tau_hit)
        Vm = v + a * tau_hit
        gr = grad(T, Q, *pgr)
        w = vel(T, Q, *pv)
        ok, Vp, pn, sep_new, floor_new, resolution = _plain_impact(
            T, Q, Vm, gr, w, a, A, Ainv, e, time_scale, contact_vtol, zeno_impacts, zeno_ratio,
            zeno)
        if not ok:
            return k
        out_t[k] = T
        for i in range(n):
            out_q[k, i] = Q[i]
            out_vm[k, i] = Vm[i]
            out_vp[k, i] = Vp[i]
        out_pn[k] = pn
        out_sep[k] = sep_new
        out_res[k] = resolution
        k += 1
        t, q, v, sep, floor = T, Q, Vp, sep_new, floor_new
    return k


def _plain_impact(T, Q, Vm, gr, w, a, A, Ainv, e, time_scale, contact_vtol, zeno_impacts,
                  zeno_ratio, zeno):
    """Newton's impact at (T, Q, Vm) if it is a plain one, as the engine would see it.

    Plain: an approach faster than the engine's grazing test (−ḟ > 10⁻³ × the speed scale
    |N|(|v − w| + |w|) + |∇f·a| T of :func:`hybrid._exact.speed_scale`), a separation faster
    than 2 max(10⁻³, contact_vtol) × that scale (not resting, captured, or a hop below
    round-off), and not the impact at which the constraint's
    :class:`~hybrid._engine._zeno.ZenoMonitor` (its state `zeno` = (last t, last Δt, run,
    run speed), NaN for None) would declare an accumulation; then the monitor's update is
    made in `zeno`. Newton's law in the metric of A (:class:`~hybrid.Newton`, eq. (1.2)):
    v⁺ = v⁻ − (1 + e) (∇f·(v⁻ − w)) / (∇fᵀA⁻¹∇f) A⁻¹∇f.

    Returns
    -------
    (plain, v⁺, P_n, ḟ₊, the gap's floor after it, the impact's time resolution)
    """
    N = Ainv @ gr
    norm2 = _dot(gr, N)
    if not norm2 > 0.0:
        return False, Vm, 0.0, 0.0, 0.0, 0.0
    vrel = Vm - w
    fdot = _dot(gr, vrel)
    acc_n = _dot(gr, a)
    nN = math.sqrt(norm2)
    scale = nN * (math.sqrt(max(_dot(vrel, A @ vrel), 0.0))
                  + math.sqrt(max(_dot(w, A @ w), 0.0))) + abs(acc_n) * time_scale
    if -fdot <= 1e-3 * scale:
        return False, Vm, 0.0, 0.0, 0.0, 0.0  # a slow approach: the engine's grazing test
    Vp = Vm - (1.0 + e) * fdot / norm2 * N
    sep_new = _dot(gr, Vp - w)
    if sep_new <= 2.0 * max(1e-3, contact_vtol) * scale:
        # slow separation: resting, captured, or a hop below round-off
        return False, Vm, 0.0, 0.0, 0.0, 0.0
    floor_new = 64 * _EPS * math.sqrt(_dot(gr, gr)) * (
        1.0 + math.sqrt(_dot(Q, Q)) + abs(T) * math.sqrt(_dot(w, w)))
    resolution = floor_new / -fdot
    # ZenoMonitor.update, without its side effects: an impact at which it would declare
    # an accumulation is left to Python (which feeds the monitor every impact made here)
    z_last_t, z_last_dt, z_run, z_run_speed = zeno[0], zeno[1], zeno[2], zeno[3]
    run, run_speed = z_run, z_run_speed
    if math.isnan(z_last_t):
        run_speed = sep_new
    else:
        dt_imp = T - z_last_t
        if not math.isnan(z_last_dt) and dt_imp < z_last_dt + 2.0 * resolution:
            run = z_run + 1.0
        else:
            run, run_speed = 0.0, sep_new
        if run >= zeno_impacts and sep_new <= zeno_ratio * run_speed:
            return False, Vm, 0.0, 0.0, 0.0, 0.0
        zeno[1] = dt_imp
    zeno[0] = T
    zeno[2], zeno[3] = run, run_speed
    return True, Vp, _dot(gr, Vp - Vm) / norm2, sep_new, floor_new, resolution


def _refine(gap, pg, at, pargs, qs, t, lo, hi, glo, ghi, a1, b1, ftol):  # noqa: C901
    """The secant refinement of ``ExactRun._refine``, from the Hermite root.

    The gap is g(τ) = gap(t + τ, q(τ)), the configuration q(τ) filled in by
    ``at(τ, qs, *pargs)`` into the work array `qs` (:func:`_parabola_at` for an exact flight,
    a dense output for a numeric step); `ftol` is the gap's round-off, 4ε(1 + max|qᵢ|) of the
    flight's start.
    """
    if ghi == 0.0:
        return hi
    u, slope = _hermite_root_scalar(glo, ghi, a1, b1)
    width = hi - lo
    x = lo + u * width
    slope = slope / width
    blo, bhi, flo, fhi, side = lo, hi, glo, ghi, 0
    if not blo < x < bhi:
        x = _secant(blo, bhi, flo, fhi)
    x_prev, g_prev = math.nan, math.nan
    t_abs = abs(t)
    for _ in range(100):
        at(x, qs, *pargs)
        g = gap(t + x, qs, *pg)
        if g == 0.0:
            return x
        if (g < 0.0) == (flo < 0.0):
            blo, flo = x, g
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            bhi, fhi = x, g
            if side == 1:
                flo *= 0.5
            side = 1
        if g != g_prev and x != x_prev and not math.isnan(x_prev):
            slope = (g - g_prev) / (x - x_prev)
        xtol = 4 * _EPS * (t_abs + bhi)
        step = g / slope if slope != 0.0 else math.inf
        if abs(step) <= xtol or (abs(step) <= 1e3 * xtol and abs(g) <= ftol):
            return x
        if bhi - blo <= xtol:
            return bhi
        x_prev, g_prev = x, g
        x = x - step
        if not blo < x < bhi:
            x = _secant(blo, bhi, flo, fhi)
    return bhi


def _parabola_at(tau, out, q, v, a):
    """Q + vτ + aτ²/2 into `out` (the configuration along an exact flight)."""
    for i in range(q.shape[0]):
        out[i] = q[i] + v[i] * tau + 0.5 * a[i] * (tau * tau)


def _gap_scale(q) -> float:
    """The gap's round-off scale for the refinement: 4ε(1 + max|qᵢ|)."""
    qmax = 0.0
    for i in range(q.shape[0]):
        qmax = max(qmax, abs(q[i]))
    return 4 * _EPS * (1.0 + qmax)


def _dot(x, y):
    """x·y of two vectors, as a loop (numba's np.dot calls BLAS: slow for small n)."""
    out = 0.0
    for i in range(x.shape[0]):
        out += x[i] * y[i]
    return out


def _secant(lo, hi, flo, fhi):
    """IllinoisBracket.secant: the regula falsi point, the midpoint when not inside."""
    if fhi != flo:
        s = lo - flo * (hi - lo) / (fhi - flo)
        if lo < s < hi:
            return s
    return 0.5 * (lo + hi)


def _jit_copy(fn, **jitted):
    """`fn` compiled by numba, the globals named in `jitted` replaced by compiled ones.

    The interval tests of :mod:`hybrid._exact` are plain Python (that module does not import
    numba); the kernel compiles the very same functions, with their helpers compiled too.
    """
    namespace = dict(fn.__globals__)
    namespace.update(jitted)
    return numba.njit(types.FunctionType(fn.__code__, namespace, fn.__name__,
                                         fn.__defaults__, fn.__closure__))


#: the compiled kernel, built on first use (numba compiles lazily)
_KERNEL: list = []
if numba is not None:
    _coefficients = numba.njit(_exact._hermite_coefficients)
    _hermite_root_scalar = _jit_copy(_exact._hermite_root_scalar,
                                     _hermite_coefficients=_coefficients)
    _dip_minimum_scalar = _jit_copy(_exact._dip_minimum_scalar,
                                    _hermite_coefficients=_coefficients)
    _dip_candidates = _jit_copy(_exact._dip_candidates)
    _dot = numba.njit(_dot)
    _plain_impact = numba.njit(_plain_impact)
    _secant = numba.njit(_secant)
    _parabola_at = numba.njit(_parabola_at)
    _gap_scale = numba.njit(_gap_scale)
    _refine = numba.njit(_refine)
    _KERNEL.append(numba.njit(_plain_flights))
