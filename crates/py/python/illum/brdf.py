"""The lecture's BRDFs, vectorised over (..., 3) arrays of unit vectors (pointing away from the
surface: N normal, L to the light, V to the eye). They call illum's Rust implementation, so
they are the very functions the renderer uses.

physical (normalised, 1/sr, excluding the cosine N·L):
    lambert:     f = ρd/π
    phong:       f = ρs·(n+2)/(2π)·max(V·R, 0)^n,  R = 2(N·L)N − L
    blinn_phong: f = ρs·(n+2)(n+4)/(8π(2^(−n/2) + n))·max(N·H, 0)^n,  H = (V+L)/|V+L|
lecture (`normalised=False`): the bare lobes max(V·R, 0)^n and max(N·H, 0)^n, times ρs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._illum import _brdf


def _eval(model: str, kind: str, n: Any, l: Any, v: Any, shininess: float) -> np.ndarray:
    n, l, v = np.broadcast_arrays(np.asarray(n, float), np.asarray(l, float), np.asarray(v, float))
    if n.shape[-1] != 3:
        raise ValueError(f"vectors must have a last axis of length 3, got shape {n.shape}")
    shape = n.shape[:-1]
    flat = [np.ascontiguousarray(x.reshape(-1, 3)) for x in (n, l, v)]
    return _brdf(model, kind, flat[0], flat[1], flat[2], float(shininess)).reshape(shape)


def _scale(f: np.ndarray, rho: Any) -> np.ndarray:
    rho = np.asarray(rho, float)
    return f * rho if rho.ndim == 0 else f[..., None] * rho


def lambert(n: Any = None, l: Any = None, v: Any = None, rho_d: Any = 1.0) -> np.ndarray:
    """ρd/π for every direction triple (the shape of the broadcast inputs, or a scalar)."""
    shape = np.broadcast_shapes(*(np.shape(x)[:-1] for x in (n, l, v) if x is not None)) if any(x is not None for x in (n, l, v)) else ()
    return _scale(np.full(shape, 1.0 / np.pi), rho_d)


def phong(n: Any, l: Any, v: Any, rho_s: Any = 1.0, shininess: float = 32.0, normalised: bool = True) -> np.ndarray:
    """Phong's specular lobe: ρs·(n+2)/(2π)·max(V·R,0)^n (or ρs·max(V·R,0)^n unnormalised)."""
    return _scale(_eval("phong", "f" if normalised else "lobe", n, l, v, shininess), rho_s)


def blinn_phong(n: Any, l: Any, v: Any, rho_s: Any = 1.0, shininess: float = 32.0, normalised: bool = True) -> np.ndarray:
    """Blinn-Phong's lobe: ρs·(n+2)(n+4)/(8π(2^(−n/2)+n))·max(N·H,0)^n (or unnormalised)."""
    return _scale(_eval("blinn-phong", "f" if normalised else "lobe", n, l, v, shininess), rho_s)
