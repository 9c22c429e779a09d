"""A bracketed sign change refined by the Illinois (modified regula falsi) rule.

One object serves every bracketed secant search of the library: the engine's search for the
extremum of a gap (a sign change of ḟ, :mod:`hybrid._engine._guards`) and the location of
bifurcations along a branch (a sign change of a test function, :mod:`hybrid._continuation`).
:class:`IllinoisBrackets` is the same rule on arrays, for the root searches of an ensemble
(:func:`hybrid.simulate_ensemble`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["IllinoisBracket", "IllinoisBrackets"]


@dataclass
class IllinoisBracket:
    """A bracket [lo, hi] with values of opposite signs at its ends.

    The next trial point is the secant (regula falsi) point of the bracket; after each trial
    the end on the trial's side moves to it and, when the same end has moved twice in a row,
    the value kept at the other end is halved (the Illinois rule: superlinear convergence,
    where plain regula falsi stalls with one end fixed; Dowell & Jarratt, BIT 11, 1971).

    Attributes
    ----------
    lo, hi : float
        Ends of the bracket, lo < hi.
    flo, fhi : float
        Values at the ends (possibly halved), of opposite signs.
    """

    lo: float
    hi: float
    flo: float
    fhi: float
    _side: int = 0

    @property
    def width(self) -> float:
        """Width of the bracket, hi − lo."""
        return self.hi - self.lo

    def secant(self) -> float:
        """The regula falsi point of the bracket (its midpoint when that is not inside)."""
        if self.fhi != self.flo:
            s = self.lo - self.flo * (self.hi - self.lo) / (self.fhi - self.flo)
            if self.lo < s < self.hi:
                return s
        return 0.5 * (self.lo + self.hi)

    def update(self, t: float, value: float) -> None:
        """Move the end on the side of `value` (the sign of flo or not) to `t`."""
        if (value < 0.0) == (self.flo < 0.0):
            self.lo, self.flo = t, value
            if self._side == -1:
                self.fhi *= 0.5
            self._side = -1
        else:
            self.hi, self.fhi = t, value
            if self._side == 1:
                self.flo *= 0.5
            self._side = 1


@dataclass
class IllinoisBrackets:
    """Many brackets refined together by the rule of :class:`IllinoisBracket`, on arrays.

    Element k follows exactly the iterates of ``IllinoisBracket(lo[k], hi[k], flo[k], fhi[k])``
    given the same values; :meth:`update` moves only the brackets it is given, so converged
    ones can be left alone.

    Attributes
    ----------
    lo, hi : ndarray, shape (m,)
        Ends of the brackets, lo < hi.
    flo, fhi : ndarray, shape (m,)
        Values at the ends (possibly halved), of opposite signs.
    """

    lo: np.ndarray
    hi: np.ndarray
    flo: np.ndarray
    fhi: np.ndarray
    _side: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.lo, self.hi, self.flo, self.fhi = (np.array(x, dtype=float) for x in (
            self.lo, self.hi, self.flo, self.fhi))
        self._side = np.zeros(self.lo.shape, dtype=np.int8)

    def secant(self, idx: np.ndarray) -> np.ndarray:
        """The regula falsi points of the brackets `idx` (midpoints where not inside)."""
        lo, hi, flo, fhi = self.lo[idx], self.hi[idx], self.flo[idx], self.fhi[idx]
        den = fhi - flo
        with np.errstate(divide="ignore", invalid="ignore"):
            s = lo - flo * (hi - lo) / np.where(den != 0.0, den, 1.0)
        inside = (den != 0.0) & (lo < s) & (s < hi)
        return np.where(inside, s, 0.5 * (lo + hi))

    def update(self, idx: np.ndarray, t: np.ndarray, value: np.ndarray) -> None:
        """Move the end of each bracket `idx` on the side of its `value` to its `t`."""
        low = (value < 0.0) == (self.flo[idx] < 0.0)
        i_lo, i_hi = idx[low], idx[~low]
        self.lo[i_lo], self.flo[i_lo] = t[low], value[low]
        self.fhi[i_lo[self._side[i_lo] == -1]] *= 0.5
        self._side[i_lo] = -1
        self.hi[i_hi], self.fhi[i_hi] = t[~low], value[~low]
        self.flo[i_hi[self._side[i_hi] == 1]] *= 0.5
        self._side[i_hi] = 1
