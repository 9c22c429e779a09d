"""Compliant Kelvin–Voigt contact (paper eqs. 2.3–2.5), smooth or on an explicit micro-relief.

For f < 0 the generalized contact force is Q* = −(M² f + 2kM ḟ) ∇f (2.3). With f normalized so
that |A⁻¹∇f| = 1 (the normalization of 2.2) the normal motion obeys f̈ = −(M² f + 2kM ḟ)
(2.4); from f = 0, ḟ = ḟ₀ < 0 the penetration lasts τ = π / (M √(1 − k²)) and the rebound is
ḟ₊ = −e ḟ₀ with e = exp(−kπ / √(1 − k²)) (2.5, 2.8). The impact ends when f returns to 0
(not when the force vanishes).

:class:`KelvinVoigt` integrates this contact numerically (``scipy.integrate.solve_ivp`` with a
terminal event f = 0 crossed upward). On an explicit :class:`~hybrid.relief.Profile` the
particle moving in the plane of n° and v sees f = (x₂ − g(x₁)) / √(1 + g′²) (eq. 2.2); the
impact point is averaged over a uniform beam of trajectories (exact shading, Gauss–Legendre
over the beam offset, see :class:`~hybrid.relief.Profile`), and after leaving one facet the
particle flies freely (no gravity at that scale) and may hit another facet: micro-impacts are
repeated until it leaves the relief band |x₂| ≤ max|g| upward. This is the physical model of
which (2.8) is the single-micro-impact average.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .._metric import ContactFrame
from .._validate import check_int, check_interval, check_positive
from ..relief import Profile
from ._base import ImpactLaw
from .newton import check_restitution

__all__ = ["ContactResult", "KelvinVoigt", "kelvin_voigt_damping", "kelvin_voigt_restitution"]


class _IvpEvent:
    """An event function for ``solve_ivp``.

    Its `terminal` and `direction` are constructor arguments (scipy reads them as
    attributes), not attributes set on a function.
    """

    def __init__(self, fun, *, terminal: bool, direction: float):
        self.fun, self.terminal, self.direction = fun, terminal, direction

    def __call__(self, t, y):
        return self.fun(t, y)


def _check_k(k, upper_open: bool) -> float:
    value = check_interval(k, "k", 0.0, 1.0)
    if upper_open and value == 1.0:
        raise ValueError(f"`k` must lie in [0, 1); got {k!r}.")
    return value


def kelvin_voigt_restitution(k) -> float:
    """Restitution of the Kelvin–Voigt contact: e = exp(−kπ / √(1 − k²)) (eq. 2.8).

    Parameters
    ----------
    k : float
        Damping ratio in [0, 1]; k = 1 (critical damping, f never returns to 0) gives e = 0.

    Returns
    -------
    float
    """
    k = _check_k(k, upper_open=False)
    if k == 1.0:
        return 0.0
    return math.exp(-k * math.pi / math.sqrt(1.0 - k * k))


def kelvin_voigt_damping(e) -> float:
    """Inverse of :func:`kelvin_voigt_restitution`: k = −ln e / √(π² + ln² e), e in [0, 1]."""
    e = check_restitution(e)
    if e == 0.0:
        return 1.0
    le = math.log(e)
    return -le / math.sqrt(math.pi ** 2 + le * le)


@dataclass(frozen=True)
class ContactResult:
    """Outcome of one compliant impact, averaged over the beam for a rough profile.

    Attributes
    ----------
    v_plus : ndarray, shape (n,)
        Post-impact relative velocity (beam average).
    duration : float
        Total time spent in contact (beam average; τ = π / (M√(1 − k²)) for a smooth
        surface; 0 in the rigid limit).
    micro_impacts : ndarray of int, shape (m,)
        Number of micro-impacts of each beam trajectory (1 for a smooth surface).
    weights : ndarray, shape (m,)
        Beam fraction carried by each trajectory (sum 1).
    """

    v_plus: np.ndarray
    duration: float
    micro_impacts: np.ndarray
    weights: np.ndarray

    @property
    def multi_impact_fraction(self) -> float:
        """Fraction of the beam with two or more micro-impacts."""
        return float(np.sum(self.weights[self.micro_impacts > 1]))


@dataclass(frozen=True)
class KelvinVoigt(ImpactLaw):
    """Impact law obtained by integrating the Kelvin–Voigt contact (2.3)–(2.4).

    The contact acts in the metric of A whether or not the constraint gives a ``tangent``
    (the contact geometry is ignored).

    Parameters
    ----------
    k : float
        Damping ratio in [0, 1) (k = 1 never ends the impact).
    stiffness : float
        M > 0, in 1/time (the penetration depth is ~|v| / M). ``math.inf`` is the rigid limit
        M → ∞: each micro-impact is a smooth Newton impact with e(k) on the local facet.
    relief : hybrid.relief.Profile or None
        None: smooth surface (the constraint's own f, linearized at the contact:
        f = ∇f·(q − q°) / |A⁻¹∇f|). A Profile: explicit micro-relief, averaged over the impact
        point; lengths in the kinetic metric.
    rtol : float
        Relative tolerance of the contact integration (DOP853).
    max_micro_impacts : int
        Safety bound on micro-impacts per trajectory (a RuntimeError beyond). A trajectory
        whose speed falls below 1e-9 of its initial speed (chattering into a valley) is
        counted as captured by the relief and ends there.

    Notes
    -----
    For a smooth surface and no other forces the compliant impact is exactly Newton's with
    e(k), for every M. On a profile, ∇f is taken as the unit normal of the profile at x₁ (the
    derivative of the normalization, O(f), is dropped as in 2.4).
    """

    k: float
    stiffness: float
    relief: Profile | None = None
    rtol: float = 1e-10
    max_micro_impacts: int = 50

    def __post_init__(self):
        object.__setattr__(self, "k", _check_k(self.k, upper_open=True))
        M = check_positive(self.stiffness, "stiffness", allow_inf=True)  # inf: rigid limit
        object.__setattr__(self, "stiffness", M)
        if self.relief is not None and not isinstance(self.relief, Profile):
            raise ValueError("`relief` must be None (smooth surface) or a hybrid.relief.Profile; "
                             f"got {type(self.relief).__name__}.")
        object.__setattr__(self, "rtol", check_interval(self.rtol, "rtol", 0.0, 1e-2,
                                                        open_lo=True, open_hi=True))
        object.__setattr__(self, "max_micro_impacts",
                           check_int(self.max_micro_impacts, "max_micro_impacts", 1))

    @property
    def e(self) -> float:
        """Restitution of one smooth compliant impact, e(k)."""
        return kelvin_voigt_restitution(self.k)

    @property
    def duration(self) -> float:
        """Duration of a smooth compliant impact, τ = π / (M √(1 − k²))."""
        return math.pi / (self.stiffness * math.sqrt(1.0 - self.k ** 2))

    # -- the public simulation -----------------------------------------------------------------

    def contact(self, A, grad_f, v_rel) -> ContactResult:
        """Simulate the compliant impact and return the full record.

        Parameters
        ----------
        A : array_like, shape (n, n)
        grad_f : array_like, shape (n,)
        v_rel : array_like, shape (n,)
            Pre-impact relative velocity, with (∇f, v_rel) < 0.

        Returns
        -------
        ContactResult
        """
        from .._metric import check_vector

        frame = ContactFrame.from_metric(A, grad_f)
        v = check_vector(v_rel, "v_rel", frame.grad.shape[0])
        return self._contact(frame, v)

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        return self._contact(frame, v).v_plus

    # -- implementation --------------------------------------------------------------------------

    def _contact(self, frame: ContactFrame, v: np.ndarray) -> ContactResult:
        n0 = frame.n
        vn = float(frame.grad @ v) / math.sqrt(frame.norm2)
        if not vn < 0.0:
            return ContactResult(v.copy(), 0.0, np.zeros(1, dtype=int), np.ones(1))
        if self.relief is None:
            un, T = self._smooth(vn)
            return ContactResult(v + (un - vn) * n0, T, np.ones(1, dtype=int), np.ones(1))
        vl = v - vn * n0
        s = math.sqrt(max(frame.dot(vl, vl), 0.0))
        u_hat = vl / s if s > 0.0 else np.zeros_like(v)
        tan_beta = s / -vn
        outs, counts, beam, durations = [], [], [], []
        for mirrored in (False, True):
            xs, ws = self._profile().hit_points(tan_beta, mirrored, panels=False)
            for x, w in zip(xs, ws, strict=True):
                u, cnt, T = self._micro_sequence(x, np.array([s, vn]), mirrored)
                outs.append(u)
                counts.append(cnt)
                beam.append(0.5 * w)
                durations.append(T)
        weights = np.array(beam)
        weights /= weights.sum()
        u_mean = weights @ np.array(outs)
        v_plus = v + (u_mean[1] - vn) * n0 + (u_mean[0] - s) * u_hat
        if s == 0.0 and abs(u_mean[0]) > 0:  # normal incidence: the mirror average is normal
            v_plus = v + (u_mean[1] - vn) * n0
        return ContactResult(v_plus, float(weights @ np.array(durations)),
                             np.array(counts, dtype=int), weights)

    def _profile(self) -> Profile:
        """The explicit profile (the methods that use it run only when there is one)."""
        if self.relief is None:
            raise ValueError("this KelvinVoigt law has no `relief` (a smooth surface).")
        return self.relief

    def _smooth(self, vn: float) -> tuple[float, float]:
        """Normal velocity after the compliant impact on the linearized smooth surface."""
        if math.isinf(self.stiffness):
            return -self.e * vn, 0.0
        M, k = self.stiffness, self.k

        def rhs(t, y):
            return [y[1], -(M * M * y[0] + 2.0 * k * M * y[1])]

        exit_ = _IvpEvent(lambda t, y: y[0], terminal=True, direction=1.0)
        tau = self.duration
        # the velocity at the end is e·|v_n|, exponentially small as k → 1: scale the absolute
        # tolerances by it so that the end of the contact (f back to 0) is located accurately
        scale = self.rtol * abs(vn) * max(self.e, 1e-300)
        sol = solve_ivp(rhs, (0.0, 4.0 * tau), [0.0, vn], method="DOP853", events=exit_,
                        rtol=self.rtol, atol=scale * np.array([1.0 / M, 1.0]),
                        first_step=tau / 200.0)
        if sol.status != 1:
            raise RuntimeError(f"compliant impact did not end within 4τ = {4 * tau:.3g}.")
        return float(sol.y_events[0][0, 1]), float(sol.t_events[0][0])

    # micro-impacts on a profile, in plane coordinates (x₁ along û, x₂ along n°)

    def _micro_sequence(self, x1: float, u: np.ndarray, mirrored: bool):
        prof = self._profile()
        pos = np.array([x1, float(prof.height_at(np.array([x1]), mirrored)[0])])
        u = u.astype(float)
        T = 0.0
        speed0 = float(np.linalg.norm(u))
        for count in range(1, int(self.max_micro_impacts) + 1):
            if math.isinf(self.stiffness):
                # the facet under the point, on the side the particle moves to (kinks)
                side = pos[0] + 1e-13 * prof.period * math.copysign(1.0, u[0])
                gp = float(prof.slope_at(np.array([side]), mirrored)[0])
                N = np.array([-gp, 1.0]) / math.hypot(1.0, gp)
                un = N @ u
                if un < 0:
                    u = u - (1.0 + self.e) * un * N
            else:
                pos, u, dt = self._compliant_phase(pos, u, mirrored)
                T += dt
            if np.linalg.norm(u) < 1e-9 * speed0:
                return u, count, T  # captured by the relief (chattering into a valley)
            nxt = self._next_hit(pos, u, mirrored)
            if nxt is None:
                return u, count, T
            pos = nxt
        raise RuntimeError(f"more than {self.max_micro_impacts} micro-impacts on "
                           f"{prof.name!r} (k = {self.k}); the particle is trapped.")

    def _compliant_phase(self, pos, u, mirrored):
        prof = self._profile()
        M, k = self.stiffness, self.k

        def geom(y):
            x = np.array([y[0]])
            g = float(prof.height_at(x, mirrored)[0])
            gp = float(prof.slope_at(x, mirrored)[0])
            r = math.hypot(1.0, gp)
            return (y[1] - g) / r, np.array([-gp / r, 1.0 / r])

        def rhs(t, y):
            f, N = geom(y)
            fd = N[0] * y[2] + N[1] * y[3]
            a = -(M * M * f + 2.0 * k * M * fd) * N
            return [y[2], y[3], a[0], a[1]]

        exit_ = _IvpEvent(lambda t, y: geom(y)[0], terminal=True, direction=1.0)
        tau = self.duration
        speed = float(np.linalg.norm(u))
        atol = self.rtol * speed * np.array([1.0 / M, 1.0 / M, 1.0, 1.0])
        sol = solve_ivp(rhs, (0.0, 20.0 * tau), np.concatenate([pos, u]), method="DOP853",
                        events=exit_, rtol=self.rtol, atol=atol, first_step=tau / 200.0)
        if sol.status != 1:
            raise RuntimeError(f"compliant micro-impact on {prof.name!r} did not end within "
                               f"20τ = {20 * tau:.3g}.")
        y = sol.y_events[0][0]
        return y[:2].copy(), y[2:].copy(), float(sol.t_events[0][0])

    def _next_hit(self, pos, u, mirrored):
        """Next intersection of the free flight pos + t u with the profile, or None."""
        prof = self._profile()
        L, amp = prof.period, prof.amplitude
        top = amp * (1.0 + 1e-9) + 1e-12 * L

        def h(t):
            t = np.asarray(t, dtype=float)
            return pos[1] + t * u[1] - prof.height_at(pos[0] + t * u[0], mirrored)

        ax, az = abs(u[0]), abs(u[1])
        dt = min(L / (256.0 * ax) if ax > 0 else math.inf,
                 max(amp, 1e-12 * L) / (32.0 * az) if az > 0 else math.inf)
        if u[1] > 0:
            t_end = max(top - pos[1], 0.0) / u[1]
        elif u[1] < 0:
            t_end = (pos[1] + top) / -u[1] + dt
        else:
            t_end = 2.0 * L / ax
        t_end = min(t_end, 64.0 * L / ax) if ax > 0 else t_end
        # leave the contact point: the first sample must be on the free side
        t1 = min(dt, t_end)
        if h(t1) < 0:
            tt = t1 * 0.5 ** np.arange(1, 60)
            hh = h(tt)
            pos_ok = np.flatnonzero(hh > 0)
            if pos_ok.size == 0:
                return pos.copy()  # immediately back in contact
            lo = tt[pos_ok[0]]
            hi = tt[pos_ok[0] - 1] if pos_ok[0] > 0 else t1
            t = brentq(h, lo, hi, xtol=1e-15 * L, rtol=1e-15)
            return pos + t * u
        t0 = t1
        while t0 < t_end:
            ts = t0 + dt * np.arange(1, 1025)
            hs = h(ts)
            neg = np.flatnonzero(hs < 0)
            if neg.size:
                j = neg[0]
                lo = ts[j - 1] if j > 0 else t0
                t = brentq(h, lo, ts[j], xtol=1e-15 * L, rtol=1e-15)
                return pos + t * u
            t0 = ts[-1]
        return None
