"""Dense output stored as piecewise Chebyshev polynomials.

Every scipy dense output (RK23/RK45/DOP853/Radau/BDF/LSODA) is a polynomial on its step of
known degree ≤ 12. Sampling it at the Chebyshev–Lobatto points of the step and converting the
samples to Chebyshev coefficients is exact (to round-off), gives one uniform representation for
every method (and for closed-form flows), can be saved in a ``.npz`` file without pickling, and
the same samples are the per-step guard checks of the event detector.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ._validate import check_int

__all__ = ["PiecewiseChebyshev", "lobatto_nodes", "samples_to_coefficients", "validate_times"]


@lru_cache(maxsize=64)
def lobatto_nodes(m: int) -> np.ndarray:
    """Chebyshev–Lobatto points on [0, 1], increasing, shape (m,): both ends included."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(m) / (m - 1)))


@lru_cache(maxsize=64)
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
    """Chebyshev coefficients, shape (..., m, d), of samples at ``lobatto_nodes(m)``.

    `values` has shape (m, d), or (..., m, d) for many pieces at once.
    """
    return _fit_matrix(values.shape[-2]) @ values


class PiecewiseChebyshev:
    """A piecewise-polynomial function of time on pieces ``[a_k, end_k]``, in time order.

    Pieces are appended in time order and must not overlap; they may leave gaps (a contact
    force is defined only during contact phases). Evaluation takes the *right limit*: piece k
    covers the half-open interval [a_k, end_k), so at a shared break point (an impact) it
    returns the later piece, and at the end of a piece followed by a gap it returns the fill
    value. Only the end of the record (by default the end of the last piece) is covered from
    the left, since there is no right side there.

    Parameters
    ----------
    dim : int
        Dimension of the values (≥ 0).
    """

    def __init__(self, dim: int):
        self.dim = check_int(dim, "dim", 0)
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

        Raises
        ------
        ValueError
            If `values` does not have shape (m, dim) with m ≥ 2, if a ≤ end ≤ b fails, or if
            the piece starts before the end of the previous one.
        """
        values = np.asarray(values, dtype=float)
        if values.ndim != 2 or values.shape[1] != self.dim or values.shape[0] < 2:
            raise ValueError(f"`values` must have shape (m, {self.dim}) with m >= 2; got shape "
                             f"{values.shape}.")
        a, b = float(a), float(b)
        end = b if end is None else float(end)
        if not a <= end <= b:
            raise ValueError(f"a piece needs a <= end <= b; got a={a!r}, end={end!r}, b={b!r}.")
        if self._end and a < self._end[-1]:
            raise ValueError(f"pieces must be appended in time order; a={a!r} starts before "
                             f"the end {self._end[-1]!r} of the previous piece.")
        W = _fit_matrix(values.shape[0])
        self._a.append(a)
        self._b.append(b)
        self._end.append(end)
        self._c.append((W if keep is None or keep >= W.shape[0] else W[:keep]) @ values)
        self._frozen = None

    @property
    def span(self) -> tuple[float, float]:
        """(start, end) of the covered interval (NaNs when there is no piece)."""
        return (self._a[0], self._end[-1]) if self._a else (np.nan, np.nan)

    def _arrays(self):
        if self._frozen is None:
            m = max((c.shape[0] for c in self._c), default=1)
            C = np.zeros((len(self._c), m, self.dim))
            for k, c in enumerate(self._c):
                C[k, : c.shape[0]] = c
            self._frozen = (np.asarray(self._a, dtype=float), np.asarray(self._b, dtype=float),
                            np.asarray(self._end, dtype=float), C)
        return self._frozen

    def covering(self, t, closed_at: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Index of the piece that covers each time (right limit), and whether one does.

        Parameters
        ----------
        t : ndarray, shape (p,)
        closed_at : float, optional
            The end of the record: a piece ending there covers it (default: the end of the
            last piece).

        Returns
        -------
        k : ndarray of int, shape (p,)
            The last piece with a_k ≤ t (0 where there is none).
        covered : ndarray of bool, shape (p,)
            a_k ≤ t < end_k, or t = end_k = `closed_at`.
        """
        a, _, e, _ = self._arrays()
        t = np.asarray(t, dtype=float)
        if a.size == 0:
            return np.zeros(t.shape, dtype=int), np.zeros(t.shape, dtype=bool)
        closed_at = e[-1] if closed_at is None else float(closed_at)
        k = np.searchsorted(a, t, side="right") - 1
        kk = np.maximum(k, 0)
        covered = (k >= 0) & ((t < e[kk]) | ((t == e[kk]) & (t == closed_at)))
        return kk, covered

    def __call__(self, t, fill: float | None = None,
                 closed_at: float | None = None) -> np.ndarray:
        """Values at `t` (scalar → (dim,), array of shape (p,) → (p, dim)).

        Parameters
        ----------
        t : float or array_like, shape (p,)
            Times.
        fill : float, optional
            Value where no piece covers t (before, between or after the pieces). Default: such
            a t is an error.
        closed_at : float, optional
            The end of the record, covered by a piece that ends there (default: the end of
            the last piece).

        Raises
        ------
        ValueError
            If `t` is not real, or (without `fill`) not covered by a piece.
        """
        tt = validate_times(t)
        a, b, e, C = self._arrays()
        k, covered = self.covering(tt, closed_at)
        if fill is None:
            if a.size == 0:
                raise ValueError("the trajectory holds no flow segment to evaluate.")
            if not np.all(covered):
                bad = tt[~covered][0]
                raise ValueError(f"`t` must lie in the simulated span [{a[0]!r}, {e[-1]!r}]; "
                                 f"got {bad!r}.")
        out = np.full((tt.size, self.dim), np.nan if fill is None else float(fill))
        if np.any(covered):
            out[covered] = _clenshaw(C, a, b, k[covered], tt[covered])
        return out[0] if np.ndim(t) == 0 else out

    def to_arrays(self, prefix: str = "dense") -> dict[str, np.ndarray]:
        """Plain arrays for saving: break points, validity ends and coefficients.

        Parameters
        ----------
        prefix : str
            Key prefix: ``{prefix}_a``, ``{prefix}_b``, ``{prefix}_end``, ``{prefix}_c``.

        Returns
        -------
        dict
            ``_a``, ``_b``, ``_end`` of shape (k,), ``_c`` of shape (k, m, dim), in that order.
        """
        a, b, e, C = self._arrays()
        return {f"{prefix}_a": a, f"{prefix}_b": b, f"{prefix}_end": e, f"{prefix}_c": C}

    @classmethod
    def from_arrays(cls, a, b, end, C) -> PiecewiseChebyshev:
        """Inverse of :meth:`to_arrays`, validated.

        Parameters
        ----------
        a, b, end : array_like, shape (k,)
            Start and end of each polynomial's domain, and end of each piece's use.
        C : array_like, shape (k, m, dim)
            Chebyshev coefficients (m ≥ 1).

        Raises
        ------
        ValueError
            If the shapes disagree, a value is not finite, a ≤ end ≤ b fails for a piece, or
            the pieces are out of order or overlap.
        """
        arrays = {}
        for name, x, ndim in (("a", a, 1), ("b", b, 1), ("end", end, 1), ("C", C, 3)):
            arr = np.asarray(x)
            if arr.dtype.kind != "f" or arr.ndim != ndim:
                raise ValueError(f"`{name}` must be a float array with {ndim} dimension(s); got "
                                 f"dtype {arr.dtype} and shape {arr.shape}.")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"`{name}` must be finite.")
            arrays[name] = arr
        a, b, end, C = arrays["a"], arrays["b"], arrays["end"], arrays["C"]
        k = C.shape[0]
        if not (a.shape == b.shape == end.shape == (k,)) or C.shape[1] < 1:
            raise ValueError(f"`a`, `b`, `end` must have shape ({k},) like the first axis of `C` "
                             f"(shape {C.shape}); got {a.shape}, {b.shape}, {end.shape}.")
        if not (np.all(a <= end) and np.all(end <= b)):
            raise ValueError("every piece needs a <= end <= b.")
        if np.any(a[1:] < end[:-1]):
            raise ValueError("pieces must be in time order without overlap (a[k+1] >= end[k]).")
        obj = cls(int(C.shape[2]))
        obj._a = [float(x) for x in a]
        obj._b = [float(x) for x in b]
        obj._end = [float(x) for x in end]
        obj._c = [np.array(c, dtype=float) for c in C]
        return obj


