"""Engine configuration: :class:`EngineOptions` and :class:`ContactHandling`."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from .._validate import check_bool, check_int, check_interval, check_optional_positive

__all__ = ["ContactHandling", "EngineOptions"]


class ContactHandling(enum.Enum):
    """What the engine does when a motion comes to rest on a surface."""

    #: continue in the contact mode: Zeno sequences are completed, contacts held (λ ≥ 0),
    #: lift-off, sliding and sticking followed (the default)
    FOLLOW = "follow"
    #: the old ending: stop with Status.ZENO (accumulating impacts) or Status.CONTACT
    STOP = "stop"


@dataclass(frozen=True)
class EngineOptions:
    """Tuning of event handling and of the contact mode (the defaults suit most systems).

    Parameters
    ----------
    grazing_rtol : float
        An impact is *grazing* (recorded, no impulse) when |ḟ₋| ≤ grazing_rtol · |N| |v_rel|
        (norms in the metric of A: the incidence angle is below `grazing_rtol` radians).
    simultaneity_rtol : float
        Crossings within ``simultaneity_rtol · max(1, |t|)`` of the first one in a step are
        simultaneous. With every other constraint touching the surface at that instant
        they are resolved sequentially in constraint-index order, sweeping until none still
        approaches (ḟ < 0); each impact is recorded with kind SIMULTANEOUS.
    zeno_impacts : int
        Zeno (chattering) is declared after this many consecutive impacts on one constraint
        with shrinking intervals...
    zeno_speed_ratio : float
        ...once the separation speed ḟ₊ has fallen below this fraction of its value at the
        start of that run of shrinking intervals.
    project : bool
        Project the impact configuration onto f = 0 (one Newton step along N).
    sample_spacing : float, optional
        Longest time between two guard samples. Features of f(t, q(t)) shorter than this
        can be missed (as with any sampled event detection), so it must resolve the time scale
        of moving constraints. Default: ``system.period / 8`` between the even samples of a
        step (the odd ones check them) for periodically forced systems, otherwise only the
        solver's own steps (`flow.samples` points per step).
    contact : ContactHandling
        FOLLOW (default): persistent contact is a mode of the engine. STOP: the run ends
        with Status.ZENO or Status.CONTACT where a contact would begin (the behaviour
        before the contact mode).
    contact_vtol : float
        A constraint at f = 0 is *touching* (a contact candidate) when its relative normal
        speed |ḟ| ≤ contact_vtol · (|N| |v_rel| + |N| |w|), norms in the metric of A.
    max_samples : int
        Most Chebyshev–Lobatto samples per guard piece; a longer solver step is scanned in
        consecutive pieces (bounded memory and time per piece whatever the step length).
    """

    grazing_rtol: float = 1e-8
    simultaneity_rtol: float = 1e-12
    zeno_impacts: int = 10
    zeno_speed_ratio: float = 1e-3
    project: bool = True
    sample_spacing: float | None = None
    contact: ContactHandling = ContactHandling.FOLLOW
    contact_vtol: float = 1e-9
    max_samples: int = 129

    def __post_init__(self):
        object.__setattr__(self, "sample_spacing",
                           check_optional_positive(self.sample_spacing, "sample_spacing"))
        for name in ("grazing_rtol", "simultaneity_rtol", "zeno_speed_ratio", "contact_vtol"):
            object.__setattr__(self, name, check_interval(getattr(self, name), name, 0.0, 1.0,
                                                          open_hi=True))
        object.__setattr__(self, "zeno_impacts", check_int(self.zeno_impacts, "zeno_impacts", 2))
        object.__setattr__(self, "max_samples", check_int(self.max_samples, "max_samples", 17))
        object.__setattr__(self, "project", check_bool(self.project, "project"))
        if not isinstance(self.contact, ContactHandling):
            raise ValueError("`contact` must be a hybrid.ContactHandling (FOLLOW or STOP); "
                             f"got {self.contact!r}.")
