"""White-furnace figure of BRDF plans: the directional albedo of the lobes
(BrdfPlan.albedo, the plan's tables) over incidence for a sweep of
materials, with the Monte Carlo mean of the sampling weight (BrdfPlan.sample,
20,000 draws) at a few incidences as dots, to docs/sampling-furnace.png.
Prints the values it draws.

Usage: sample_furnace.py [file.ctd]   (default tables/ctd-default.ctd)
"""
import os
import sys

import numpy as np

import ctd

WL = [0.645, 0.526, 0.444]
MATS = [
    ("nickel-like beta 0.15 p 1.5", dict(beta=0.15, p=1.5, sigma_s=0.03, b=1.5, c=2.5,
                                         eta=1.98, k=3.74)),
    ("conductor beta 0.02 p 1", dict(beta=0.02, p=1.0, sigma_s=0.03, b=3.0, c=2.5,
                                     eta=1.98, k=3.74)),
    ("conductor beta 0.1 p 0.3", dict(beta=0.1, p=0.3, sigma_s=0.03, b=1.5, c=2.5,
                                      eta=1.98, k=3.74)),
    ("conductor beta 0.5 p 4", dict(beta=0.5, p=4.0, sigma_s=0.03, b=1.5, c=2.5,
                                    eta=1.98, k=3.74)),
    ("plastic beta 0.1 p 2", dict(beta=0.1, p=2.0, eta=1.5, k=0.0, albedo=0.5)),
    ("plastic beta 0.5 p 0.5", dict(beta=0.5, p=0.5, sigma_s=0.1, b=0.8, c=2.0, eta=1.5,
                                    k=0.0, albedo=0.5)),
]


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "tables/ctd-default.ctd"
    tabs = ctd.load(path)
    deg = np.linspace(0, 89.5, 180)
    mc_deg = np.array([0.0, 30.0, 60.0, 75.0, 85.0, 89.0])
    rng = np.random.default_rng(2024)
    rows = []
    for name, kw in MATS:
        plan = ctd.BrdfPlan(tabs, ctd.Material(**kw), WL)
        a = plan.albedo(np.cos(np.radians(deg)))                       # (180, 3)
        parts = {x: plan.albedo(np.cos(np.radians(deg)), lobes=x)[:, 0]
                 for x in ("specular", "diffraction", "diffuse")}
        mc = []
        for d in mc_deg:
            t = np.radians(d)
            wi = np.array([np.sin(t), 0.0, np.cos(t)])
            _, w, _ = plan.sample(wi, rng.random((20000, 3)))
            mc.append(w[:, 0].mean())
        rows.append((name, a, parts, np.array(mc)))
        print("%-30s red albedo at %s deg: table %s, Monte Carlo %s" % (
            name, mc_deg.tolist(),
            np.round(np.interp(mc_deg, deg, a[:, 0]), 4).tolist(), np.round(mc, 4).tolist()))
    try:
        import matplotlib
        matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no figure")
        return 0
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for (name, a, parts, mc), col in zip(rows, plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        axes[0].plot(deg, a[:, 0], color=col, label=name)
        axes[0].plot(mc_deg, mc, "o", color=col, ms=4)
        axes[1].plot(deg, parts["diffraction"] / np.maximum(a[:, 0], 1e-300), color=col,
                     label=name)
    axes[0].set_xlabel("incidence (degrees)")
    axes[0].set_ylabel("albedo, all lobes (645 nm)")
    axes[0].set_title("white furnace: table (lines), mean sampling weight (dots)")
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("incidence (degrees)")
    axes[1].set_ylabel("diffraction share of the albedo (645 nm)")
    axes[1].set_title("what lobe selection follows")
    fig.tight_layout()
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs",
                       "sampling-furnace.png")
    fig.savefig(out, dpi=110)
    print("wrote", os.path.normpath(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
