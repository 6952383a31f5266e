"""pytest suite of the Python bindings: closed forms computed in numpy, BRDFs against the
Rust renders, round trips, errors, and interrupting a render."""

import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import illum

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))

LAMBERT = """
[render]
width = 64
height = 48
[camera]
position = [0.3, 0.4, 5]
look_at = [0, 0, 0]
fov = 30
[[material]]
name = "m"
diffuse = [0.7, 0.5, 0.2]
[[object]]
type = "sphere"
center = [0, 0, 0]
radius = 1.2
material = "m"
[[light]]
type = "point"
position = [2, 3, 4]
power = 150
"""


def camera_rays(pos, look, up, fov, w, h):
    pos, look, up = (np.asarray(x, float) for x in (pos, look, up))
    fwd = (look - pos) / np.linalg.norm(look - pos)
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    tup = np.cross(right, fwd)
    t = math.tan(math.radians(fov) / 2)
    i, j = np.meshgrid(np.arange(w), np.arange(h))
    u = ((i + 0.5) / w * 2 - 1) * t * w / h
    v = (1 - (j + 0.5) / h * 2) * t
    d = fwd + u[..., None] * right + v[..., None] * tup
    return pos, d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_lambert_sphere_matches_closed_form():
    img = illum.Scene.from_toml(LAMBERT).render_image()
    assert img.shape == (48, 64, 3) and img.dtype == np.float32
    o, d = camera_rays([0.3, 0.4, 5], [0, 0, 0], [0, 1, 0], 30, 64, 48)
    b = (o * d).sum(-1)
    disc = b * b - (o @ o - 1.44)
    hit = disc > 1e-3
    t = -b - np.sqrt(np.maximum(disc, 0))
    x = o + t[..., None] * d
    n = x / np.linalg.norm(x, axis=-1, keepdims=True)
    to_l = np.array([2.0, 3, 4]) - x
    r = np.linalg.norm(to_l, axis=-1)
    cos = (n * to_l).sum(-1) / r
    expect = np.array([0.7, 0.5, 0.2]) / np.pi * np.maximum(cos, 0)[..., None] * 150 / (4 * np.pi * r * r)[..., None]
    mask = hit & (cos > 0.05)
    # 1e-4 relative, as the Rust test (the terminator band amplifies f32 error, left out).
    rel = np.abs(img[mask] - expect[mask]) / expect[mask]
    assert mask.sum() > 500 and rel.max() < 1e-4, rel.max()
    assert np.all(img[disc < 0] == 0)


def unit(a):
    a = np.asarray(a, float)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def test_brdfs_equal_their_closed_forms():
    rng = np.random.default_rng(1)
    n = np.array([0.0, 0, 1])
    l = unit(rng.normal(size=(500, 3)) + [0, 0, 1.5])
    v = unit(rng.normal(size=(500, 3)) + [0, 0, 1.5])
    for e in [1.0, 16.0, 1000.0]:
        r = 2 * (l @ n)[:, None] * n - l
        want = 0.5 * (e + 2) / (2 * np.pi) * np.maximum((v * r).sum(-1), 0) ** e
        got = illum.brdf.phong(n, l, v, rho_s=0.5, shininess=e)
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-12)
        h = unit(v + l)
        norm = (e + 2) * (e + 4) / (8 * np.pi * (2 ** (-e / 2) + e))
        want = norm * np.maximum(h @ n, 0) ** e
        np.testing.assert_allclose(illum.brdf.blinn_phong(n, l, v, shininess=e), want, rtol=1e-4, atol=1e-12)
        np.testing.assert_allclose(illum.brdf.blinn_phong(n, l, v, shininess=e, normalised=False), np.maximum(h @ n, 0) ** e, rtol=1e-4, atol=1e-12)
    assert illum.brdf.lambert(rho_d=[0.5, 0.25, 1.0]).shape == (3,)
    np.testing.assert_allclose(illum.brdf.lambert(n, l, v, rho_d=0.8), 0.8 / np.pi)


def test_blinn_phong_normalisation_gives_albedo_one_at_normal_incidence():
    # Monte Carlo over the hemisphere (uniform): 400k samples, standard error < 0.3 %.
    rng = np.random.default_rng(7)
    u = rng.random((400_000, 2))
    z = u[:, 0]
    s = np.sqrt(1 - z * z)
    l = np.stack([s * np.cos(2 * np.pi * u[:, 1]), s * np.sin(2 * np.pi * u[:, 1]), z], -1)
    n = v = np.array([0.0, 0, 1])
    f = illum.brdf.blinn_phong(n, l, v, shininess=8.0)
    albedo = (f * z).mean() * 2 * np.pi
    assert abs(albedo - 1) < 0.01, albedo


def test_brdf_matches_a_rust_render_pixel():
    sc = illum.Scene.from_toml(LAMBERT.replace('diffuse = [0.7, 0.5, 0.2]', 'model = "phong"\ndiffuse = [0, 0, 0]\nspecular = [1, 1, 1]\nshininess = 20'))
    img = sc.render_image()
    o, d = camera_rays([0.3, 0.4, 5], [0, 0, 0], [0, 1, 0], 30, 64, 48)
    j, i = 20, 30
    b = o @ d[j, i]
    t = -b - math.sqrt(b * b - (o @ o - 1.44))
    x = o + t * d[j, i]
    nn = x / np.linalg.norm(x)
    to_l = np.array([2.0, 3, 4]) - x
    r = np.linalg.norm(to_l)
    l = to_l / r
    f = illum.brdf.phong(nn, l, -d[j, i], shininess=20)
    want = f * max(nn @ l, 0) * 150 / (4 * np.pi * r * r)
    assert abs(img[j, i, 0] - want) / want < 1e-4


