"""Directional albedo (all lobes, Q = F) of the energy test's materials with
the default tables, with the tabulated lobe (table "lobe") and with conv's
fitted form (the same file without its lobe table), at 0, 45, 70, 80 and 89
degrees; the largest over the three wavelengths; then the silver-like case
against the exact convolution on a coarse grid.  The quadrature is
tests/python/test_conv_energy.py's.

    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python /usr/bin/python3 bench/lobe_energy.py
"""
import importlib.util
import os

import numpy as np

import ctd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
spec = importlib.util.spec_from_file_location(
    "energy", os.path.join(ROOT, "tests", "python", "test_conv_energy.py"))
energy = importlib.util.module_from_spec(spec)
spec.loader.exec_module(energy)

tabs = ctd.load(os.path.join(ROOT, "tables", "ctd-default.ctd"))
fit = {k: v for k, v in tabs.items() if k != "lobe"}
DEG = (0.0, 45.0, 70.0, 80.0, 89.0)
print("| material | " + " | ".join("%g deg: lobe, fit" % d for d in DEG) + " |")
print("|---|" + "---|" * len(DEG))
for mat in energy.MATERIALS:
    d = mat if isinstance(mat, dict) else mat.values[0]
    m = ctd.Material(**d)
    cells = []
    for deg in DEG:
        a = energy.albedo(tabs, m, np.radians(deg), 120, 256).max()
        b = energy.albedo(fit, m, np.radians(deg), 120, 256).max()
        cells.append("%.3f, %.3f" % (a, b))
    print("| " + ", ".join("%s %g" % (k, v) for k, v in d.items()) + " | " + " | ".join(cells) + " |")

# The silver-like conductor at 0.645 um against the exact convolution
# (tables=None: every term from the direct evaluators, about a minute per
# incidence), on the quadrature coarsened to 20 panels x 16 azimuths.
m = ctd.Material(beta=0.1, p=1.5, sigma_s=0.1, b=2.0, c=2.5, eta=0.15, k=3.6)
print("\nsilver-like, 0.645 um, 20 x 16 grid: lobe table, exact convolution, fit")
for deg in (70.0, 80.0):
    r = [energy.albedo(t, m, np.radians(deg), 20, 16, wl=[0.645])[0] for t in (tabs, None, fit)]
    print("%g deg: %.5f, %.5f, %.5f" % ((deg,) + tuple(r)))
