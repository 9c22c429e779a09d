"""The kinetic metric (a, b) = aᵀ A b and the contact frame of one constraint.

Every impact law works in the metric of the mass matrix A(q°) (paper eq. 2.1): the normal to
the constraint surface f = 0 is N = A⁻¹ ∇f (not ∇f), and "tangential" means A-orthogonal to N.
Computing jumps this way makes them independent of the choice of generalized coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import check_vector

__all__ = ["ContactFrame", "check_mass_matrix", "check_vector"]

_SYMMETRY_RTOL = 1e-10


def check_mass_matrix(A, n: int | None = None, name: str = "mass", where="") -> np.ndarray:
    """Validate a mass matrix and return its lower Cholesky factor.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Candidate mass matrix: must be finite, square, symmetric and positive definite.
    n : int, optional
        Expected dimension.
    name : str
        Name used in error messages.
    where : str or callable returning str
        Context appended to error messages (e.g. ``" at t=0.3, q=[...]"``); a callable is
        only called when there is an error to report (formatting arrays is not free).

    Returns
    -------
    L : ndarray, shape (n, n)
        Lower-triangular Cholesky factor, ``A = L Lᵀ``.
    """
    if callable(where):
        try:
            return check_mass_matrix(A, n, name)
        except ValueError as err:
            raise ValueError(f"{str(err)[:-1]}{where()}.") from None
    try:
        A = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a matrix of real numbers; got {A!r}{where}.") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"`{name}` must be a square matrix of size n >= 1; got shape "
                         f"{A.shape}{where}.")
    if n is not None and A.shape[0] != n:
        raise ValueError(f"`{name}` must have shape ({n}, {n}); got shape {A.shape}{where}.")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"`{name}` must be finite; got non-finite entries{where}.")
    scale = np.max(np.abs(A)) if A.size else 0.0
    if np.max(np.abs(A - A.T), initial=0.0) > _SYMMETRY_RTOL * scale:
        raise ValueError(f"`{name}` must be symmetric; got |A - Aᵀ| = "
                         f"{np.max(np.abs(A - A.T)):.3g}{where}.")
    try:
        return np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(A).min()
        raise ValueError(f"`{name}` must be positive definite; got smallest eigenvalue "
                         f"{eig:.3g}{where}.") from None


@dataclass(frozen=True)
class ContactFrame:
    """Geometry of one contact in the kinetic metric.

    Attributes
    ----------
    A : ndarray, shape (n, n)
        Mass matrix at the contact configuration.
    grad : ndarray, shape (n,)
        Gradient ∇f of the constraint.
    N : ndarray, shape (n,)
        Normal N = A⁻¹∇f (points into f > 0).
    norm2 : float
        |N|² = (N, N) = ∇fᵀ A⁻¹ ∇f.
    """

    A: np.ndarray
    grad: np.ndarray
    N: np.ndarray
    norm2: float

    @classmethod
    def from_metric(cls, A, grad_f) -> ContactFrame:
        """Build the frame from A and ∇f, validating both.

        Parameters
        ----------
        A : array_like, shape (n, n)
            Mass matrix at the contact configuration (symmetric positive definite).
        grad_f : array_like, shape (n,)
            Gradient ∇f of the constraint there; must be nonzero.

        Returns
        -------
        ContactFrame

        Raises
        ------
        ValueError
            If `grad_f` is not a finite vector, if `A` is not a finite symmetric positive
            definite matrix of shape (n, n), or if `grad_f` is zero.
        """
        grad = check_vector(grad_f, "grad_f")
        L = check_mass_matrix(A, grad.shape[0], name="A")
        return cls.from_cholesky(A, L, grad)

    @classmethod
    def from_cholesky(cls, A, L, grad) -> ContactFrame:
        """Build the frame from A, its (already validated) Cholesky factor L and ∇f.

        Parameters
        ----------
        A : array_like, shape (n, n)
            Mass matrix at the contact configuration.
        L : ndarray, shape (n, n)
            Lower Cholesky factor of `A`, ``A = L Lᵀ``; not checked.
        grad : array_like, shape (n,)
            Gradient ∇f of the constraint; must be nonzero.

        Returns
        -------
        ContactFrame

        Raises
        ------
        ValueError
            If `grad` is the zero vector (|N|² = 0).
        """
        grad = np.asarray(grad, dtype=float)
        y = np.linalg.solve(L, grad) if L.shape[0] > 1 else grad / L[0, 0]
        norm2 = float(y @ y)
        if not norm2 > 0.0:
            raise ValueError("`grad_f` must be nonzero at an impact; got the zero vector.")
        N = np.linalg.solve(L.T, y) if L.shape[0] > 1 else y / L[0, 0]
        return cls(np.asarray(A, dtype=float), grad, N, norm2)

    @property
    def n(self) -> np.ndarray:
        """Unit normal n = N / |N|, shape (n,)."""
        return self.N / np.sqrt(self.norm2)

    def dot(self, a, b) -> float:
        """Metric inner product (a, b) = aᵀ A b.

        Parameters
        ----------
        a, b : array_like, shape (n,)

        Returns
        -------
        float
        """
        return float(np.asarray(a) @ self.A @ np.asarray(b))

    def normal_speed(self, v) -> float:
        """Normal speed ḟ = ∇f·v = (N, v).

        Parameters
        ----------
        v : array_like, shape (n,)
            Velocity (relative to the surface).

        Returns
        -------
        float
            ḟ; negative when approaching the surface.
        """
        return float(self.grad @ v)

    def project(self, q, gap: float) -> np.ndarray:
        """One Newton step from q onto f = 0 along N (the metric-orthogonal direction).

        Parameters
        ----------
        q : ndarray, shape (n,)
        gap : float
            f at q.

        Returns
        -------
        ndarray, shape (n,)
            q − f / |N|² · N.
        """
        return np.asarray(q, dtype=float) - gap / self.norm2 * self.N

    def split(self, v) -> tuple[np.ndarray, np.ndarray]:
        """Split v into its normal part (along N) and its A-orthogonal tangential part.

        Parameters
        ----------
        v : array_like, shape (n,)
            Velocity (relative to the surface).

        Returns
        -------
        vn : ndarray, shape (n,)
            Normal part (∇f·v / |N|²) N.
        vt : ndarray, shape (n,)
            Tangential part v − vn, with (vt, N) = ∇f·vt = 0.
        """
        v = np.asarray(v, dtype=float)
        vn = (self.grad @ v) / self.norm2 * self.N
        return vn, v - vn
