"""Dense output stored as piecewise Chebyshev polynomials.

Every scipy dense output (RK23/RK45/DOP853/Radau/BDF/LSODA) is a polynomial on its step of
known degree ≤ 12. Sampling it at the Chebyshev–Lobatto points of the step and converting the
samples to Chebyshev coefficients is exact (to round-off), gives one uniform representation for
every method (and for closed-form flows), can be saved in a ``.npz`` file without pickling, and
the same samples are the per-step guard checks of the event detector.
"""

from __future__ import annotations

from functools import cache

import numpy as np

__all__ = ["PiecewiseChebyshev", "lobatto_nodes", "samples_to_coefficients"]


@cache
def lobatto_nodes(m: int) -> np.ndarray:
    """Chebyshev–Lobatto points on [0, 1], increasing, shape (m,): both ends included."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(m) / (m - 1)))


@cache
def _fit_matrix(m: int) -> np.ndarray:
    """Samples at the Lobatto points → Chebyshev coefficients: the type-I DCT, in closed form.

    With x_j = −cos(π j / (m−1)) (increasing), c_k = (2 / (m−1)) Σ″_j f_j T_k(x_j), where Σ″
    halves the first and last terms, and c_0, c_{m−1} are halved as well.
    """
    N = m - 1
    j = np.arange(m)
    # T_k(x_j) = cos(k arccos(−cos(π j/N))) = cos(k π (N − j)/N)
    W = 2.0 / N * np.cos(np.pi * np.outer(j, N - j) / N)
    W[:, [0, N]] *= 0.5
    W[[0, N], :] *= 0.5
    return W


def samples_to_coefficients(values: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients, shape (m, d), of samples at ``lobatto_nodes(m)``, shape (m, d)."""
    return _fit_matrix(values.shape[0]) @ values


class PiecewiseChebyshev:
    """A piecewise-polynomial function of time on consecutive pieces ``[a_k, b_k]``.

    Pieces are appended in time order; at a shared break point (an impact) evaluation returns
    the right limit, i.e. the later piece.

    Parameters
    ----------
    dim : int
        Dimension of the values.
    """

    def __init__(self, dim: int):
        self.dim = dim
        self._a: list[float] = []
        self._b: list[float] = []
        self._end: list[float] = []
        self._c: list[np.ndarray] = []
        #: (a, b, end, coefficients) as arrays, built on first evaluation after an append
        self._frozen: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self._a)

    def append(self, a: float, b: float, values: np.ndarray, end: float | None = None,
               keep: int | None = None) -> None:
        """Add a piece given values at ``a + (b - a) * lobatto_nodes(m)``, shape (m, dim).

        The polynomial is defined on [a, b]; the piece is used on [a, end] (default b), so a
        step cut short by an impact keeps the step's own polynomial. `keep` stores only the
        first `keep` Chebyshev coefficients: exact when the sampled function is a polynomial
        of degree < keep (a solver's dense output sampled more densely than its degree).
        """
        c = samples_to_coefficients(np.asarray(values, dtype=float))
        self._a.append(float(a))
        self._b.append(float(b))
        self._end.append(float(b if end is None else end))
        self._c.append(c if keep is None or keep >= c.shape[0] else c[:keep].copy())
        self._frozen = None

    @property
    def span(self) -> tuple[float, float]:
        """(start, end) of the covered interval."""
        return (self._a[0], self._end[-1]) if self._a else (np.nan, np.nan)

    def _arrays(self):
        if self._frozen is None:
            m = max((c.shape[0] for c in self._c), default=1)
            C = np.zeros((len(self._c), m, self.dim))
            for k, c in enumerate(self._c):
                C[k, : c.shape[0]] = c
            self._frozen = (np.asarray(self._a), np.asarray(self._b), np.asarray(self._end), C)
        return self._frozen

    def __call__(self, t) -> np.ndarray:
        """Values at `t` (scalar → (dim,), array of shape (k,) → (k, dim))."""
        a, b, e, C = self._arrays()
        if a.size == 0:
            raise ValueError("the trajectory holds no flow segment to evaluate.")
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        lo, hi = a[0], e[-1]
        if np.any((tt < lo) | (tt > hi)) or np.any(~np.isfinite(tt)):
            bad = tt[(tt < lo) | (tt > hi) | ~np.isfinite(tt)][0]
            raise ValueError(f"`t` must lie in the simulated span [{lo!r}, {hi!r}]; got {bad!r}.")
        k = np.clip(np.searchsorted(a, tt, side="right") - 1, 0, a.size - 1)
        width = b[k] - a[k]
        x = np.where(width > 0, 2.0 * (tt - a[k]) / np.where(width > 0, width, 1.0) - 1.0, -1.0)
        x = np.clip(x, -1.0, 1.0)
        # Clenshaw recurrence, vectorized over the evaluation points.
        Ck = C[k]  # (p, m, dim)
        b1 = np.zeros((tt.size, self.dim))
        b2 = np.zeros_like(b1)
        x2 = (2.0 * x)[:, None]
        for j in range(Ck.shape[1] - 1, 0, -1):
            b1, b2 = Ck[:, j] + x2 * b1 - b2, b1
        out = Ck[:, 0] + x[:, None] * b1 - b2
        return out[0] if np.ndim(t) == 0 else out

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for saving: break points, validity ends and coefficients."""
        a, b, e, C = self._arrays()
        return {"dense_a": a, "dense_b": b, "dense_end": e, "dense_c": C}

    @classmethod
    def from_arrays(cls, a, b, end, C) -> PiecewiseChebyshev:
        """Inverse of :meth:`to_arrays`."""
        obj = cls(int(C.shape[2]))
        obj._a = [float(x) for x in a]
        obj._b = [float(x) for x in b]
        obj._end = [float(x) for x in end]
        obj._c = [np.asarray(c) for c in C]
        return obj
