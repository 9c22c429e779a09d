"""Compiled ensemble flights: the plain impacts of many members in one parallel numba kernel.

With the ``fast`` extra (numba) installed, :func:`~hybrid.simulate_ensemble` on its vectorized
path (:class:`~hybrid._ensemble._Vectorized`) hands the members of a one-constraint Newton
system whose callables compile to :func:`_members`, which runs each member (in parallel over
the members, ``numba.prange``) impact after impact with the numpy path's own detector:

* the same windows: after each impact a geometric head of 8 samples from where the surface
  has separated to 1000× the gaps' round-off, 1000 · 64ε(1 + max|qᵢ|)/ḟ₊, up to the step h,
  then the grid h, 2h, ..., 24h, then the windows h·(24 ... 48), h·(48 ... 72), ...; each
  window's gap and rate ġ = ∇f·(v + aτ − w) come from one call of the user's (vectorized)
  callables on the whole window, as in numpy;
* the same crossing test (:func:`hybrid._exact.interval_events`, interval by interval in
  time order): a sign change g > 0 → g ≤ 0 is refined by the secant steps of
  :func:`hybrid._compiled._refine` (safeguarded by the bracket's Illinois point) to a few
  ulp of the impact time;
* Newton's law in the metric of A, v⁺ = v − (1 + e) (∇f·(v − w)) / (∇fᵀA⁻¹∇f) A⁻¹∇f
  (:class:`~hybrid.Newton`, eq. (1.2) of the paper's §1).

A member ends in the kernel as it ends in numpy: ``ZENO`` when its surface does not separate
(ḟ₊ = 0, the first sample at or beyond h, or the first sample at round-off), ``COMPLETED`` when
no root comes before the end of the span. It is handed back to numpy, before its next flight,
at anything else: a possible dip of the Hermite interpolant (numpy tests it on the true gap),
ḟ₊ < 0, a non-finite value, a zero gradient or a non-finite velocity at the impact (numpy
raises the callable's error or ends it with FAILED). numpy then makes that member's next
impact (or ends it) and the kernel takes the member on again. A kernel that raises (numba
cannot type a callable on its windows, or a callable raises in it) leaves the ensemble, and
later ones with these callables, to numpy: each member's state is written back whole at its
end, so numpy goes on from where each one is.

Why its answers are the Python path's, case by case: ``docs/compiled-kernels.md``.

The callables are compiled as :mod:`hybrid._compiled` compiles them (plain functions or
partials of them, in the numpy that numba supports), and must give, on a window of S samples,
a gap of shape (S,) and a gradient and surface velocity of shape (n, S): that and their
values against Python's are checked once per ensemble, else the numpy path runs alone.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from . import _compiled
from ._compiled import CompiledConstraint, _gap_scale, _parabola_at, _refine
from ._exact import _dip_candidates, _dip_minimum_scalar

__all__ = ["compile_vectorized", "members"]

_EPS = float(np.finfo(float).eps)
#: (the _Vectorized constants: samples of the head and of a window)
_HEAD = 8
_WINDOW = 24
#: how a member left the kernel
MAX_IMPACTS, HANDED, COMPLETED, ZENO = 0, 1, 2, 3
#: the (gap, gradient, velocity) functions whose kernel has run in this process
_WARM: set = set()
#: one kernel launch at a time: numba's default threading layer (workqueue) aborts the process
#: on launches from two threads at once (an ensemble per thread of a dask worker)
_LAUNCH = threading.Lock()


def is_warm(c) -> bool:
    """Whether the ensemble kernel for the callables of constraint `c` is compiled here."""
    return _compiled.available() and _compiled._functions(c) in _WARM


def compile_vectorized(c, t: float, Q: np.ndarray) -> CompiledConstraint | None:
    """The compiled callables of vectorized constraint `c`, checked at (t, Q) (m, n), or None.

    None without numba, for callables that do not compile (:func:`hybrid._compiled.
    compile_constraint`, checked at the first state), or that on the m states give other
    shapes than (m,) for the gap and (n, m) for the gradient and velocity, or other values
    than the Python callables.
    """
    cc = _compiled.compile_constraint(c, t, Q[0])
    if cc is None:
        return None
    T = np.full(Q.shape[0], float(t))
    Qt = np.ascontiguousarray(Q.T)
    try:
        f = cc.gap(T, Qt, *cc.pg)
        g = cc.grad(T, Qt, *cc.pgr)
        w = cc.vel(T, Qt, *cc.pv)
    except Exception:  # numba's typing errors: not compilable for a window
        return None
    want = (np.shape(f) == T.shape, np.shape(g) == Qt.shape, np.shape(w) == Qt.shape)
    if not all(want):
        return None
    W0 = 0.0 if c.velocity is None else np.asarray(c.velocity(T, Qt), dtype=float)
    same = (np.allclose(f, np.asarray(c.gap(T, Qt), dtype=float), rtol=1e-13, atol=0)
            and np.allclose(g, np.asarray(c.gradient(T, Qt), dtype=float), rtol=1e-13, atol=0)
            and np.allclose(w, W0, rtol=1e-13, atol=0))
    return cc if same else None


def members(cc: CompiledConstraint, rows, state, settings, out) -> np.ndarray:
    """Run :func:`_members` on members `rows`; returns how each left the kernel (k,).

    The codes are `MAX_IMPACTS` (K impacts done), `HANDED` (back to numpy), `COMPLETED` and
    `ZENO` (ended as numpy ends a member).

    Parameters
    ----------
    cc : CompiledConstraint
    rows : ndarray of int, shape (k,)
        The members to advance.
    state : tuple of ndarray
        t (M,), q, v, a (M, n), ḟ₊ (M,), count (M,): every member's last impact, updated in
        place for `rows`.
    settings : tuple
        (A⁻¹, e, h, t_end, K).
    out : tuple of ndarray
        t (M, K), q, v⁻, v⁺ (M, K, n): the records, filled from each member's count on.
    """
    ended = np.zeros(rows.shape[0], dtype=np.int64)
    with _LAUNCH:
        _KERNEL[0](cc.gap, cc.pg, cc.grad, cc.pgr, cc.vel, cc.pv, rows, *state, *settings, *out,
                   ended)
    _WARM.add(cc.key)
    return ended


def _members(gap, pg, grad, pgr, vel, pv, rows, t, q, v, a, sep, count, Ainv, e, h, t_end, K,
             out_t, out_q, out_vm, out_vp, ended):
    """Every member of `rows` through :func:`_member`, in parallel."""
    for r in numba.prange(rows.shape[0]):
        ended[r] = _member(gap, pg, grad, pgr, vel, pv, rows[r], t, q, v, a, sep, count,
                            Ainv, e, h, t_end, K, out_t, out_q, out_vm, out_vp)


def _member(gap, pg, grad, pgr, vel, pv, i, t_a, q_a, v_a, a_a, sep_a, count_a,  # noqa: C901
            Ainv, e, h, t_end, K, out_t, out_q, out_vm, out_vp):
    """The plain impacts of member `i` from its last one; how it left (`members`' codes)."""
    n = q_a.shape[1]
    t, sep, k = t_a[i], sep_a[i], count_a[i]
    q, v, a = q_a[i].copy(), v_a[i].copy(), a_a[i]
    S = _HEAD + _WINDOW
    taus = np.empty(S)
    # contiguous windows of the callables: the first (S samples), the later ones (W + 1)
    Ts_first, Qs_first = np.empty(S), np.empty((n, S))
    Ts_later, Qs_later = np.empty(_WINDOW + 1), np.empty((n, _WINDOW + 1))
    G = np.empty(S)
    D = np.empty(S)
    N = np.empty(n)
    code = MAX_IMPACTS
    while k < K:
        qmax = 0.0
        for d in range(n):
            qmax = max(qmax, abs(q[d]))
        noise = 64 * _EPS * (1.0 + qmax)
        if sep < 0.0:
            code = HANDED  # numpy's first sample is then 1e-9 h
            break
        if not sep > 0.0 or not 1e3 * noise / sep < h:
            code = ZENO  # the surface does not separate (numpy: 1000 noise/ḟ₊ ≥ h)
            break
        first = 1e3 * noise / sep
        first = max(first, 1e-9 * h)
        ratio = (h / first) ** (1.0 / _HEAD)
        taus[0] = first
        for j in range(1, _HEAD):
            taus[j] = taus[j - 1] * ratio
        for j in range(_WINDOW):
            taus[_HEAD + j] = h * (j + 1)
        m, start, first_window = S, 0, True
        lo = hi = glo = ghi = a1 = b1 = math.nan
        found = False
        while True:
            Ts, Qs = (Ts_first, Qs_first) if first_window else (Ts_later, Qs_later)
            if not _sample(gap, pg, grad, pgr, vel, pv, t, q, v, a, taus, Ts, Qs, G, D):
                code = HANDED  # numpy raises the callable's error
                break
            if first_window and G[0] <= noise:
                code = ZENO  # the first sample at round-off
                break
            dip = False
            for j in range(m - 1):
                dt = taus[j + 1] - taus[j]
                x1, y1 = D[j] * dt, D[j + 1] * dt
                if G[j + 1] <= 0.0:
                    lo, hi, glo, ghi, a1, b1 = taus[j], taus[j + 1], G[j], G[j + 1], x1, y1
                    found = True
                    break
                if (_dip_candidates(G[j], G[j + 1], x1, y1)
                        and _dip_minimum_scalar(G[j], G[j + 1], x1, y1)[0]):
                    dip = True
                    break
            if found:
                break
            if dip:
                code = HANDED  # numpy tests the dip on the true gap
                break
            if taus[m - 1] >= t_end - t:
                code = COMPLETED
                break
            start += _WINDOW
            m, first_window = _WINDOW + 1, False
            for j in range(m):
                taus[j] = h * (start + j)
        if code != MAX_IMPACTS:
            break
        tau = _refine(gap, pg, _parabola_at, (q, v, a), N, t, lo, hi, glo, ghi, a1, b1,
                      _gap_scale(q))
        if t + tau > t_end:
            code = COMPLETED
            break
        T = t + tau
        Q = q + (v + 0.5 * a * tau) * tau
        Vm = v + a * tau
        gq = grad(T, Q, *pgr)
        wq = vel(T, Q, *pv)
        for d in range(n):
            s = 0.0
            for c in range(n):
                s += Ainv[d, c] * gq[c]
            N[d] = s
        norm2, fdot = 0.0, 0.0
        for d in range(n):
            norm2 += gq[d] * N[d]
            fdot += gq[d] * (Vm[d] - wq[d])
        if not norm2 > 0.0:
            code = HANDED  # a zero gradient: numpy ends it with FAILED
            break
        Vp = Vm - (1.0 + e) * fdot / norm2 * N
        new_sep = 0.0
        ok = True
        for d in range(n):
            new_sep += gq[d] * (Vp[d] - wq[d])
            ok = ok and math.isfinite(Vp[d])
        if not ok:
            code = HANDED  # numpy ends it with FAILED
            break
        out_t[i, k] = T
        for d in range(n):
            out_q[i, k, d] = Q[d]
            out_vm[i, k, d] = Vm[d]
            out_vp[i, k, d] = Vp[d]
        k += 1
        t, q, v, sep = T, Q, Vp, new_sep
    t_a[i], sep_a[i], count_a[i] = t, sep, k
    for d in range(n):
        q_a[i, d] = q[d]
        v_a[i, d] = v[d]
    return code


def _sample(gap, pg, grad, pgr, vel, pv, t, q, v, a, taus, Ts, Qs, G, D) -> bool:
    """Sample the gap g and its rate ġ = ∇f·(v + aτ − w) into G, D at the first m `taus`.

    m = len(Ts): one call of each callable for the samples together, on the contiguous work
    arrays Ts (m,) and Qs (n, m) (the layout the callables were checked with); False if a
    value is not finite.
    """
    n = q.shape[0]
    m = Ts.shape[0]
    for j in range(m):
        Ts[j] = t + taus[j]
        for d in range(n):
            Qs[d, j] = q[d] + (v[d] + 0.5 * a[d] * taus[j]) * taus[j]
    g = gap(Ts, Qs, *pg)
    gr = grad(Ts, Qs, *pgr)
    w = vel(Ts, Qs, *pv)
    ok = True
    for j in range(m):
        G[j] = g[j]
        s = 0.0
        for d in range(n):
            s += gr[d, j] * (v[d] + a[d] * taus[j] - w[d, j])
        D[j] = s
        ok = ok and math.isfinite(G[j]) and math.isfinite(s)
    return ok


numba: Any = None
#: the compiled kernel, built on first use (numba compiles lazily)
_KERNEL: list = []
if _compiled.available():
    import numba

    # the kernel calls the compiled copies of the detector's interval tests
    _dip_candidates = _compiled._dip_candidates  # noqa: F811
    _dip_minimum_scalar = _compiled._dip_minimum_scalar  # noqa: F811
    _sample = numba.njit(_sample)
    _member = numba.njit(_member)
    _KERNEL.append(numba.njit(parallel=True)(_members))
