"""Per-point cost of textured evaluation from Python, on plans made with and
without lanes=True (CTD_PLAN_LANES), with the default file's lobe table and
without it: 200000 points with their own beta, p, sigma_s and albedo, one
thread, best of 3 (time.process_time), and the plan's creation
(time.perf_counter).  docs/python.md quotes it.

    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python /usr/bin/python3 bench/lanes_python.py
"""
import time, numpy as np, ctd
tabs = ctd.load("tables/ctd-default.ctd")
ctd.set_threads(1)
rng = np.random.default_rng(3)
n = 200000
def dirs(n):
    t = rng.uniform(0, 1.3, n); ph = rng.uniform(0, 2*np.pi, n)
    return np.stack([np.sin(t)*np.cos(ph), np.sin(t)*np.sin(ph), np.cos(t)], -1)
wi, wo = dirs(n), dirs(n)
tex = {"beta": rng.uniform(0.08, 0.3, n), "p": rng.uniform(0.8, 2, n),
       "sigma_s": rng.uniform(0.01, 0.04, n), "albedo": rng.uniform(0, 0.6, n)}
m = ctd.Material(beta=0.15, p=1.4, sigma_s=0.02, b=1.5, c=2.5, eta=1.5, albedo=0.3)
for lobe in (True, False):
    t = dict(tabs) if lobe else {k: v for k, v in tabs.items() if k != "lobe"}
    for lanes in (False, True):
        c0 = time.perf_counter(); plan = ctd.BrdfPlan(t, m, [0.645, 0.526, 0.444], lanes=lanes); c1 = time.perf_counter()
        best = 1e9
        for r in range(3):
            a = time.process_time(); rho = plan(wi, wo, texture=tex); b = time.process_time()
            best = min(best, b - a)
        print("lobe %-5s lanes %-5s  create %.1f ms  eval %.2f us/point  checksum %.6g" % (lobe, lanes, (c1-c0)*1e3, best/n*1e6, float(np.sum(rho))))