def validate_times(t) -> np.ndarray:
    """`t` as a 1-d float array (validated: real numbers, no bools or strings)."""
    arr = np.asarray(t)
    if arr.dtype.kind not in "iuf" or arr.ndim > 1:
        raise ValueError(f"`t` must be a real number or a 1-d array of them; got {t!r:.80}.")
    tt = np.atleast_1d(arr.astype(float))
    if not np.all(np.isfinite(tt)):
        raise ValueError(f"`t` must be finite; got {tt[~np.isfinite(tt)][0]!r}.")
    return tt


def _clenshaw(C, a, b, k, t) -> np.ndarray:
    """Σ_j C[k, j] T_j(x) by the Clenshaw recurrence, shape (p, dim).

    x = 2(t − a_k)/(b_k − a_k) − 1 (clipped to [−1, 1]), vectorized over the points.
    """
    width = b[k] - a[k]
    x = np.where(width > 0, 2.0 * (t - a[k]) / np.where(width > 0, width, 1.0) - 1.0, -1.0)
    x = np.clip(x, -1.0, 1.0)
    Ck = C[k]  # (p, m, dim)
    b1 = np.zeros((t.size, C.shape[2]))
    b2 = np.zeros_like(b1)
    x2 = (2.0 * x)[:, None]
    for j in range(Ck.shape[1] - 1, 0, -1):
        b1, b2 = Ck[:, j] + x2 * b1 - b2, b1
    return Ck[:, 0] + x[:, None] * b1 - b2
