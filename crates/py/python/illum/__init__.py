"""illum: the classic illumination models (Lambert, Phong, Blinn-Phong, ambient; point,
directional and spot lights; shadows, mirrors, ambient occlusion, path tracing), exact to the
textbook and physically grounded (power in W, E = Φ/4πr², radiance out).

    >>> import illum
    >>> scene = illum.Scene.demo("spheres")
    >>> scene.render.width = 320; scene.render.height = 180
    >>> img = scene.render_image(samples=1)      # float32 (H, W, 3), linear radiance W/(m²·sr)
    >>> illum.save(img, "out.png", tonemap="aces")

A scene is its TOML scene file (docs/scene-format.md): every attribute you set is validated by
the same loader as files, so a bad value raises at once, naming the key.
"""

from __future__ import annotations

import base64
import io
from typing import Any, Dict, Iterator, List, Optional, Sequence, Union

import numpy as np

from . import brdf, lights
from ._illum import NativeScene, SceneError, demos, load_image
from ._illum import save as _save
from .lights import DirectionalLight, PointLight, SpotLight

__all__ = [
    "Scene", "SceneError", "Image", "save", "load_image", "show", "demos", "brdf", "lights",
    "PointLight", "DirectionalLight", "SpotLight",
]


class _View:
    """Attribute access to one table of a scene (render, camera, ambient, a material, a light)."""

    def __init__(self, scene: "Scene", prefix: str):
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_prefix", prefix)

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self._scene._native.get(f"{self._prefix}.{key}")
        except KeyError as e:
            raise AttributeError(f"{self._prefix} has no field {key!r}") from e

    def __setattr__(self, key: str, value: Any) -> None:
        self._scene._native.set(f"{self._prefix}.{key}", value)

    def to_dict(self) -> Dict[str, Any]:
        return self._scene._native.get(self._prefix)

    def __repr__(self) -> str:
        return f"<{self._prefix}: {self.to_dict()!r}>"


class _Materials:
    """`scene.materials["name"]` or `scene.materials[0]`: a view on one [[material]]."""

    def __init__(self, scene: "Scene"):
        self._scene = scene

    def _index(self, key: Union[int, str]) -> int:
        names = self._scene._native.material_names()
        if isinstance(key, str):
            if key not in names:
                raise KeyError(f"no material named {key!r} (have: {', '.join(names)})")
            return names.index(key)
        if not -len(names) <= key < len(names):
            raise IndexError(f"material index {key} out of range ({len(names)} materials)")
        return key % len(names)

    def __getitem__(self, key: Union[int, str]) -> _View:
        return _View(self._scene, f"material.{self._index(key)}")

    def __len__(self) -> int:
        return len(self._scene._native.material_names())

    def __iter__(self) -> Iterator[_View]:
        return (self[i] for i in range(len(self)))

    def names(self) -> List[str]:
        return self._scene._native.material_names()


class _Lights:
    """`scene.lights[i]`: a view on one [[light]]."""

    def __init__(self, scene: "Scene"):
        self._scene = scene

    def __getitem__(self, i: int) -> _View:
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"light index {i} out of range ({n} lights)")
        return _View(self._scene, f"light.{i % n}")

    def __len__(self) -> int:
        return self._scene._native.light_count()

    def __iter__(self) -> Iterator[_View]:
        return (self[i] for i in range(len(self)))


def _vec(x: Sequence[float], name: str) -> List[float]:
    v = [float(c) for c in np.asarray(x, dtype=float).ravel()]
    if len(v) != 3:
        raise ValueError(f"{name}: expected 3 numbers, got {len(v)}")
    return v


