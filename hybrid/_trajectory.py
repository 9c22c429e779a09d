"""What happened: trajectories, impacts, and how a run ended."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._dense import PiecewiseChebyshev, validate_times
from ._errors import SimulationError
from ._validate import check_index, check_int, check_real, check_str

__all__ = ["Contact", "ContactEnd", "ContactStart", "Impact", "ImpactKind", "ImpactRegime",
           "SimulationError",
           "SlipInterval", "SlipState", "Status", "Trajectory"]


class Status(enum.Enum):
    """How a simulation ended."""

    #: reached the end of ``t_span``
    COMPLETED = "completed"
    #: stopped by a terminal event
    EVENT = "event"
    #: stopped after ``max_impacts`` impacts
    MAX_IMPACTS = "max_impacts"
    #: impacts accumulate towards a finite time (chattering); see the message for the estimate;
    #: only with ``EngineOptions(contact=ContactHandling.STOP)`` (by default the sequence is
    #: completed and the constraint enters contact)
    ZENO = "zeno"
    #: persistent contact began; only with ``EngineOptions(contact=ContactHandling.STOP)``
    #: (by default the engine continues in its contact mode)
    CONTACT = "contact"
    #: the solver failed (step size underflow, ...); the record up to the failure is kept
    FAILED = "failed"


class ImpactKind(enum.Enum):
    """What kind of event an :class:`Impact` record is."""

    #: an impact: f reached 0 with ḟ < 0 and the law was applied
    IMPACT = "impact"
    #: tangential contact (ḟ ≈ 0 at f = 0): recorded, no impulse; v_plus differs from
    #: v_minus only by the removal of a remaining normal approach, |Δv| ≤ grazing_rtol |v|.
    #: Never at the start of a run: a start on a surface is not an impact
    GRAZING = "grazing"
    #: one of several constraints hit at the same instant (resolved sequentially by index)
    SIMULTANEOUS = "simultaneous"
    #: the law's output still approached the surface (e.g. κ < 0 on a steep relief); the
    #: remaining normal approach was removed by a plastic impulse (ḟ₊ = 0)
    CAPTURE = "capture"


class ImpactRegime(enum.Enum):
    """The tangential regime of a frictional impact (laws with regimes, e.g. CoulombImpact)."""

    #: the contact point slipped during the whole impact (its direction may rotate in 3-D)
    SLIP = "slip"
    #: the contact point ends the impact stuck: the slip stopped (or there was none) and the
    #: impulse stayed inside the friction cone from then on
    STICK = "stick"
    #: the slip stopped, sticking was impossible (the stick impulse lies outside the cone),
    #: and the contact point slipped again in another direction (planar: reversed)
    REVERSAL = "reversal"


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
    impulse : ndarray, shape (n,), or None
        Generalized impulse A(q)(v_plus − v_minus), in generalized coordinates (None in a
        record loaded from a file of format version ≤ 2).
    impulse_normal : float or None
        Its normal contact component P_n (along ∇f; see
        :meth:`ContactFrame.impulse_components`).
    impulse_tangent : ndarray, shape (k,), or None
        Its tangential components P_t along the rows of the constraint's `tangent` (None when
        the constraint has no `tangent`).
    regime : ImpactRegime or None
        The tangential regime reported by the law (None for laws without regimes, grazing
        contacts and plastic captures).
    """

    t: float
    q: np.ndarray
    v_minus: np.ndarray
    v_plus: np.ndarray
    constraint: int
    name: str
    kind: ImpactKind = ImpactKind.IMPACT
    impulse: np.ndarray | None = None
    impulse_normal: float | None = None
    impulse_tangent: np.ndarray | None = None
    regime: ImpactRegime | None = None


class ContactStart(enum.Enum):
    """How a persistent contact (a :class:`Contact` record) began."""

    #: an accumulating impact sequence (chattering) was completed at its accumulation time
    ZENO = "zeno"
    #: the motion started, or landed after a lift-off elsewhere, on the surface with zero
    #: normal relative velocity and a compressive contact force
    DIRECT = "direct"
    #: a plastic or inelastic impact left zero normal relative velocity
    IMPACT = "impact"


