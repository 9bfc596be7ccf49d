"""lobes.py - plots the specular and diffraction lobes of a nickel-like and a
plastic-like material in the plane of incidence and writes docs/lobes.png.

Usage (from the repository root):
    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python python3 docs/examples/lobes.py [tables.ctd]
Without a file it generates small tables in-process (compact g1 and renorm,
a conv table restricted to the two materials' p, beta and c).  Prints timings.
"""
import os
import sys
import time

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ctd  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
WL = np.array([0.645, 0.526, 0.444])   # the usual RGB wavelengths, um

NICKEL = dict(beta=0.15, p=1.5, sigma_s=0.03, b=1.5, c=2.5,
              eta=[1.98, 1.76, 1.66], k=[3.74, 3.29, 2.87])
PLASTIC = dict(beta=0.2, p=1.5, sigma_s=0.012, b=2.5, c=2.5, eta=1.5, albedo=[0.6, 0.2, 0.1])


def get_tables():
    if len(sys.argv) > 1:
        t0 = time.perf_counter()
        tabs = ctd.load(sys.argv[1])
        print("load %s: %.3f s" % (sys.argv[1], time.perf_counter() - t0))
        return tabs
    tabs = {}
    t0 = time.perf_counter()
    tabs["g1"] = ctd.generate("g1", range="compact")
    tabs["renorm"] = ctd.generate("renorm", range="compact")
    print("generate g1 + renorm (compact): %.2f s" % (time.perf_counter() - t0))
    t0 = time.perf_counter()
    tabs["conv"] = ctd.generate("conv", range="compact",
                                overrides={"p": (1.5, 1.5, 1), "beta": (0.15, 0.2, 2),
                                           "c": (2.5, 2.5, 1), "u": (0.0, 6.0, 10)})
    print("generate conv (p 1.5, beta 0.15-0.2, c 2.5, u 0-6): %.2f s"
          % (time.perf_counter() - t0))
    return tabs


def main():
    tabs = get_tables()
    theta_i = np.radians(30.0)
    wi = np.array([-np.sin(theta_i), 0.0, np.cos(theta_i)])
    th = np.radians(np.linspace(-89.5, 89.5, 721))    # outgoing angle in the plane
    wo = np.stack([np.sin(th), np.zeros_like(th), np.cos(th)], axis=-1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = ["tab:red", "tab:green", "tab:blue"]
    for ax, (name, kw) in zip(axes, (("nickel-like", NICKEL), ("plastic-like", PLASTIC))):
        m = ctd.Material(**kw)
        t0 = time.perf_counter()
        spec = ctd.brdf(tabs, m, wi, wo, WL, lobes="specular")
        diff = ctd.brdf(tabs, m, wi, wo, WL, lobes="diffraction")
        dt = time.perf_counter() - t0
        print("%s: 2 x %d BRDF evaluations x 3 wavelengths in %.2f ms (%.0f ns each)"
              % (name, th.size, dt * 1e3, dt / (2 * th.size) * 1e9))
        for j, col in enumerate(colours):
            ax.semilogy(np.degrees(th), np.maximum(spec[:, j] * wo[:, 2], 1e-300), color=col, lw=1.6,
                        label="specular %d nm" % round(WL[j] * 1000))
            ax.semilogy(np.degrees(th), np.maximum(diff[:, j] * wo[:, 2], 1e-300), color=col, lw=1.0, ls="--",
                        label="diffraction %d nm" % round(WL[j] * 1000))
        ax.set_title("%s, theta_i = 30 deg (beta %.2f, p %.1f, sigma_s %.3f um, b %.1f um)"
                     % (name, kw["beta"], kw["p"], kw["sigma_s"], kw["b"]), fontsize=9)
        ax.set_xlabel("theta_o in the plane of incidence (deg)")
        ax.set_ylabel("rho * cos theta_o (1/sr)")
        top = max(spec.max(), diff.max()) * 3
        ax.set_ylim(top * 1e-5, top)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    # Throughput on many points (one C call; plans are built once per call).
    rng = np.random.default_rng(1)
    n = 200_000
    ct = rng.uniform(0.05, 1.0, (2, n))
    ph = rng.uniform(0.0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    m = ctd.Material(**NICKEL)
    t0 = time.perf_counter()
    ctd.brdf(tabs, m, w[0], w[1], WL, threads=1)
    dt = time.perf_counter() - t0
    print("nickel-like: %d random pairs x 3 wavelengths, all lobes, 1 thread: %.1f ms "
          "(%.0f ns each)" % (n, dt * 1e3, dt / n * 1e9))
    fig.tight_layout()
    out = os.path.normpath(os.path.join(HERE, "..", "lobes.png"))
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main()
