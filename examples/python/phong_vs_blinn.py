"""Phong vs Blinn-Phong over a shininess sweep: the lecture's figure, rendered by illum and laid
out with matplotlib.

    python examples/python/phong_vs_blinn.py --out phong_vs_blinn.png
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import illum  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="phong_vs_blinn.png")
    ap.add_argument("--size", type=int, default=160, help="pixels per render")
    args = ap.parse_args()

    scene = illum.Scene()
    scene.camera.position = [0, 0, 4]
    scene.camera.fov = 32
    scene.render.width = args.size
    scene.render.height = args.size
    scene.add_material("m", model="phong", diffuse=[0.1, 0.1, 0.12], specular=[0.6, 0.6, 0.6], shininess=8)
    scene.add_sphere([0, 0, 0], 1.0, material="m")
    scene.add_light(illum.PointLight(position=[2, 2, 3], power=300))

    exponents = [4, 16, 64, 256]
    models = [("phong", 1, "Phong n"), ("blinn-phong", 1, "Blinn-Phong n"), ("blinn-phong", 4, "Blinn-Phong 4n")]
    fig, axes = plt.subplots(len(models), len(exponents), figsize=(2.2 * len(exponents), 2.3 * len(models)))
    for r, (model, k, label) in enumerate(models):
        for c, n in enumerate(exponents):
            m = scene.materials["m"]
            m.model = model
            m.shininess = float(k * n)
            img = scene.render_image(samples=1)
            # ACES-like display: x/(1+x) then sRGB, for the figure only.
            shown = np.clip(img / (1 + img), 0, 1) ** (1 / 2.2)
            ax = axes[r, c]
            ax.imshow(shown)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(f"n = {n}")
            if c == 0:
                ax.set_ylabel(label)
    fig.suptitle("Phong vs Blinn-Phong (normalised), illum")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
