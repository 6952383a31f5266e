"""Light sources for `Scene.add_light`, and the spot factor as a vectorised function."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ._illum import _spot_factor


@dataclass
class PointLight:
    """Isotropic point light: E = Φ/(4πr²). `power` Φ in watts."""
    position: Sequence[float]
    power: float
    color: Sequence[float] = (1.0, 1.0, 1.0)
    shadows: bool = True

    def to_dict(self) -> Dict[str, Any]:
        return {"type": "point", "position": list(map(float, self.position)), "power": float(self.power),
                "color": list(map(float, self.color)), "shadows": self.shadows}


@dataclass
class DirectionalLight:
    """Light from infinity: `direction` the light travels, `irradiance` E in W/m²."""
    direction: Sequence[float]
    irradiance: float
    color: Sequence[float] = (1.0, 1.0, 1.0)
    shadows: bool = True

    def to_dict(self) -> Dict[str, Any]:
        return {"type": "directional", "direction": list(map(float, self.direction)), "irradiance": float(self.irradiance),
                "color": list(map(float, self.color)), "shadows": self.shadows}


@dataclass
class SpotLight:
    """Warn's spot light: E = Φ/(4πd²)·[(−I·D)/cos θ]^n inside the cone (falloff "warn"), or
    smoothstep(cos θ, cos θ_inner, −I·D) ("smooth"). Angles in degrees."""
    position: Sequence[float]
    direction: Sequence[float]
    cutoff: float
    power: float
    exponent: float = 0.0
    falloff: str = "warn"
    inner: Optional[float] = None
    color: Sequence[float] = (1.0, 1.0, 1.0)
    shadows: bool = True

    def to_dict(self) -> Dict[str, Any]:
        d: Dict[str, Any] = {"type": "spot", "position": list(map(float, self.position)), "direction": list(map(float, self.direction)),
                             "cutoff": float(self.cutoff), "power": float(self.power), "exponent": float(self.exponent),
                             "falloff": self.falloff, "color": list(map(float, self.color)), "shadows": self.shadows}
        if self.inner is not None:
            d["inner"] = float(self.inner)
        return d


def spot_factor(cos_alpha: Any, cutoff: float, exponent: float = 0.0, falloff: str = "warn", inner: Optional[float] = None) -> np.ndarray:
    """The spot attenuation for cos α = −I·D (any shape); `cutoff`, `inner` in degrees."""
    c = np.asarray(cos_alpha, dtype=np.float64)
    out = _spot_factor(c.ravel().tolist(), float(cutoff), float(exponent), falloff, None if inner is None else float(inner))
    return np.asarray(out).reshape(c.shape)
