"""What happened: trajectories, impacts, and how a run ended."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._dense import PiecewiseChebyshev
from ._errors import SimulationError
from ._events import EventRecord

__all__ = ["Contact", "ContactEnd", "ContactStart", "Impact", "ImpactKind", "SimulationError",
           "SlipInterval", "SlipState", "Status", "Trajectory"]


class Status(enum.Enum):
    """How a simulation ended."""

    #: reached the end of ``t_span``
    COMPLETED = "completed"
    #: stopped by a terminal event
    EVENT = "event"
    #: stopped after ``max_impacts`` impacts
    MAX_IMPACTS = "max_impacts"
    #: impacts accumulate towards a finite time (chattering); see the message for the estimate
    ZENO = "zeno"
    #: persistent contact: after an impact the motion went further into the constraint
    #: (f < 0 with ḟ < 0) instead of separating from it; contact modes are not supported yet
    CONTACT = "contact"
    #: the solver failed (step size underflow, ...); the record up to the failure is kept
    FAILED = "failed"


class ImpactKind(enum.Enum):
    """What kind of event an :class:`Impact` record is."""

    #: an impact: f reached 0 with ḟ < 0 and the law was applied
    IMPACT = "impact"
    #: tangential contact (ḟ ≈ 0 at f = 0): recorded, no impulse, v_plus == v_minus
    GRAZING = "grazing"
    #: one of several constraints hit at the same instant (resolved sequentially by index)
    SIMULTANEOUS = "simultaneous"
    #: the law's output still approached the surface (e.g. κ < 0 on a steep relief); the
    #: remaining normal approach was removed by a plastic impulse (ḟ₊ = 0)
    CAPTURE = "capture"


class ContactEnd(enum.Enum):
    """How a contact phase ended."""

    #: the normal force λ reached 0 from above and the constraint separated
    LIFT_OFF = "lift_off"
    #: the run reached the end of ``t_span`` in contact
    END_OF_RUN = "end_of_run"
    #: an impact (on this or another constraint) made the constraint separate
    IMPACT = "impact"
    #: the run stopped in contact (terminal event, max_impacts, error)
    STOPPED = "stopped"


class ContactStart(enum.Enum):
    """How a contact phase began."""

    #: an accumulating impact sequence (Zeno) was completed
    ZENO = "zeno"
    #: started, or left by a lift-off elsewhere, on the surface with zero normal velocity
    #: and a compressive force
    DIRECT = "direct"
    #: an impact left zero normal velocity (plastic impact, capture)
    IMPACT = "impact"


class SlipState(enum.Enum):
    """Friction state of a contact."""

    #: sliding: friction −μλ ĉ_t opposes the slip velocity
    SLIP = "slip"
    #: sticking: zero slip velocity, friction inside the cone |λ_t| ≤ μλ
    STICK = "stick"


@dataclass(frozen=True)
class SlipInterval:
    """A stick or slip interval of a frictional contact.

    Attributes
    ----------
    t_start, t_end : float
    state : SlipState
    """

    t_start: float
    t_end: float
    state: SlipState


@dataclass(frozen=True)
class Contact:
    """One contact phase of a constraint (it was active, f = 0 held, λ ≥ 0).

    Attributes
    ----------
    constraint : int
        Index of the constraint in ``system.constraints``.
    name : str
        The constraint's name.
    t_start, t_end : float
        The phase. For a Zeno entry `t_start` is the accumulation time extrapolated from
        the impact sequence.
    ended_by : ContactEnd
    entered_by : ContactStart
    slip : tuple of SlipInterval
        Stick/slip intervals (frictional contacts; empty for frictionless ones).
    """

    constraint: int
    name: str
    t_start: float
    t_end: float
    ended_by: ContactEnd
    entered_by: ContactStart = ContactStart.DIRECT
    slip: tuple = ()


@dataclass(frozen=True)
class Impact:
    """One impact (or grazing contact).

    Attributes
    ----------
    t : float
        Time of the impact.
    q : ndarray, shape (n,)
        Configuration (the same on both sides).
    v_minus, v_plus : ndarray, shape (n,)
        Generalized velocity before and after.
    constraint : int
        Index of the constraint in ``system.constraints``.
    name : str
        The constraint's name.
    kind : ImpactKind
    """

    t: float
    q: np.ndarray
    v_minus: np.ndarray
    v_plus: np.ndarray
    constraint: int
    name: str
    kind: ImpactKind = ImpactKind.IMPACT


class Trajectory:
    """The record of a simulation.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Output times: every solver step, and each impact time twice (both sides).
    q, v : ndarray, shape (k, n)
        Configuration and velocity at ``t``.
    impacts : list of Impact
    events : list of EventRecord
        Recorded crossings of the ``events`` passed to :func:`simulate`.
    status : Status
    message : str

    Calling ``traj(t)`` returns ``(q, v)`` anywhere in the simulated span from the dense output
    (shapes (n,) for scalar t, (k, n) for an array); at an impact time it returns the right
    limit (the post-impact velocity).
    """

    def __init__(self, t, q, v, impacts, status: Status, message: str,
                 dense: PiecewiseChebyshev, events=(), contacts=(), contact_force=None):
        self.t = np.asarray(t, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self.impacts = list(impacts)
        self.status = Status(status)
        self.message = str(message)
        self._dense = dense
        self.events = list(events)
        self.contacts = tuple(contacts)
        self._force = contact_force

    def contact_force(self, t):
        """Normal contact forces λ of all constraints at `t` (0 in flight).

        Parameters
        ----------
        t : float or ndarray, shape (k,)

        Returns
        -------
        ndarray, shape (m,) or (k, m)
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        m = 0 if self._force is None else self._force.dim
        out = np.zeros((tt.size, m))
        if self._force is not None and len(self._force):
            a, b, e, _ = self._force._arrays()
            inside = np.zeros(tt.size, dtype=bool)
            for lo, hi in zip(a, e):
                inside |= (tt >= lo) & (tt <= hi)
            if inside.any():
                out[inside] = self._force(tt[inside])
        return out[0] if np.ndim(t) == 0 else out

    @property
    def dim(self) -> int:
        """Number of degrees of freedom n."""
        return self.q.shape[1]

    @property
    def success(self) -> bool:
        """True when the run reached the end of its span."""
        return self.status is Status.COMPLETED

    @property
    def impact_times(self) -> np.ndarray:
        """Times of the recorded impacts (grazing contacts excluded), shape (m,)."""
        return np.array([i.t for i in self.impacts if i.kind is not ImpactKind.GRAZING])

    def __call__(self, t):
        y = self._dense(t)
        n = self.dim
        return y[..., :n], y[..., n:]

    def __repr__(self) -> str:
        return (f"Trajectory(t=[{self.t[0]:.6g}, {self.t[-1]:.6g}], dim={self.dim}, "
                f"impacts={len(self.impacts)}, status={self.status.name})")

    # --- persistence -----------------------------------------------------------------
    def save(self, path) -> Path:
        """Save to a ``.npz`` file (no pickling); returns the path.

        Stores the samples, the impacts, the event records, the status and message, and the
        dense output, so that :meth:`load` restores an equivalent trajectory.

        Parameters
        ----------
        path : str or path-like
            Destination; ``.npz`` is appended when the name lacks that suffix (as
            :func:`numpy.savez_compressed` does).

        Returns
        -------
        Path
            The path of the file written.
        """
        path = Path(path)
        imp = self.impacts
        n = self.dim
        # Any: numpy's stubs would match a dict of arrays against `allow_pickle: bool`
        arrays: dict[str, Any] = dict(
            t=self.t, q=self.q, v=self.v,
            impact_t=np.array([i.t for i in imp], dtype=float),
            impact_q=np.array([i.q for i in imp], dtype=float).reshape(-1, n),
            impact_v_minus=np.array([i.v_minus for i in imp], dtype=float).reshape(-1, n),
            impact_v_plus=np.array([i.v_plus for i in imp], dtype=float).reshape(-1, n),
            impact_constraint=np.array([i.constraint for i in imp], dtype=int),
            impact_name=np.array([i.name for i in imp], dtype=str),
            impact_kind=np.array([i.kind.value for i in imp], dtype=str),
            event_t=np.array([r.t for r in self.events], dtype=float),
            event_q=np.array([r.q for r in self.events], dtype=float).reshape(-1, n),
            event_v=np.array([r.v for r in self.events], dtype=float).reshape(-1, n),
            event_index=np.array([r.event for r in self.events], dtype=int),
            event_name=np.array([r.name for r in self.events], dtype=str),
            status=np.array(self.status.value), message=np.array(self.message),
            **self._dense.to_arrays(),
        )
        np.savez_compressed(path, **arrays)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path) -> Trajectory:
        """Load a trajectory written by :meth:`save`.

        Parameters
        ----------
        path : str or path-like
            A ``.npz`` file written by :meth:`save` (read without pickling).

        Returns
        -------
        Trajectory
            With the same samples, impacts, events, status, message and dense output.
        """
        try:
            data = np.load(Path(path), allow_pickle=False)
        except (ValueError, OSError) as err:
            raise ValueError(f"`path` must be a .npz file written by Trajectory.save; got "
                             f"{str(path)!r} ({err}).") from None
        if not isinstance(data, np.lib.npyio.NpzFile) or "dense_c" not in data.files:
            raise ValueError(f"`path` must be a .npz file written by Trajectory.save; got "
                             f"{str(path)!r}.")
        with data as d:
            impacts = [
                Impact(float(t), q, vm, vp, int(c), str(nm), ImpactKind(str(k)))
                for t, q, vm, vp, c, nm, k in zip(
                    d["impact_t"], d["impact_q"], d["impact_v_minus"], d["impact_v_plus"],
                    d["impact_constraint"], d["impact_name"], d["impact_kind"])
            ]
            events = [EventRecord(float(t), q, v, int(k), str(nm)) for t, q, v, k, nm in zip(
                d["event_t"], d["event_q"], d["event_v"], d["event_index"], d["event_name"])]
            dense = PiecewiseChebyshev.from_arrays(d["dense_a"], d["dense_b"], d["dense_end"],
                                                 d["dense_c"])
            return cls(d["t"], d["q"], d["v"], impacts, Status(str(d["status"])),
                       str(d["message"]), dense, events=events)
