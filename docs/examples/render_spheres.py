"""Renders the pictures of docs/rendering.md with Mitsuba 3 and the ctd BSDF.

    make build/libctd.so && sh tools/mitsuba-venv.sh build/venv
    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python \\
        build/venv/bin/python docs/examples/render_spheres.py [--res 128] [--spp 64] [--out docs]

A nickel-like metal and a plastic, each with all lobes and with its
specular and diffraction lobes rendered apart, beside Mitsuba's own
roughconductor and roughplastic in the same scene (llvm_ad_rgb; a small
spherical light and a dim sky).  Writes docs/rendering-spheres.png and
prints each render's time.
"""
import argparse
import os
import sys
import time

import numpy as np

import mitsuba as mi

mi.set_variant("llvm_ad_rgb")
import ctd.mitsuba  # noqa: E402

NICKEL = {"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5,
          "eta": [1.98, 1.76, 1.66], "k": [3.74, 3.29, 2.87]}
PLASTIC = {"type": "ctd", "beta": 0.2, "p": 1.5, "sigma_s": 0.012, "b": 2.5, "c": 2.5,
           "eta": 1.5, "albedo": 0.5}
ROUGHCONDUCTOR = {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.15,
                  "eta": {"type": "srgb", "color": NICKEL["eta"], "unbounded": True},
                  "k": {"type": "srgb", "color": NICKEL["k"], "unbounded": True}}
ROUGHPLASTIC = {"type": "roughplastic", "distribution": "beckmann", "alpha": 0.2,
                "int_ior": 1.5, "ext_ior": 1.0,
                "diffuse_reflectance": {"type": "rgb", "value": 0.5}}

# (row, label, bsdf, display gain)
PANELS = [
    ("nickel-like", "ctd, all lobes", NICKEL, 1.0),
    ("nickel-like", "ctd, specular lobe", dict(NICKEL, lobes="specular"), 1.0),
    ("nickel-like", "ctd, diffraction lobe (x4)", dict(NICKEL, lobes="diffraction"), 4.0),
    ("nickel-like", "roughconductor (Beckmann 0.15)", ROUGHCONDUCTOR, 1.0),
    ("plastic", "ctd, all lobes", PLASTIC, 1.0),
    ("plastic", "ctd, specular lobe", dict(PLASTIC, lobes="specular"), 1.0),
    ("plastic", "ctd, diffraction lobe (x16)", dict(PLASTIC, lobes="diffraction"), 16.0),
    ("plastic", "roughplastic (Beckmann 0.2)", ROUGHPLASTIC, 1.0),
]


def scene(bsdf, res, spp):
    """A unit sphere seen from 3.2 units, lit by a small spherical light up
    and to the right (so the highlight, the diffraction halo around it and
    the grazing edge are all in view) and a dim uniform sky."""
    T = mi.ScalarTransform4f()
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3, "hide_emitters": True},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": T.look_at(origin=[0, 0, 3.2], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": res, "height": res,
                            "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "lamp": {"type": "sphere", "center": [2.0, 2.0, 3.0], "radius": 0.25,
                 "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 60.0}}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.08}},
    })


def to_srgb(img):
    img = np.clip(img, 0.0, 1.0)
    return np.where(img <= 0.0031308, 12.92 * img, 1.055 * img ** (1 / 2.4) - 0.055)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), ".."))
    a = ap.parse_args(argv)
    ctd.mitsuba.register()
    imgs = []
    for row, label, bsdf, gain in PANELS:
        sc = scene(bsdf, a.res, a.spp)
        t = time.perf_counter()
        img = np.array(mi.render(sc, seed=0), dtype=np.float64)
        dt = time.perf_counter() - t
        bad = int((~np.isfinite(img)).sum())
        print("%-12s %-32s %dx%d, %d spp: %.2f s (incl. kernel compilation), %d non-finite"
              % (row, label, a.res, a.res, a.spp, dt, bad))
        imgs.append(to_srgb(np.nan_to_num(img) * gain))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 4, figsize=(10.4, 5.6))
    for k, ((row, label, _, _), im) in enumerate(zip(PANELS, imgs)):
        x = ax[k // 4][k % 4]
        x.imshow(im, interpolation="nearest")
        x.set_title(label, fontsize=8)
        x.set_xticks([])
        x.set_yticks([])
        if k % 4 == 0:
            x.set_ylabel(row, fontsize=9)
    fig.tight_layout()
    path = os.path.join(a.out, "rendering-spheres.png")
    fig.savefig(path, dpi=100)
    print("wrote", os.path.normpath(path))
    return 0


if __name__ == "__main__":
    sys.exit(main())