class Scene:
    """A scene: load one (`Scene.load`, `Scene.demo`, `Scene.from_toml`) or build one in code
    (`Scene()` then `add_material`, `add_sphere`, `add_mesh`, `add_light`)."""

    def __init__(self, _native: Optional[NativeScene] = None):
        self._native = _native if _native is not None else NativeScene()

    @staticmethod
    def load(path: str) -> "Scene":
        """Loads a .toml or .json scene file (mesh paths resolve against its folder)."""
        return Scene(NativeScene.load(str(path)))

    @staticmethod
    def demo(name: str) -> "Scene":
        """A built-in scene: see `illum.demos()`."""
        return Scene(NativeScene.demo(name))

    @staticmethod
    def from_toml(text: str, name: str = "<string>", base_dir: Optional[str] = None) -> "Scene":
        return Scene(NativeScene.from_toml(text, name, base_dir))

    def to_toml(self) -> str:
        """The complete scene file, every default written out; `Scene.from_toml` reads it back."""
        return self._native.to_toml()

    @property
    def render(self) -> _View:
        return _View(self, "render")

    @property
    def camera(self) -> _View:
        return _View(self, "camera")

    @property
    def ambient(self) -> _View:
        return _View(self, "ambient")

    @property
    def materials(self) -> _Materials:
        return _Materials(self)

    @property
    def lights(self) -> _Lights:
        return _Lights(self)

    @property
    def triangle_count(self) -> int:
        return self._native.triangle_count()

    def set(self, path: str, value: Any) -> None:
        """Sets any field by dotted path, as `illum render --set` does: "material.0.shininess"."""
        self._native.set(path, value)

    def get(self, path: str) -> Any:
        return self._native.get(path)

    # --- building in code -------------------------------------------------------------------
    def add_material(self, name: str, model: str = "lambert", **fields: Any) -> _View:
        """Adds a [[material]]; fields as in scene files (diffuse, specular, shininess, ambient,
        mirror, emission)."""
        self._native.append("material", {"name": name, "model": model, **fields})
        return self.materials[name]

    def _material_for(self, material: Optional[str]) -> str:
        if material is not None:
            return material
        names = self.materials.names()
        if not names:
            self.add_material("default")
            return "default"
        return names[0]

    def add_sphere(self, center: Sequence[float], radius: float, material: Optional[str] = None, **fields: Any) -> None:
        self._native.append("object", {"type": "sphere", "center": _vec(center, "center"), "radius": float(radius), "material": self._material_for(material), **fields})

    def add_plane(self, point: Sequence[float], normal: Sequence[float], material: Optional[str] = None, **fields: Any) -> None:
        self._native.append("object", {"type": "plane", "point": _vec(point, "point"), "normal": _vec(normal, "normal"), "material": self._material_for(material), **fields})

    def add_quad(self, corner: Sequence[float], edge1: Sequence[float], edge2: Sequence[float], material: Optional[str] = None, **fields: Any) -> None:
        self._native.append("object", {"type": "quad", "corner": _vec(corner, "corner"), "edge1": _vec(edge1, "edge1"), "edge2": _vec(edge2, "edge2"), "material": self._material_for(material), **fields})

    def add_mesh(self, file: str, material: Optional[str] = None, **fields: Any) -> None:
        """Adds an OBJ mesh; without `material` the file's MTL materials are used."""
        t: Dict[str, Any] = {"type": "mesh", "file": str(file), **fields}
        if material is not None:
            t["material"] = material
        self._native.append("object", t)

    def add_light(self, light: Union[PointLight, DirectionalLight, SpotLight, Dict[str, Any]]) -> None:
        self._native.append("light", light if isinstance(light, dict) else light.to_dict())

    # --- rendering ----------------------------------------------------------------------------
    def render_image(self, engine: Optional[str] = None, samples: Optional[int] = None, width: Optional[int] = None,
                     height: Optional[int] = None, seed: Optional[int] = None, threads: int = 0) -> "Image":
        """Renders to float32 (H, W, 3) linear radiance, W/(m²·sr). Releases the GIL; Ctrl-C
        raises KeyboardInterrupt within a fraction of a second."""
        a = self._native.render_image(engine, samples, width, height, seed, threads)
        return Image(a)

    def render_layers(self, engine: Optional[str] = None, samples: Optional[int] = None, width: Optional[int] = None,
                      height: Optional[int] = None, seed: Optional[int] = None, threads: int = 0) -> Dict[str, np.ndarray]:
        """The per-term layers as a dict name → float32 array: (H, W, 3) for emission, ambient,
        diffuse, specular, mirror, indirect (path), albedo, normal; (H, W) for depth, shadow and
        ao (trace); "beauty" is the sum of the additive layers."""
        return self._native.render_layers(engine, samples, width, height, seed, threads)

    def __repr__(self) -> str:
        return (f"<illum.Scene {self.render.width}×{self.render.height}, {self._native.object_count()} objects, "
                f"{self.triangle_count} triangles, {len(self.lights)} lights>")


class Image(np.ndarray):
    """A float32 (H, W, 3) array of linear radiance that shows itself in Jupyter (`_repr_png_`,
    ACES tone map at exposure 0)."""

    def __new__(cls, a: np.ndarray) -> "Image":
        return np.asarray(a, dtype=np.float32).view(cls)

    def _repr_png_(self) -> bytes:
        import os
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "img.png")
            save(self, p, tonemap="aces")
            with open(p, "rb") as f:
                return f.read()


def save(img: np.ndarray, path: str, exposure: float = 0.0, tonemap: str = "clamp") -> None:
    """Writes .png (tonemap(2^exposure · L), sRGB, 8-bit) or .exr (linear radiance, f32)."""
    a = np.ascontiguousarray(np.asarray(img, dtype=np.float32))
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"expected an array of shape (H, W, 3), got {a.shape}")
    _save(a, str(path), float(exposure), tonemap)


def show(img: np.ndarray, exposure: float = 0.0, tonemap: str = "aces") -> Any:
    """Displays an image in Jupyter (IPython.display), or returns the PNG bytes elsewhere."""
    png = Image(img)._repr_png_() if exposure == 0.0 and tonemap == "aces" else _png_bytes(img, exposure, tonemap)
    try:
        from IPython.display import Image as _IPyImage, display

        display(_IPyImage(data=png))
        return None
    except ImportError:
        return png


def _png_bytes(img: np.ndarray, exposure: float, tonemap: str) -> bytes:
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = os.path.join(d, "img.png")
        save(img, p, exposure, tonemap)
        with open(p, "rb") as f:
            return f.read()