class ContactEnd(enum.Enum):
    """How a persistent contact (a :class:`Contact` record) ended."""

    #: the normal force λ fell to zero and the bodies separated
    LIFT_OFF = "lift_off"
    #: the run reached the end of ``t_span`` still in contact
    END_OF_RUN = "end_of_run"
    #: an impact on another constraint ended it by separating this one
    IMPACT = "impact"
    #: the run stopped (terminal event, ``max_impacts``, an error) while in contact
    STOPPED = "stopped"


class SlipState(enum.Enum):
    """Tangential state of a frictional contact during a :class:`SlipInterval`."""

    #: the contact point slides; friction opposes the slip velocity with magnitude μλ
    SLIP = "slip"
    #: the slip velocity is zero and the contact force stays inside the friction cone
    STICK = "stick"


def _check_times(t_start, t_end, what: str) -> tuple[float, float]:
    t0 = check_real(t_start, "t_start")
    t1 = check_real(t_end, "t_end")
    if not t1 >= t0:
        raise ValueError(f"{what} must end after it starts; got t_start={t0!r}, t_end={t1!r}.")
    return t0, t1


def _check_enum(value, enum_type, name: str):
    if not isinstance(value, enum_type):
        raise ValueError(f"`{name}` must be a hybrid.{enum_type.__name__}; got {value!r}.")
    return value


@dataclass(frozen=True)
class SlipInterval:
    """A time interval of one tangential state inside a :class:`Contact`.

    Attributes
    ----------
    t_start, t_end : float
        Start and end of the interval, t_start ≤ t_end.
    state : SlipState
        SLIP or STICK.
    """

    t_start: float
    t_end: float
    state: SlipState

    def __post_init__(self):
        t0, t1 = _check_times(self.t_start, self.t_end, "a slip interval")
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)
        _check_enum(self.state, SlipState, "state")


@dataclass(frozen=True)
class Contact:
    """One phase of persistent contact on one constraint (f = 0 held, force λ ≥ 0).

    Attributes
    ----------
    constraint : int
        Index of the constraint in ``system.constraints``.
    name : str
        The constraint's name.
    t_start, t_end : float
        Start and end of the contact phase, t_start ≤ t_end.
    ended_by : ContactEnd
        LIFT_OFF, END_OF_RUN, IMPACT (an impact elsewhere separated it) or STOPPED.
    entered_by : ContactStart
        ZENO (a chattering sequence completed), DIRECT or IMPACT.
    slip : tuple of SlipInterval
        The tangential states of a frictional contact, in time order, inside
        [t_start, t_end]; empty for a frictionless one.
    """

    constraint: int
    name: str
    t_start: float
    t_end: float
    ended_by: ContactEnd
    entered_by: ContactStart
    slip: tuple[SlipInterval, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "constraint", check_index(self.constraint, "constraint"))
        check_str(self.name, "name")
        t0, t1 = _check_times(self.t_start, self.t_end, "a contact")
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)
        _check_enum(self.ended_by, ContactEnd, "ended_by")
        _check_enum(self.entered_by, ContactStart, "entered_by")
        slip = tuple(self.slip)
        last = t0
        for k, iv in enumerate(slip):
            if not isinstance(iv, SlipInterval):
                raise ValueError(f"`slip[{k}]` must be a hybrid.SlipInterval; got "
                                 f"{type(iv).__name__}.")
            if iv.t_start < last or iv.t_end > t1:
                raise ValueError(f"`slip[{k}]` = [{iv.t_start!r}, {iv.t_end!r}] must lie inside "
                                 f"the contact [{t0!r}, {t1!r}], after the previous interval.")
            last = iv.t_end
        object.__setattr__(self, "slip", slip)

    @property
    def duration(self) -> float:
        """t_end − t_start."""
        return self.t_end - self.t_start


