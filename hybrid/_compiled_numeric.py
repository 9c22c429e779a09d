"""Compiled numeric flights: the plain stretches of a numeric run in one numba kernel (optional).

With the ``fast`` extra (numba) installed, :func:`~hybrid.simulate` with a
:class:`~hybrid.NumericFlow` of method ``"DOP853"`` or ``"RK45"`` (the default flow) on a
system with a constant mass matrix and one constraint with Newton's law whose callables and
force numba compiles runs as :class:`~hybrid._numeric_run.NumericRun`: the engine, and once
the run has made its `COMPILE_AFTER` impacts (or the kernel is compiled already), the *plain*
stretches in
:func:`_flights`, which integrates the free flights with the same Runge–Kutta method and the
same error control as scipy's solver:

* the tableaus of :mod:`hybrid._rk_tableaus` (scipy's), scipy's step-size controller
  (safety 0.9, factors in [0.2, 10], exponent −1/(p̂ + 1) of the error estimator's order p̂,
  a rejected step never grows the next), the same RMS error norm of the error estimate over
  atol + rtol max(|y|, |y_new|) (for DOP853 the combined 5th/3rd-order estimate), steps no
  longer than `max_step` and clipped at the end of `t_span`; the first step after an impact
  is as long as the step that held it, as the engine's;
* the crossing detector of the exact flights (:mod:`hybrid._exact`) on each step's dense
  output (the solver's own: DOP853's 7th-order interpolant from three extra stages, RK45's
  4th-order one): g and ġ = ∇f·(v − w) sampled at a geometric head after each impact (from
  where the surface has separated to 1000× its round-off floor, up to the sampling step h)
  and on the grid h, 2h, ... (h = :func:`hybrid._exact.sampling_step`) and at every step's
  end; a sign change is refined on the dense output by the secant steps of
  :func:`hybrid._compiled._refine`;
* Newton's law in the metric of A and the engine's tests of a plain impact
  (:func:`hybrid._compiled._plain_impact`).

Anything else goes back to the engine *before* the flight that is not plain, which it flies
again from the last impact: an interval where the Hermite interpolant of (g, ġ) may dip
between samples, a first sample at round-off or a surface that hardly separates, a non-finite
value, a step the controller cannot take, a slow approach (a graze), a slow separation, an
accumulation the Zeno monitor would declare, the last flight of the span.

The impacts are those of the stepped engine to the tolerance (the same method, steps and
tolerance; impacts located on the dense output as the engine locates them); the records are
the engine's (both sides of each impact, each step's end, one Chebyshev piece of the dense
output per step, exact for the interpolant's polynomial).

Why its answers are the Python path's, case by case: ``docs/compiled-kernels.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _compiled, _rk_tableaus
from ._compiled import _dip_candidates, _dip_minimum_scalar, _gap_scale, _plain_impact, _refine

__all__ = ["DOP853", "RK45", "compile_force", "flights", "tableau"]

_EPS = float(np.finfo(float).eps)
#: the methods (numba's integers)
DOP853, RK45 = 0, 1
#: scipy's step-size controller
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
#: samples of the geometric head after an impact
_HEAD = 8
#: how the kernel stopped
MAX_IMPACTS, HANDED, FULL, END = 0, 1, 2, 3
#: the relative step of the 4th-order differences of γ (hybrid._system.directional_rate)
_H5 = _EPS ** 0.2


def tableau(method: str) -> tuple:
    """(method id, A, B, C, E, E3, A_extra, C_extra, dense matrix, error exponent, stages+1).

    For RK45 the unused DOP853-only entries are empty arrays of the right rank.
    """
    T = _rk_tableaus
    if method == "DOP853":
        return (DOP853, T.DOP853_A, T.DOP853_B, T.DOP853_C, T.DOP853_E5, T.DOP853_E3,
                T.DOP853_A_EXTRA, T.DOP853_C_EXTRA, T.DOP853_D, -1.0 / 8.0)
    if method == "RK45":
        return (RK45, T.RK45_A, T.RK45_B, T.RK45_C, T.RK45_E, np.zeros(0), np.zeros((0, 0)),
                np.zeros(0), T.RK45_P, -1.0 / 5.0)
    raise ValueError(f"`method` must be 'DOP853' or 'RK45' for the compiled flights; got "
                     f"{method!r}.")


def compile_force(system, t: float, q: np.ndarray, v: np.ndarray):
    """(compiled force, parameters) of `system`, checked against Python at (t, q, v), or None.

    The force must be a plain function of (t, q, v) or a partial of one
    (:func:`hybrid._compiled._split`) giving the system's generalized force.
    """
    if not _compiled.available():
        return None
    split = _compiled._split(system.force, 3)
    if split is None:
        return None
    fn = _compiled._jit(split[0])
    try:
        F = np.asarray(fn(t, q, v, *split[1]), dtype=float)
    except Exception:  # numba's typing errors: not compilable as written
        return None
    ok = F.shape == q.shape and np.allclose(F, system.generalized_force(t, q, v), rtol=1e-13,
                                            atol=0)
    return (fn, split[1]) if ok else None


def flights(force, pf, cc, method, state, settings, zeno, out, steps):
    """Run :func:`_flights` (see the module docstring); returns (stop code, impacts, steps).

    Parameters
    ----------
    force, pf : the compiled force and its parameters (:func:`compile_force`)
    cc : CompiledConstraint
    method : str
        "DOP853" or "RK45".
    state : tuple
        (t, q, v, h_abs, ḟ₊, floor): the post-impact state, the next step's size, ḟ₊ and the
        gap's floor of the impact just made.
    settings : tuple
        (A, A⁻¹, e, rtol, atol, max_step, h, t_end, max_k, time_scale, contact_vtol,
        zeno_impacts, zeno_speed_ratio).
    zeno : ndarray, shape (4,)
        (last t, last Δt, run, run speed) of the constraint's ZenoMonitor (NaN for None),
        updated in place.
    out : tuple of ndarray
        Impacts: t (K,), q, v⁻, v⁺ (K, n), P_n, ḟ₊, resolution, the index of the flight's last
        step + 1 (K,).
    steps : tuple of ndarray
        Steps: t_old, h, t (S,), y_old, y (S, 2n), dense coefficients (S, 7, 2n); and
        `last`, shape (1,): the size the last step proposed (out).
    """
    k_out = np.zeros(2, dtype=np.int64)
    code = _KERNEL[0](force, pf, cc.gap, cc.pg, cc.grad, cc.pgr, cc.vel, cc.pv,
                      *tableau(method), *state, *settings, zeno, *out, *steps, k_out)
    return int(code), int(k_out[0]), int(k_out[1])


def _dense_nodes(method, x, y0, h, C):
    """The dense outputs of steps (y0 (S, m), h (S,), C (S, 7, m)) at x (p,): (S, p, m)."""
    S, m = y0.shape
    out = np.empty((S, x.shape[0], m))
    for s in range(S):
        for j in range(x.shape[0]):
            _dense_eval(method, x[j], y0[s], h[s], C[s], out[s, j], m)
    return out


# -- the kernel --------------------------------------------------------------------------------

def _field(force, pf, Ainv, t, y, out):
    """y′ = (v, A⁻¹F(t, q, v)) into `out`."""
    n = Ainv.shape[0]
    F = force(t, y[:n], y[n:], *pf)
    for i in range(n):
        out[i] = y[n + i]
        s = 0.0
        for j in range(n):
            s += Ainv[i, j] * F[j]
        out[n + i] = s


def _stage(force, pf, Ainv, t, y, h, K, coef, s, c, work):
    """K[s] = f(t + c h, y + h Σ_{j<s} coef[j] K[j])."""
    m = y.shape[0]
    for i in range(m):
        acc = 0.0
        for j in range(s):
            acc += coef[j] * K[j, i]
        work[i] = y[i] + h * acc
    _field(force, pf, Ainv, t + c * h, work, K[s])


def _rk_step(force, pf, Ainv, method, TA, TB, TC, TE, TE3, t, y, f, h, K, y_new, rtol, atol,
             work):
    """One Runge–Kutta step of size h from (t, y), f = y′(t): the error norm.

    Fills y_new and K (the stages, and f(t + h, y_new) as the last row); the norm is that
    of scipy's ``_estimate_error_norm`` (DOP853's combined 5th/3rd-order estimate).
    """
    stages = TB.shape[0]
    m = y.shape[0]
    for i in range(m):
        K[0, i] = f[i]
    for s in range(1, stages):
        _stage(force, pf, Ainv, t, y, h, K, TA[s], s, TC[s], work)
    for i in range(m):
        acc = 0.0
        for j in range(stages):
            acc += TB[j] * K[j, i]
        y_new[i] = y[i] + h * acc
    _field(force, pf, Ainv, t + h, y_new, K[stages])
    e5, e3 = 0.0, 0.0
    for i in range(m):
        scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        a5, a3 = 0.0, 0.0
        for j in range(stages + 1):
            a5 += K[j, i] * TE[j]
            if method == DOP853:
                a3 += K[j, i] * TE3[j]
        if method == DOP853:
            e5 += (a5 / scale) ** 2
            e3 += (a3 / scale) ** 2
        else:
            e5 += (a5 * h / scale) ** 2
    if method == DOP853:
        if e5 == 0.0 and e3 == 0.0:
            return 0.0
        return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * m)
    return math.sqrt(e5 / m)


def _dense(force, pf, Ainv, method, TAX, TCX, TD, t, y, y_new, f_new, h, K, F, work):
    """The step's dense output coefficients into F (7, 2n) (scipy's, method by method)."""
    m = y.shape[0]
    if method == DOP853:
        stages = 12
        for s in range(3):
            _stage(force, pf, Ainv, t, y, h, K, TAX[s], stages + 1 + s, TCX[s], work)
        for i in range(m):
            dy = y_new[i] - y[i]
            F[0, i] = dy
            F[1, i] = h * K[0, i] - dy
            F[2, i] = 2.0 * dy - h * (f_new[i] + K[0, i])
            for r in range(4):
                acc = 0.0
                for j in range(16):
                    acc += TD[r, j] * K[j, i]
                F[3 + r, i] = h * acc
    else:  # RK45: Q = Kᵀ P, y(x) = y_old + h Q (x, x², x³, x⁴)
        for i in range(m):
            for r in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * TD[j, r]
                F[r, i] = acc
            for r in range(4, 7):
                F[r, i] = 0.0


def _dense_eval(method, x, y_old, h, F, out, m):
    """The dense output at x = (t − t_old)/h into out[:m] (its first m components)."""
    for i in range(m):
        if method == DOP853:  # Σ in scipy's nested form, x and 1 − x alternating
            acc = 0.0
            for r in range(6, -1, -1):
                acc += F[r, i]
                acc *= x if (6 - r) % 2 == 0 else 1.0 - x
            out[i] = acc + y_old[i]
        else:
            acc = 0.0
            for r in range(3, -1, -1):
                acc = (acc + F[r, i]) * x
            out[i] = y_old[i] + h * acc


def _dense_position(tau, out, method, off, h, y_old, F):
    """The configuration at flight time τ on a step starting at flight time `off`."""
    _dense_eval(method, (tau - off) / h, y_old, h, F, out, out.shape[0])


def _restart_step(grad, pgr, vel, pv, t, y, f, sep, h, time_scale, qs):
    """The engine's first step after an impact (``Run._first_step``).

    The last step `h`, at most an eighth of the predicted flight 2ḟ₊/|f̈|, f̈ = ∇f·q̈ + γ.

    γ = d/ds ∇f(t + s, q + s v)·(v − w(t + s, q + s v)) at s = 0 by the 4th-order central
    differences of :func:`hybrid._system.directional_rate` (step ε^(1/5) T).
    """
    n = qs.shape[0]
    step = _H5 * time_scale
    phi = np.empty(4)
    for j, s in enumerate((step, -step, 2 * step, -2 * step)):
        for i in range(n):
            qs[i] = y[i] + s * y[n + i]
        gr = grad(t + s, qs, *pgr)
        w = vel(t + s, qs, *pv)
        acc = 0.0
        for i in range(n):
            acc += gr[i] * (y[n + i] - w[i])
        phi[j] = acc
    gamma = (8.0 * (phi[0] - phi[1]) - (phi[2] - phi[3])) / (12.0 * step)
    for i in range(n):
        qs[i] = y[i]
    gr = grad(t, qs, *pgr)
    a_n = gamma
    for i in range(n):
        a_n += gr[i] * f[n + i]
    if sep > 0.0 and a_n < 0.0:
        return min(h, 0.25 * sep / -a_n)
    return h


def _gap_and_rate(gap, pg, grad, pgr, vel, pv, T, ys, qs):
    """The gap g and its rate ġ = ∇f·(v − w) at time T and state ys = (q, v) (qs: work)."""
    n = qs.shape[0]
    for i in range(n):
        qs[i] = ys[i]
    g = gap(T, qs, *pg)
    gr = grad(T, qs, *pgr)
    w = vel(T, qs, *pv)
    d = 0.0
    for i in range(n):
        d += gr[i] * (ys[n + i] - w[i])
    return g, d


def _corrected_root(force, pf, gap, pg, grad, pgr, vel, pv, Ainv, method, TA, TB, TC, TE,
                    TE3, ta, ya, fa, T, lo, hi, K, ys, rtol, atol, work, qs):
    """The root T of the gap along the method's step from (ta, ya), the state there in `ys`.

    From the root `T` on the dense output, two Newton corrections T − g/ġ with g and ġ on
    the state that one step of the method from `ta` to T gives (each kept when ġ < 0 and it
    stays in the bracket (lo, hi]), then that state at the final T, with the stages of that
    step in K (its own dense output is the record's last piece).
    """
    for _ in range(2):
        _rk_step(force, pf, Ainv, method, TA, TB, TC, TE, TE3, ta, ya, fa, T - ta, K, ys,
                 rtol, atol, work)
        g, d = _gap_and_rate(gap, pg, grad, pgr, vel, pv, T, ys, qs)
        if not (d < 0.0 and math.isfinite(g)) or g == 0.0:
            break
        T_new = T - g / d
        if not lo < T_new <= hi:
            break
        T = T_new
    _rk_step(force, pf, Ainv, method, TA, TB, TC, TE, TE3, ta, ya, fa, T - ta, K, ys, rtol,
             atol, work)
    return T


def _flights(force, pf, gap, pg, grad, pgr, vel, pv,  # noqa: C901 (one numba loop)
             method, TA, TB, TC, TE, TE3, TAX, TCX, TD, exponent,
             t, q, v, h_abs, sep, floor,
             A, Ainv, e, rtol, atol, max_step, hs, t_end, max_k, time_scale, contact_vtol,
             zeno_impacts, zeno_ratio, zeno,
             out_t, out_q, out_vm, out_vp, out_pn, out_sep, out_res, out_step,
             st_a, st_h, st_b, st_y0, st_y1, st_c, st_last, k_out):
    """Plain numeric flights from a post-impact state (module docstring); the stop code."""
    n = q.shape[0]
    m = 2 * n
    cap = st_a.shape[0]
    stages = TB.shape[0]
    K = np.empty((stages + 1 + (3 if method == DOP853 else 0), m))
    y = np.empty(m)
    y[:n], y[n:] = q, v
    f = np.empty(m)
    _field(force, pf, Ainv, t, y, f)
    ya, fa = y.copy(), f.copy()
    y_new = np.empty(m)
    f_new = np.empty(m)
    ys = np.empty(m)
    work = np.empty(m)
    qs = np.empty(n)
    acc = np.empty(n)
    k, ns = 0, 0
    code = MAX_IMPACTS
    h_start = h_abs
    while k < max_k:
        if not sep > 0.0:
            code = HANDED  # the surface does not separate (a plastic impact's lift-off)
            break
        first = 1e3 * floor / sep
        if not first < hs:
            code = HANDED  # the surface just hit hardly separates: chattering, contact
            break
        first = max(first, 1e-9 * hs)
        ratio = (hs / first) ** (1.0 / _HEAD)
        js = 0
        next_tau = first
        ns_flight = ns
        h_abs = _restart_step(grad, pgr, vel, pv, t, y, f, sep, h_start, time_scale, qs)
        ta = t
        for i in range(m):
            ya[i], fa[i] = y[i], f[i]
        have_prev = False
        tau_p, g_p, d_p = 0.0, 0.0, 0.0
        tau_hit = -1.0
        step = -1
        while tau_hit < 0.0 and code == MAX_IMPACTS:
            if ns == cap:
                code = FULL
                break
            # one accepted step of scipy's controller from (ta, ya)
            min_step = 10 * abs(np.nextafter(ta, np.inf) - ta)
            h_abs = min(h_abs, max_step)
            if h_abs < min_step:
                h_abs = min_step
            rejected = False
            while True:
                if h_abs < min_step:
                    code = HANDED  # the engine reports the solver's failure
                    break
                tb = ta + h_abs
                if tb > t_end:
                    tb = t_end
                hh = tb - ta
                h_abs = abs(hh)
                err = _rk_step(force, pf, Ainv, method, TA, TB, TC, TE, TE3, ta, ya, fa, hh, K,
                               y_new, rtol, atol, work)
                if not math.isfinite(err):
                    code = HANDED
                    break
                if err < 1.0:
                    factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR,
                                                                 _SAFETY * err ** exponent)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    break
                h_abs *= max(_MIN_FACTOR, _SAFETY * err ** exponent)
                rejected = True
            if code != MAX_IMPACTS:
                break
            for i in range(m):
                f_new[i] = K[stages, i]
            _dense(force, pf, Ainv, method, TAX, TCX, TD, ta, ya, y_new, f_new, hh, K, st_c[ns],
                   work)
            st_a[ns], st_h[ns], st_b[ns] = ta, hh, tb
            st_y0[ns], st_y1[ns] = ya, y_new
            step = ns
            ns += 1
            # the samples in (ta, tb), then tb itself
            off = ta - t
            while True:
                at_end = not t + next_tau < tb
                tau = tb - t if at_end else next_tau
                if tau >= first:
                    if at_end:
                        for i in range(m):
                            ys[i] = y_new[i]
                    else:
                        _dense_eval(method, (tau - off) / hh, ya, hh, st_c[step], ys, m)
                    g, d = _gap_and_rate(gap, pg, grad, pgr, vel, pv, t + tau, ys, qs)
                    if not (math.isfinite(g) and math.isfinite(d)):
                        code = HANDED  # the engine raises the callable's error
                        break
                    if not have_prev:
                        if g <= floor:
                            code = HANDED  # the first sample still at round-off
                            break
                        have_prev = True
                    else:
                        dt = tau - tau_p
                        a1, b1 = d_p * dt, d * dt
                        if g <= 0.0:
                            tau_hit = _refine(gap, pg, _dense_position,
                                              (method, off, hh, ya, st_c[step]), qs, t, tau_p,
                                              tau, g_p, g, a1, b1, _gap_scale(y[:n]))
                            break
                        if _dip_candidates(g_p, g, a1, b1) and _dip_minimum_scalar(
                                g_p, g, a1, b1)[0]:
                            code = HANDED  # a possible dip: the engine tests it
                            break
                    tau_p, g_p, d_p = tau, g, d
                if at_end:
                    break
                js += 1
                next_tau = first * ratio ** js if js < _HEAD else hs * (js - _HEAD + 1)
            if tau_hit >= 0.0 or code != MAX_IMPACTS:
                break
            if tb >= t_end:
                code = END  # the last flight of the span: the engine's
                break
            ta = tb
            for i in range(m):
                ya[i], fa[i] = y_new[i], f_new[i]
        if code != MAX_IMPACTS:
            ns = ns_flight
            break
        # the impact: located on the dense output, then corrected on a step of the method
        # from the step's start (whose error is below the interpolant's)
        T = _corrected_root(force, pf, gap, pg, grad, pgr, vel, pv, Ainv, method, TA, TB, TC,
                            TE, TE3, ta, ya, fa, t + tau_hit, t + tau_p, t + tau, K, ys, rtol,
                            atol, work, qs)
        # the step is recorded as the method's step from ta to the impact: its dense output
        # ends on the recorded pre-impact state
        h_full = st_h[step]
        for i in range(m):
            f_new[i] = K[stages, i]
        _dense(force, pf, Ainv, method, TAX, TCX, TD, ta, ya, ys, f_new, T - ta, K, st_c[step],
               work)
        st_h[step], st_b[step] = T - ta, T
        st_y1[step] = ys
        Q = ys[:n].copy()
        Vm = ys[n:].copy()
        gr = grad(T, Q, *pgr)
        w = vel(T, Q, *pv)
        _field(force, pf, Ainv, T, ys, work)
        for i in range(n):
            acc[i] = work[n + i]
        ok, Vp, pn, sep_new, floor_new, resolution = _plain_impact(
            T, Q, Vm, gr, w, acc, A, Ainv, e, time_scale, contact_vtol, zeno_impacts, zeno_ratio,
            zeno)
        if not ok:
            ns = ns_flight
            code = HANDED
            break
        out_t[k] = T
        for i in range(n):
            out_q[k, i] = Q[i]
            out_vm[k, i] = Vm[i]
            out_vp[k, i] = Vp[i]
        out_pn[k], out_sep[k], out_res[k], out_step[k] = pn, sep_new, resolution, ns
        k += 1
        t, sep, floor = T, sep_new, floor_new
        y[:n], y[n:] = Q, Vp
        _field(force, pf, Ainv, t, y, f)
        h_start = h_full  # the engine's restart: the length of the step that held it
    k_out[0], k_out[1] = k, ns
    st_last[0] = h_start
    return code


numba: Any = None
#: the compiled kernel, built on first use (numba compiles lazily)
_KERNEL: list = []
if _compiled.available():
    import numba

    _field = numba.njit(_field)
    _stage = numba.njit(_stage)
    _rk_step = numba.njit(_rk_step)
    _dense = numba.njit(_dense)
    _dense_eval = numba.njit(_dense_eval)
    _dense_position = numba.njit(_dense_position)
    _dense_nodes = numba.njit(_dense_nodes)
    _corrected_root = numba.njit(_corrected_root)
    _restart_step = numba.njit(_restart_step)
    _gap_and_rate = numba.njit(_gap_and_rate)
    _KERNEL.append(numba.njit(_flights))
