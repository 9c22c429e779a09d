"""Contact geometry from a contact point p(t, q): world normal, tangent rows, surface velocity.

Batched numpy on a leading axis of m states (a single state is a batch of one). With the
contact point's Jacobian J = ∂p/∂q, shape (d, n), d = 2 (planar) or 3 (spatial), and a gap that
is a function of the point's position, f = φ(t, p(t, q)), the gradient is ∇f = Jᵀ ∇φ: the
world normal ∇φ is recovered as the solution of J Jᵀ ∇φ = J ∇f (checked: ∇f must lie in the
row space of J). The tangent rows are T = t̂ᵀ J for a basis t̂ of the world tangent plane scaled
like ∇φ (|t̂| = |∇φ|), so T maps q̇ to the contact point's tangential velocity when f is a
distance — the Jacobian of the tangential displacement.
"""

from __future__ import annotations

import numpy as np

__all__ = ["surface_velocity", "tangent_rows", "world_normal"]


def world_normal(J: np.ndarray, grad: np.ndarray, name: str) -> np.ndarray:
    """∇φ, shape (m, d), from J (m, d, n) and ∇f (m, n); ValueError naming `contact_point`."""
    Jt = np.swapaxes(J, 1, 2)
    try:
        normal = np.linalg.solve(J @ Jt, (J @ grad[..., None]))[..., 0]
    except np.linalg.LinAlgError:  # J of deficient rank: the least-squares normal
        normal = (np.linalg.pinv(Jt) @ grad[..., None])[..., 0]
    resid = grad - (Jt @ normal[..., None])[..., 0]
    scale = np.abs(grad).max(axis=-1) + np.abs(J).max(axis=(1, 2)) * np.abs(normal).max(axis=-1)
    if np.any(np.abs(resid).max(axis=-1) > 1e-9 * scale):
        label = f" of gap {name!r}" if name else ""
        raise ValueError(
            f"`contact_point`{label}: the gradient ∇f = {grad[0]} is not of the form "
            f"(∂p/∂q)ᵀ n; the gap must depend on q only through the contact point p "
            "(f = φ(t, p(t, q))).")
    return normal


def tangent_rows(J: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """T = t̂ᵀ J, shape (m, k, n), k = d − 1: the tangent basis scaled like the normal.

    Planar: t̂ = (n_y, −n_x) (for the floor's n = (0, 1), t̂ = (1, 0): the point's ẋ).
    Spatial: the orthonormal basis of n̂^⊥ of Frisvad's construction as revised by Duff et
    al. (2017) (smooth except at n̂ = −e_z; for n̂_z < −0.999 the mirrored one), times |n|:
    t̂₁ = (1 − n_x²/(1 + n_z), −n_x n_y/(1 + n_z), −n_x), t̂₂ = (−n_x n_y/(1 + n_z),
    1 − n_y²/(1 + n_z), −n_y) (for n̂ = e_z: e_x and e_y).
    """
    if normal.shape[1] == 2:
        basis = np.stack([normal[:, 1], -normal[:, 0]], axis=-1)[:, None, :]
    else:
        size = np.linalg.norm(normal, axis=-1)
        nx, ny, nz = (normal / size[:, None]).T
        s = np.where(nz < -0.999, -1.0, 1.0)  # near −e_z: the mirrored construction
        a = -1.0 / (s + nz)
        b = nx * ny * a
        t1 = np.stack([1.0 + s * nx * nx * a, s * b, -s * nx], axis=-1)
        t2 = np.stack([b, s + ny * ny * a, -ny], axis=-1)
        basis = size[:, None, None] * np.stack([t1, t2], axis=1)
    return basis @ J


def surface_velocity(A: np.ndarray, C: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """The A-smallest w with C w = rhs: w = A⁻¹Cᵀ (C A⁻¹ Cᵀ)⁺ rhs, shape (m, n).

    Parameters
    ----------
    A : ndarray, shape (m, n, n)
    C : ndarray, shape (m, r, n)
        The rows that w must satisfy: ∇f (∇f·w = −∂f/∂t), and the tangent rows T (T w = 0:
        the surface does not slide at the contact point) when the contact point is given.
    rhs : ndarray, shape (m, r)
    """
    N = np.linalg.solve(A, np.swapaxes(C, 1, 2))  # (m, n, r)
    W = C @ N
    if W.shape[1] == 1:
        y = rhs / W[:, 0, :]
    else:
        y = (np.linalg.pinv(W, rcond=1e-12) @ rhs[..., None])[..., 0]
    return (N @ y[..., None])[..., 0]
