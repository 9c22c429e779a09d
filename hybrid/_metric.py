"""The kinetic metric (a, b) = aᵀ A b and the contact frame of one constraint.

Every impact law works in the metric of the mass matrix A(q°) (paper eq. 2.1): the normal to
the constraint surface f = 0 is N = A⁻¹ ∇f (not ∇f), and "tangential" means A-orthogonal to N.
Computing jumps this way makes them independent of the choice of generalized coordinates.

A constraint may also give its *contact geometry* (``Constraint(..., tangent=...)``): the rows
T of the Jacobian of the contact point's tangential displacement. The frame then carries T, and
the contact Jacobian G = [∇f; T] with its Delassus matrix W = G A⁻¹ Gᵀ. Without T, the tangent
space is the A-orthogonal complement of N (:func:`complement_tangent`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import check_vector

__all__ = ["ContactFrame", "check_mass_matrix", "check_vector", "complement_tangent",
           "householder_complement"]

_SYMMETRY_RTOL = 1e-10
#: smallest eigenvalue of the normalized Delassus matrix of [∇f; T] accepted as independent
_INDEPENDENCE_TOL = 1e-10


def householder_complement(u: np.ndarray) -> np.ndarray:
    """Orthonormal basis, shape (n, n−1), of the complement of the unit vector `u`.

    Parameters
    ----------
    u : ndarray, shape (n,)
        Unit vector (Euclidean norm 1).

    Returns
    -------
    ndarray, shape (n, n − 1)
        Columns orthonormal and orthogonal to `u` (the columns of a Householder reflection
        that maps `u` to ∓e_k, with column k removed).
    """
    n = u.shape[0]
    e = np.zeros(n)
    k = int(np.argmax(np.abs(u)))
    e[k] = 1.0
    h = u + np.copysign(1.0, u[k]) * e
    H = np.eye(n) - 2.0 * np.outer(h, h) / (h @ h)
    return np.delete(H, k, axis=1)


def complement_tangent(L: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """The default tangent rows: the A-orthogonal complement of N = A⁻¹∇f, shape (n−1, n).

    T = |N| Bᵀ Lᵀ with A = L Lᵀ and B an orthonormal basis of (L⁻¹∇f)^⊥, so that
    T A⁻¹ ∇f = 0 and T A⁻¹ Tᵀ = |N|² I: the Delassus matrix of [∇f; T] is |N|² I. For a
    point mass these rows are the unit tangent directions of the surface.

    Parameters
    ----------
    L : ndarray, shape (n, n)
        Lower Cholesky factor of A.
    grad : ndarray, shape (n,)
        ∇f, nonzero.

    Returns
    -------
    ndarray, shape (n − 1, n)
    """
    y = np.linalg.solve(L, grad)
    ny = float(np.sqrt(y @ y))
    return ny * (householder_complement(y / ny).T @ L.T)


def _check_tangent(tangent, L: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """`tangent` as a finite array of shape (k, n), k ∈ {1, 2}, independent of ∇f in A⁻¹."""
    n = grad.shape[0]
    try:
        T = np.array(tangent, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`tangent` must be an array of real numbers of shape ({n},) or "
                         f"(k, {n}); got {tangent!r}.") from None
    if T.ndim == 1:
        T = T[None, :]
    if T.ndim != 2 or T.shape[1] != n or not 1 <= T.shape[0] <= min(2, max(n - 1, 1)):
        raise ValueError(f"`tangent` must have shape ({n},) or (k, {n}) with k = 1 or 2 "
                         f"(k ≤ n − 1); got shape {np.shape(tangent)}.")
    if not np.all(np.isfinite(T)):
        raise ValueError("`tangent` must be finite; got non-finite entries.")
    Y = np.linalg.solve(L, np.vstack([grad, T]).T)
    norms = np.sqrt(np.sum(Y * Y, axis=0))
    if not np.all(norms[1:] > 0.0):
        raise ValueError("`tangent` rows must be nonzero; got a zero row.")
    Yn = Y / norms
    smallest = float(np.linalg.eigvalsh(Yn.T @ Yn)[0])
    if not smallest > _INDEPENDENCE_TOL:
        raise ValueError("`tangent` rows must be linearly independent of `grad_f` and of each "
                         "other in the metric of A⁻¹ (a row parallel to the normal has no "
                         "tangential part); got smallest normalized Delassus eigenvalue "
                         f"{smallest:.3g}.")
    return T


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
    tangent : ndarray, shape (k, n), or None
        Contact geometry given by the constraint (k = 1 planar, 2 spatial; a planar row of
        shape (n,) is stored as (1, n)): the Jacobian of the contact point's tangential
        displacement. None: the tangent space is the A-orthogonal complement of N. Laws that
        work in the A-metric (Newton, ViscousFriction, KelvinVoigt) ignore it; CoulombImpact
        and RoughImpact (its relief then lives on the physical surface) use it.
    """

    A: np.ndarray
    grad: np.ndarray
    N: np.ndarray
    norm2: float
    tangent: np.ndarray | None = None

    @classmethod
    def from_metric(cls, A, grad_f, tangent=None) -> ContactFrame:
        """Build the frame from A, ∇f and optionally the tangent rows, validating all.

        Parameters
        ----------
        A : array_like, shape (n, n)
            Mass matrix at the contact configuration (symmetric positive definite).
        grad_f : array_like, shape (n,)
            Gradient ∇f of the constraint there; must be nonzero.
        tangent : array_like, shape (n,) or (k, n), optional
            Tangent rows of the contact point (k = 1 or 2, k ≤ n − 1).

        Returns
        -------
        ContactFrame

        Raises
        ------
        ValueError
            If `grad_f` is not a finite vector, if `A` is not a finite symmetric positive
            definite matrix of shape (n, n), if `grad_f` is zero, or if `tangent` is not a
            finite array of shape (n,) or (k, n) whose rows are independent of `grad_f` in
            the metric of A⁻¹.
        """
        grad = check_vector(grad_f, "grad_f")
        L = check_mass_matrix(A, grad.shape[0], name="A")
        return cls.from_cholesky(A, L, grad, tangent)

    @classmethod
    def from_cholesky(cls, A, L, grad, tangent=None) -> ContactFrame:
        """Build the frame from A, its (already validated) Cholesky factor L and ∇f.

        Parameters
        ----------
        A : array_like, shape (n, n)
            Mass matrix at the contact configuration.
        L : ndarray, shape (n, n)
            Lower Cholesky factor of `A`, ``A = L Lᵀ``; not checked.
        grad : array_like, shape (n,)
            Gradient ∇f of the constraint; must be nonzero.
        tangent : array_like, shape (n,) or (k, n), optional
            Tangent rows of the contact point (validated as in :meth:`from_metric`).

        Returns
        -------
        ContactFrame

        Raises
        ------
        ValueError
            If `grad` is the zero vector (|N|² = 0), or `tangent` is invalid.
        """
        grad = np.asarray(grad, dtype=float)
        y = np.linalg.solve(L, grad) if L.shape[0] > 1 else grad / L[0, 0]
        norm2 = float(y @ y)
        if not norm2 > 0.0:
            raise ValueError("`grad_f` must be nonzero at an impact; got the zero vector.")
        N = np.linalg.solve(L.T, y) if L.shape[0] > 1 else y / L[0, 0]
        T = None if tangent is None else _check_tangent(tangent, L, grad)
        return cls(np.asarray(A, dtype=float), grad, N, norm2, T)

    def contact_rows(self) -> np.ndarray:
        """The contact Jacobian G = [∇f; T], shape (1 + k, n).

        T is the constraint's `tangent` when given, else the A-orthogonal complement of N
        (:func:`complement_tangent`, k = n − 1).
        """
        if self.tangent is not None:
            return np.vstack([self.grad, self.tangent])
        return np.vstack([self.grad, complement_tangent(np.linalg.cholesky(self.A), self.grad)])

    def impulse_components(self, dv) -> tuple[np.ndarray, float, np.ndarray | None]:
        """The generalized impulse of a velocity jump and its contact components.

        The contact components P = (P_n, P_t) are those of the A⁻¹-orthogonal projection of
        the generalized impulse A Δv onto the span of the contact rows: W P = G Δv with
        G = [∇f; T], W = G A⁻¹ Gᵀ (exact when the impulse acts at the contact point,
        A Δv = Gᵀ P). Without `tangent`, P_n = ∇f·Δv / |N|² (the normal part) and P_t is None.

        Parameters
        ----------
        dv : array_like, shape (n,)
            Velocity jump v⁺ − v⁻.

        Returns
        -------
        impulse : ndarray, shape (n,)
            A Δv.
        normal : float
            P_n.
        tangential : ndarray, shape (k,), or None
            P_t (None without `tangent`).
        """
        dv = np.asarray(dv, dtype=float)
        impulse = self.A @ dv
        if self.tangent is None:
            return impulse, float(self.grad @ dv) / self.norm2, None
        G = np.vstack([self.grad, self.tangent])
        W = G @ np.linalg.solve(self.A, G.T)
        P = np.linalg.solve(0.5 * (W + W.T), G @ dv)
        return impulse, float(P[0]), P[1:]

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
