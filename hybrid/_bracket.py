"""A bracketed sign change refined by the Illinois (modified regula falsi) rule.

One object serves every bracketed secant search of the library: the engine's search for the
extremum of a gap (a sign change of ḟ, :mod:`hybrid._engine._guards`) and the location of
bifurcations along a branch (a sign change of a test function, :mod:`hybrid._continuation`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["IllinoisBracket"]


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