class Trajectory:
    """The record of a simulation.

    Parameters
    ----------
    t, q, v, impacts, status, message, dense, events
        As the attributes below; `dense` is the :class:`~hybrid._dense.PiecewiseChebyshev`
        of y = (q, v), dimension 2n, covering [t[0], t[-1]], or None for a run simulated
        with ``dense=False`` (no dense output and no contact forces are stored).
    contacts : sequence of Contact, optional
        The persistent-contact phases.
    contact_force : PiecewiseChebyshev, optional
        The normal contact forces λ of all m constraints, dimension m, with pieces covering
        only the contact phases (it is 0 elsewhere).
    n_constraints : int, optional
        m, the number of constraints of the system (taken from `contact_force` when given).

    Attributes
    ----------
    t : ndarray, shape (k,)
        Output times: every solver step, and each impact time twice (both sides). With
        ``simulate(..., dense=False)``: only the start, both sides of each impact, the
        contact starts and ends (mode changes), event stops and the end.
    q, v : ndarray, shape (k, n)
        Configuration and velocity at ``t``.
    impacts : list of Impact
    events : list of EventRecord
        Recorded crossings of the ``events`` passed to :func:`simulate`.
    contacts : tuple of Contact
        Phases of persistent contact, in order of their start.
    status : Status
    message : str

    Calling ``traj(t)`` returns ``(q, v)`` anywhere in the simulated span from the dense output
    (shapes (n,) for scalar t, (k, n) for an array); at an impact time it returns the right
    limit (the post-impact velocity), at the final time the last recorded state (after a
    final impact: the post-impact state). ``traj.contact_force(t)`` gives the normal forces.
    """

    def __init__(self, t, q, v, impacts, status: Status, message: str,
                 dense: PiecewiseChebyshev | None, events=(), *, contacts=(),
                 contact_force=None,
                 n_constraints=None):
        self.t = np.asarray(t, dtype=float)
        self.q = np.asarray(q, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self.impacts = list(impacts)
        self.status = Status(status)
        self.message = str(message)
        if dense is not None and not isinstance(dense, PiecewiseChebyshev):
            raise ValueError("`dense` must be a PiecewiseChebyshev or None; got "
                             f"{type(dense).__name__}.")
        self._dense = dense
        self.events = list(events)
        self.contacts = tuple(contacts)
        for k, c in enumerate(self.contacts):
            if not isinstance(c, Contact):
                raise ValueError(f"`contacts[{k}]` must be a hybrid.Contact; got "
                                 f"{type(c).__name__}.")
        if n_constraints is not None:
            n_constraints = check_int(n_constraints, "n_constraints", 0)
        if contact_force is not None:
            if not isinstance(contact_force, PiecewiseChebyshev):
                raise ValueError("`contact_force` must be a PiecewiseChebyshev or None; got "
                                 f"{type(contact_force).__name__}.")
            if n_constraints is not None and contact_force.dim != n_constraints:
                raise ValueError(f"`contact_force` has dimension {contact_force.dim} but "
                                 f"`n_constraints` is {n_constraints}.")
            n_constraints = contact_force.dim
        elif n_constraints is not None:
            contact_force = PiecewiseChebyshev(n_constraints)
        self._force = contact_force
        self._n_constraints = n_constraints
        if n_constraints is not None:
            for k, c in enumerate(self.contacts):
                if c.constraint >= n_constraints:
                    raise ValueError(f"`contacts[{k}].constraint` must index one of the "
                                     f"{n_constraints} constraints; got {c.constraint}.")

    @property
    def dim(self) -> int:
        """Number of degrees of freedom n."""
        return self.q.shape[1]

    @property
    def has_dense(self) -> bool:
        """Whether the dense output is stored (False for a run with ``dense=False``)."""
        return self._dense is not None

    def _require_dense(self, what: str) -> None:
        if self._dense is None:
            raise ValueError(f"this trajectory was simulated with dense=False: it stores only "
                             f"its transitions (the records at the start, both sides of each "
                             f"impact, contact starts and ends and the end), no dense output; "
                             f"{what} needs simulate(..., dense=True).")

    @property
    def n_constraints(self) -> int | None:
        """Number of constraints m of the simulated system.

        None when the record does not say (a file of format version 1).
        """
        return self._n_constraints

    @property
    def span(self) -> tuple[float, float]:
        """(t[0], t[-1]): the simulated time interval."""
        return float(self.t[0]), float(self.t[-1])

    @property
    def success(self) -> bool:
        """True when the run reached the end of its span."""
        return self.status is Status.COMPLETED

    @property
    def impact_times(self) -> np.ndarray:
        """Times of the recorded impacts (grazing contacts excluded), shape (m,)."""
        return np.array([i.t for i in self.impacts if i.kind is not ImpactKind.GRAZING])

    def _times(self, t) -> np.ndarray:
        """`t` as a validated 1-d float array inside the simulated span."""
        tt = validate_times(t)
        lo, hi = self.span
        outside = (tt < lo) | (tt > hi)
        if np.any(outside):
            raise ValueError(f"`t` must lie in the simulated span [{lo!r}, {hi!r}]; got "
                             f"{tt[outside][0]!r}.")
        return tt

    def __call__(self, t):
        """(q, v) at `t`: shapes (n,), (n,) for a scalar, (k, n), (k, n) for shape (k,).

        Right limits: the post-impact state at an impact time, and at the final time the
        last recorded state (the post-impact state when the run ended at an impact).
        Raises a ValueError outside the span, or for a run simulated with ``dense=False``.
        """
        self._require_dense("evaluating traj(t)")
        assert self._dense is not None
        tt = self._times(t)
        n = self.dim
        at_end = tt == self.t[-1]
        y = np.empty((tt.size, 2 * n))
        if not np.all(at_end):
            y[~at_end] = self._dense(tt[~at_end])
        y[at_end] = np.concatenate((self.q[-1], self.v[-1]))
        if np.ndim(t) == 0:
            y = y[0]
        return y[..., :n], y[..., n:]

    def contact_force(self, t) -> np.ndarray:
        """Normal contact forces λ of all m constraints at `t` (0 where not in contact).

        Parameters
        ----------
        t : float or array_like, shape (k,)
            Times in the simulated span.

        Returns
        -------
        ndarray, shape (m,) for a scalar `t`, (k, m) for an array
            λ ≥ 0 of each constraint during its contact phases, 0 in flight; right limits
            at the ends of contact phases.

        Raises
        ------
        ValueError
            If `t` is outside the simulated span, the record does not know m (a file of
            format version 1, which predates contact records), or the run was simulated with
            ``dense=False``.
        """
        self._require_dense("traj.contact_force(t)")
        tt = self._times(t)
        if self._force is None:
            raise ValueError("this trajectory does not record the number of constraints of its "
                             "system (a file of format version 1, written before contact "
                             "records, or a Trajectory built without `n_constraints`): no "
                             "contact forces to evaluate.")
        out = self._force(tt, fill=0.0, closed_at=self.t[-1])
        return out[0] if np.ndim(t) == 0 else out

    def __repr__(self) -> str:
        extra = f", contacts={len(self.contacts)}" if self.contacts else ""
        return (f"Trajectory(t=[{self.t[0]:.6g}, {self.t[-1]:.6g}], dim={self.dim}, "
                f"impacts={len(self.impacts)}{extra}, status={self.status.name})")

    # --- persistence (hybrid/_io.py) ---------------------------------------------------
    def save(self, path) -> Path:
        """Save to a ``.npz`` file (no pickling, format version 4); returns the path.

        Stores everything :meth:`load` needs to restore an equivalent trajectory (the
        samples, impacts, events, contacts with their slip intervals, status, message, the
        dense output and the contact forces), with a ``format_version``.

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
        from ._io import save_trajectory

        return save_trajectory(self, path)

    @classmethod
    def load(cls, path) -> Trajectory:
        """Load a trajectory written by :meth:`save` (format version 1 to 4), validated.

        Parameters
        ----------
        path : str or path-like
            A ``.npz`` file written by :meth:`save` (read without pickling), or the name
            :meth:`save` was given: ``.npz`` is appended when `path` does not end with it and
            is not a file itself, but the name with ``.npz`` is.

        Returns
        -------
        Trajectory
            With the same samples, impacts, events, contacts, status, message, dense output
            and contact forces (bit for bit). A version-1 file has no contacts and an unknown
            number of constraints.

        Raises
        ------
        FileNotFoundError
            If there is no such file (nor one with ``.npz`` appended), as :func:`numpy.load`.
        ValueError
            Naming the file, for anything it cannot use: not a path, a directory, an empty,
            truncated or corrupt file, a foreign ``.npz`` (or one with a member that is not a
            ``.npy`` array), missing keys, wrong dtypes or shapes, non-finite values, unknown
            enum values, an inconsistent dense output, or a format version newer than this
            library reads.
        """
        from ._io import load_trajectory

        return load_trajectory(path)
