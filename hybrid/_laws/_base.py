"""The impact-law interface.

An impact law maps the pre-impact velocity relative to the constraint surface to the
post-impact one, at fixed configuration, in the metric of the mass matrix:

    v_rel_plus = law(A, grad_f, v_rel, tangent=None)

The public template method :meth:`ImpactLaw.__call__` validates the arguments, builds the
:class:`~hybrid._metric.ContactFrame` (N = A⁻¹∇f, |N|², the optional tangent rows T) and calls
the abstract hook :meth:`ImpactLaw._post_velocity`. :meth:`ImpactLaw.resolve` also reports the
tangential regime of laws that have regimes (hook :meth:`ImpactLaw._resolve`). Laws are
leaves: they import nothing from the engine.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .._metric import ContactFrame, check_vector
from .._trajectory import ImpactRegime
from .._validate import all_finite, check_int

__all__ = ["ImpactLaw", "ImpactResult"]


@dataclass(frozen=True)
class ImpactResult:
    """The outcome of one application of an impact law.

    Attributes
    ----------
    v_plus : ndarray, shape (n,)
        Post-impact relative velocity.
    regime : ImpactRegime or None
        Tangential regime (slip, stick, reversal) for laws that have regimes, else None.
    """

    v_plus: np.ndarray
    regime: ImpactRegime | None = None


class ImpactLaw(ABC):
    """Base class of impact laws ``v_rel_plus = law(A, grad_f, v_rel)``.

    Subclasses implement :meth:`_post_velocity`; they may override :meth:`_jacobian` with an
    exact derivative (the default is a central finite difference), :meth:`_resolve` when they
    report a tangential regime (the default reports None), and :meth:`check_dimension` when
    they need a minimum number of degrees of freedom.
    """

    @property
    def zeno_friction(self) -> float | None:
        """Coulomb coefficient of the law's limit under accumulating impacts; None: none.

        When impacts accumulate on a constraint (Zeno), the engine completes the sequence and
        holds the contact from the last impact t_k; over [t_k, t∞] the motion is the limit of
        the impacts, and friction of the contact (``Constraint.friction``) starts only at the
        accumulation time t∞. The default, None, is a law whose impacts leave the tangential
        velocity (in the metric of A) unchanged: Newton's, and any law without tangential
        impulse in that limit, so the limit is frictionless. A Coulomb impact law returns its
        μ: each impact's tangential impulse is bounded by μ times its normal impulse, and so
        is their sum.
        """
        return None

    def check_dimension(self, n) -> None:
        """Check that the law applies to a system with `n` degrees of freedom.

        :func:`~hybrid.simulate` calls it for every constraint before the run starts, so a law
        that cannot act in dimension n fails there, not at the first impact. The default
        accepts every n ≥ 1.

        Parameters
        ----------
        n : int
            Number of degrees of freedom of the system, ≥ 1.

        Raises
        ------
        ValueError
            If `n` is not an int ≥ 1, or the law does not apply in dimension `n`.
        """
        check_int(n, "n", 1)

    def __call__(self, A, grad_f, v_rel, tangent=None) -> np.ndarray:
        """Post-impact relative velocity.

        Parameters
        ----------
        A : array_like, shape (n, n)
            Mass matrix A(q°) at the impact configuration (symmetric positive definite).
        grad_f : array_like, shape (n,)
            Gradient of the constraint f at the impact, nonzero.
        v_rel : array_like, shape (n,)
            Pre-impact generalized velocity relative to the constraint surface.
        tangent : array_like, shape (n,) or (k, n), optional
            Contact geometry: the Jacobian of the contact point's tangential displacement
            (k = 1 planar, 2 spatial), as ``Constraint.tangent`` returns it. Laws that work in
            the A-metric ignore it; :class:`~hybrid.CoulombImpact` and
            :class:`~hybrid.RoughImpact` (relief on the physical surface) use it.

        Returns
        -------
        v_rel_plus : ndarray, shape (n,)
            Post-impact relative velocity.
        """
        frame, v = self._frame(A, grad_f, v_rel, tangent)
        return self.post_velocity(frame, v)

    @staticmethod
    def _frame(A, grad_f, v_rel, tangent) -> tuple[ContactFrame, np.ndarray]:
        frame = ContactFrame.from_metric(A, grad_f, tangent)
        return frame, check_vector(v_rel, "v_rel", frame.grad.shape[0])

    def resolve(self, frame: ContactFrame, v_rel: np.ndarray) -> ImpactResult:
        """Post-impact relative velocity and tangential regime for a validated frame.

        The engine calls this with the frame it has built once per impact.

        Parameters
        ----------
        frame : ContactFrame
        v_rel : ndarray, shape (n,)

        Returns
        -------
        ImpactResult
        """
        self.check_dimension(v_rel.shape[0])
        result = self._resolve(frame, v_rel)
        out = np.asarray(result.v_plus, dtype=float)
        if out.shape != v_rel.shape or not all_finite(out):
            raise ValueError(f"impact law {type(self).__name__} returned an invalid velocity "
                             f"{out!r} for v_rel={v_rel!r}.")
        return ImpactResult(out, result.regime)

    def post_velocity(self, frame: ContactFrame, v_rel: np.ndarray) -> np.ndarray:
        """Post-impact relative velocity for an already built (validated) contact frame.

        User code normally calls the law itself, ``law(A, grad_f, v_rel)``.

        Parameters
        ----------
        frame : ContactFrame
        v_rel : ndarray, shape (n,)

        Returns
        -------
        ndarray, shape (n,)
        """
        return self.resolve(frame, v_rel).v_plus

    def jacobian(self, A, grad_f, v_rel, tangent=None) -> np.ndarray:
        """Derivative ∂v_rel_plus / ∂v_rel at fixed A, ∇f (and tangent rows).

        Parameters
        ----------
        A : array_like, shape (n, n)
        grad_f : array_like, shape (n,)
        v_rel : array_like, shape (n,)
        tangent : array_like, shape (n,) or (k, n), optional
            As in :meth:`__call__`.

        Returns
        -------
        J : ndarray, shape (n, n)
            ``J[i, j] = ∂(v_rel_plus)_i / ∂(v_rel)_j``.
        """
        frame, v = self._frame(A, grad_f, v_rel, tangent)
        return self.frame_jacobian(frame, v)

    def frame_jacobian(self, frame: ContactFrame, v_rel: np.ndarray) -> np.ndarray:
        """∂v_rel_plus / ∂v_rel for an already built (validated) contact frame, shape (n, n).

        Parameters
        ----------
        frame : ContactFrame
        v_rel : ndarray, shape (n,)

        Returns
        -------
        ndarray, shape (n, n)
        """
        self.check_dimension(v_rel.shape[0])
        return np.asarray(self._jacobian(frame, v_rel), dtype=float)

    @abstractmethod
    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        """Hook: the post-impact relative velocity for a validated frame and velocity."""

    def _resolve(self, frame: ContactFrame, v: np.ndarray) -> ImpactResult:
        """Hook: velocity and regime; the default has no regime (None)."""
        return ImpactResult(self._post_velocity(frame, v), None)

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        """Hook: ∂v₊/∂v₋; default central differences with a relative step (error ~1e-10)."""
        n = v.shape[0]
        scale = max(float(np.sqrt(frame.dot(v, v))), np.finfo(float).tiny)
        h = 1e-6 * scale / np.sqrt(np.diag(frame.A))
        J = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h[j]
            J[:, j] = (self._post_velocity(frame, v + e)
                       - self._post_velocity(frame, v - e)) / (2 * h[j])
        return J