def test_spot_factor_is_one_at_edge_and_inverse_cos_n_on_axis():
    k = illum.lights.spot_factor([1.0, math.cos(math.radians(29.999)), math.cos(math.radians(31))], 30, exponent=3)
    np.testing.assert_allclose(k[:2], [1 / math.cos(math.radians(30)) ** 3, 1.0], rtol=1e-4)
    assert k[2] == 0


def test_scene_round_trips_through_toml():
    for name in illum.demos():
        a = illum.Scene.demo(name)
        b = illum.Scene.from_toml(a.to_toml())
        assert a.to_toml() == b.to_toml()


def test_attribute_edits_are_validated_and_take_effect():
    s = illum.Scene.demo("lecture")
    s.render.width = 40
    s.render.height = 30
    s.lights[0].power = 1600
    s.materials["white"].diffuse = [0.4, 0.4, 0.4]
    assert s.render.width == 40 and s.lights[0].power == 1600
    img = s.render_image()
    assert img.shape == (30, 40, 3)
    with pytest.raises(ValueError, match=r"light\[0\]\.power: must be ≥ 0"):
        s.lights[0].power = -5
    assert s.lights[0].power == 1600  # the failed edit left the scene as it was
    with pytest.raises(KeyError):
        s.materials["nope"]
    with pytest.raises(ValueError):
        s.render_image(samples=0)


def test_bad_scene_raises_scene_error_with_file_line_and_key():
    with pytest.raises(illum.SceneError, match=r"bad\.toml:20: light\[0\]\.power: must be ≥ 0"):
        illum.Scene.from_toml(LAMBERT.replace("power = 150", "power = -1"), name="bad.toml")
    with pytest.raises(illum.SceneError, match="cannot read scene file"):
        illum.Scene.load("/nonexistent/scene.toml")


def test_scene_built_in_code_renders():
    s = illum.Scene()
    s.camera.position = [0, 0, 5]
    s.render.width = 33
    s.render.height = 25
    s.add_material("red", diffuse=[0.8, 0.1, 0.1])
    s.add_sphere([0, 0, 0], 1.0, material="red")
    s.add_light(illum.PointLight(position=[0, 0, 5], power=100))
    img = s.render_image()
    # Centre pixel faces the light head-on at r = 4: L = ρ/π · Φ/(4π·16).
    c = img[12, 16]  # the centre pixel of 33×25 looks exactly at the pole (0, 0, 1)
    want = 0.8 / math.pi * 100 / (4 * math.pi * 16)
    assert abs(c[0] - want) / want < 1e-5


def test_save_and_load_image_round_trip(tmp_path):
    a = np.random.default_rng(0).random((5, 7, 3)).astype(np.float32) * 10
    illum.save(a, str(tmp_path / "a.exr"))
    np.testing.assert_array_equal(illum.load_image(str(tmp_path / "a.exr")), a)
    illum.save(a, str(tmp_path / "a.png"), exposure=-3, tonemap="aces")
    assert illum.load_image(str(tmp_path / "a.png")).shape == (5, 7, 3)
    assert illum.Image(a)._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_keyboard_interrupt_stops_a_render_within_a_second():
    s = illum.Scene.demo("spheres")
    # Python installs its KeyboardInterrupt handler only where SIGINT was at its default when the
    # interpreter started; a shell without job control starts background jobs with SIGINT
    # ignored. Set the handler an interactive user has, so the test checks illum, not its launcher.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    try:
        timer.start()
        t0 = time.time()
        with pytest.raises(KeyboardInterrupt):
            s.render_image(samples=256, width=1920, height=1080)
        elapsed = time.time() - t0
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert elapsed < 1.5, elapsed  # 0.5 s until the signal + < 1 s to stop


def test_example_script_runs(tmp_path):
    script = os.path.join(ROOT, "examples", "python", "phong_vs_blinn.py")
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / "sweep.png"
    r = subprocess.run([sys.executable, script, "--out", str(out), "--size", "48"], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000


def test_render_layers_sum_to_beauty_and_match_render_image():
    s = illum.Scene.demo("spheres")
    layers = s.render_layers(width=64, height=36, samples=1)
    total = sum(layers[k] for k in ["emission", "ambient", "diffuse", "specular", "mirror"])
    np.testing.assert_allclose(total, layers["beauty"], rtol=1e-6, atol=1e-7)
    img = s.render_image(width=64, height=36, samples=1)
    np.testing.assert_allclose(layers["beauty"], img, rtol=1e-4, atol=1e-6)
    assert layers["depth"].shape == (36, 64) and layers["normal"].shape == (36, 64, 3)


def test_fit_and_compare_match_the_cli_tools():
    f = illum.fit_blinn_exponent(phong=32, incidence=0)
    assert set(f) == {"phong", "incidence", "blinn", "residual", "rule_of_thumb_residual"}
    assert 3.9 < f["blinn"] / 32 < 4.3 and f["residual"] < f["rule_of_thumb_residual"]
    a = np.zeros((8, 8, 3), np.float32)
    m = illum.compare(a, a + 0.25)
    assert abs(m["rmse"] - 0.25) < 1e-6 and m["max_abs"] == pytest.approx(0.25)
    assert illum.compare(a, a)["rmse"] == 0
    with pytest.raises(ValueError):
        illum.compare(a, np.zeros((4, 8, 3), np.float32))
