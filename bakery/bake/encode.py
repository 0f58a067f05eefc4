"""Encode: high-mesh normals into the low mesh's tangent space, the exact inverse of the
per-pixel MikkTSpace decode.

A renderer decodes a tangent-space vector c as n = normalize(c.x T + c.y B + c.z N), with the
interpolated, unnormalized T and N and B = sign * cross(N, T). Writing M = [T B N] (columns),
the baker must store c = M^-1 n / |M^-1 n|: then decode gives normalize(M c) = n exactly.
M^-1 has rows (B x N, N x T, T x B) / det(M).
"""

from __future__ import annotations

import numpy as np


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of components-first (3, n) arrays."""
    out = a[0] * b[0]
    out += a[1] * b[1]
    out += a[2] * b[2]
    return out


def tangent_space(n_world: np.ndarray, N: np.ndarray, T: np.ndarray, sign: np.ndarray) -> tuple[np.ndarray, int]:
    """Tangent-space unit vectors of world normals.

    Arrays are components first, (3, n), so that every step runs over contiguous rows.

    Parameters
    ----------
    n_world : (3, n) float64 unit target normals (the high mesh's)
    N : (3, n) float64 interpolated low normals, unnormalized
    T : (3, n) float64 interpolated low tangents, unnormalized
    sign : (n,) float64 bitangent sign (+1 / -1)

    Returns
    -------
    c : (3, n) float64 unit vectors
    singular : number of samples whose frame was singular and was orthonormalized instead
    """
    # With B = s (N x T), the rows of det(M) M^-1 reduce by the vector triple product to
    #   B x N = s (T |N|^2 - N (N.T)),  N x T,  T x B = s (N |T|^2 - T (N.T)),
    # and det(M) = s (|T|^2 |N|^2 - (N.T)^2), whose sign is s: so c is, up to a positive factor,
    #   ((T.n)|N|^2 - (N.n)(N.T),  s (N x T).n,  (N.n)|T|^2 - (T.n)(N.T)).
    tn = dot3(T, n_world)
    nn_ = dot3(N, n_world)
    nt = dot3(N, T)
    NN = dot3(N, N)
    TT = dot3(T, T)
    c = np.empty_like(n_world)
    np.multiply(tn, NN, out=c[0])
    c[0] -= nn_ * nt
    # (N x T).n, component by component
    np.multiply(N[1] * T[2] - N[2] * T[1], n_world[0], out=c[1])
    c[1] += (N[2] * T[0] - N[0] * T[2]) * n_world[1]
    c[1] += (N[0] * T[1] - N[1] * T[0]) * n_world[2]
    c[1] *= sign
    np.multiply(nn_, TT, out=c[2])
    c[2] -= tn * nt
    gram = TT * NN
    singular = ~(gram - nt * nt > 1e-18 * gram) | ~(NN > 0) | ~(TT > 0)  # |N x T|^2 ~ 0
    n_singular = int(np.count_nonzero(singular))
    if n_singular:
        c[:, singular] = _orthonormal_fallback(n_world[:, singular].T, N[:, singular].T, T[:, singular].T,
                                               sign[singular]).T
    length = np.sqrt(dot3(c, c))
    bad = ~(length > 0)
    if bad.any():
        c[:, bad] = np.array([[0.0], [0.0], [1.0]])
        length[bad] = 1.0
    c /= length
    return c, n_singular


def _orthonormal_fallback(n, N, T, sign):
    """Gram-Schmidt frame where M is singular (zero tangent or normal)."""
    Nn = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    zero_n = np.linalg.norm(N, axis=1) == 0
    Nn[zero_n] = (0.0, 0.0, 1.0)
    Tp = T - np.einsum("ij,ij->i", T, Nn)[:, None] * Nn
    tl = np.linalg.norm(Tp, axis=1)
    # any perpendicular where T is zero or parallel to N
    alt = np.cross(Nn, np.where(np.abs(Nn[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]))
    Tp = np.where((tl > 1e-12)[:, None], Tp / np.maximum(tl, 1e-300)[:, None], alt / np.linalg.norm(alt, axis=1, keepdims=True))
    Bn = sign[:, None] * np.cross(Nn, Tp)
    return np.stack([np.einsum("ij,ij->i", Tp, n), np.einsum("ij,ij->i", Bn, n), np.einsum("ij,ij->i", Nn, n)], axis=1)


def decode(c: np.ndarray, N: np.ndarray, T: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """The renderer's decode: normalize(c.x T + c.y B + c.z N), B = sign * cross(N, T).

    c, N, T : (n, 3) float64; sign : (n,). Returns (n, 3) float64 unit vectors.
    """
    B = sign[:, None] * np.cross(N, T)
    v = c[:, :1] * T + c[:, 1:2] * B + c[:, 2:3] * N
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)
