"""Render time and noise of the ctd BSDF against Mitsuba's built-in BSDFs.

    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python \\
        build/venv/bin/python bench/bench_mitsuba.py [--res 128] [--spp 16] [--repeat 3]

llvm_ad_rgb, the scene of docs/examples/render_spheres.py.  For each pair
(ctd material, built-in BSDF) it prints the median wall time of --repeat
renders at the same resolution and spp (after one warm-up render that
compiles the kernels and makes the plans), the built-in both in evaluated
(wavefront) mode, which the plugin needs and register() switches on for
the whole process, and in Mitsuba's default symbolic mode; where the
plugin's time goes (inside libctd, in the plugin's Python and conversions,
the rest in Mitsuba); and the per-pixel variance across seeds of each
BSDF's image under a uniform sky (BSDF and emitter sampling both matter
there), as the mean over the sphere's pixels of the variance divided by
the mean image's squared mean.
"""
import argparse
import os
import statistics
import sys
import time

import numpy as np

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")
import ctd.mitsuba as cm  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "docs", "examples"))
import render_spheres as rs  # noqa: E402

BECKMANN = {"type": "ctd", "beta": 0.15, "p": 1.0, "eta": rs.NICKEL["eta"],
            "k": rs.NICKEL["k"]}
PAIRS = [("ctd p=1 sigma_s=0 (Beckmann)", BECKMANN, "roughconductor", rs.ROUGHCONDUCTOR),
         ("ctd nickel-like, all lobes", rs.NICKEL, "roughconductor", rs.ROUGHCONDUCTOR),
         ("ctd plastic, all lobes", rs.PLASTIC, "roughplastic", rs.ROUGHPLASTIC)]

# time spent in libctd's batch calls, and in the plugin's methods
_t = {"c": 0.0, "plugin": 0.0, "mitsuba_inputs": 0.0}


def _timed(f, key):
    def g(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            _t[key] += time.perf_counter() - t
    return g


def _settle(f):
    """Evaluates the method's Dr.Jit inputs first (Mitsuba's pending
    kernels, which .numpy() would otherwise run inside the plugin's time)."""
    def g(self, ctx, si, *rest):
        t = time.perf_counter()
        dr.eval(si.wi, si.uv, *[x for x in rest if not isinstance(x, bool)])
        dr.sync_thread()
        _t["mitsuba_inputs"] += time.perf_counter() - t
        return f(self, ctx, si, *rest)
    return g


def instrument(cls):
    cm._run = _timed(cm._run, "c")      # every threaded call into libctd
    for name in ("eval", "pdf", "eval_pdf", "sample"):
        setattr(cls, name, _settle(_timed(getattr(cls, name), "plugin")))


def symbolic(on):
    dr.set_flag(dr.JitFlag.SymbolicLoops, on)
    dr.set_flag(dr.JitFlag.SymbolicCalls, on)


def timed_render(sc, repeat, seed0=1):
    """Median wall time and median process CPU time (all threads: Dr.Jit's
    pool, the plugin's and Python's) of repeat renders."""
    mi.render(sc, seed=0)                       # kernels, plans
    ts, cs = [], []
    for i in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        np.array(mi.render(sc, seed=seed0 + i))
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    return statistics.median(ts), statistics.median(cs)


def sky_scene(bsdf, res, spp):
    T = mi.ScalarTransform4f()
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
        "sensor": {"type": "orthographic",
                   "to_world": T.look_at(origin=[0, 0, 3], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": res, "height": res,
                            "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}}})


def rel_variance(bsdf, res, spp, seeds):
    sc = sky_scene(bsdf, res, spp)
    imgs = np.stack([np.array(mi.render(sc, seed=s), dtype=np.float64) for s in range(seeds)])
    mean = imgs.mean(axis=0)
    m = mean.mean(axis=2) > 0.05
    return float(imgs.var(axis=0, ddof=1)[m].mean() / mean[m].mean() ** 2)


def libctd_per_point(n=100000):
    """CPU time per point of the three batch calls a path makes, one thread,
    on the plan of the Beckmann material (the plugin's own cached plan)."""
    m = cm.Model(None, **{k: v for k, v in BECKMANN.items() if k != "type"})
    pl = m.base_plan(cm.RGB_WAVELENGTHS_UM)
    r = np.random.default_rng(0)
    wi, wo = (x / np.linalg.norm(x, axis=1, keepdims=True) for x in
              (np.abs(r.normal(size=(n, 3))), np.abs(r.normal(size=(n, 3)))))
    u = r.random((n, 3))
    out = {}
    for name, f in (("sample", lambda: pl.sample(wi, u, threads=1)),
                    ("eval", lambda: pl(wi, wo, threads=1)),
                    ("pdf", lambda: pl.pdf(wi, wo, threads=1))):
        f()
        c = time.process_time()
        for _ in range(3):
            f()
        out[name] = (time.process_time() - c) / (3 * n) * 1e9
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=8)
    a = ap.parse_args(argv)
    cls = cm.register()
    instrument(cls)
    print("mitsuba %s, llvm_ad_rgb, %dx%d, %d spp, median of %d renders; load average %.1f"
          % (mi.__version__, a.res, a.res, a.spp, a.repeat, os.getloadavg()[0]))
    pp = libctd_per_point()
    print("libctd, CPU per point, 1 thread: sample %.0f ns, eval %.0f ns, pdf %.0f ns"
          % (pp["sample"], pp["eval"], pp["pdf"]))
    for label, ours, name, ref in PAIRS:
        symbolic(False)
        _t["c"] = _t["plugin"] = _t["mitsuba_inputs"] = 0.0
        t_ctd, c_ctd = timed_render(rs.scene(ours, a.res, a.spp), a.repeat)
        # the counters include the warm-up render: scale to one render
        c, py = _t["c"] / (a.repeat + 1), (_t["plugin"] - _t["c"]) / (a.repeat + 1)
        t_wf, c_wf = timed_render(rs.scene(ref, a.res, a.spp), a.repeat)
        symbolic(True)
        t_sym, c_sym = timed_render(rs.scene(ref, a.res, a.spp), a.repeat)
        symbolic(False)
        print("%s vs %s" % (label, name))
        print("    wall: ctd %.3f s (in libctd %.3f s, plugin Python %.3f s, Mitsuba %.3f s); "
              "%s %.3f s wavefront, %.3f s symbolic; ratio %.2f / %.2f"
              % (t_ctd, c, py, t_ctd - c - py, name, t_wf, t_sym, t_ctd / t_wf, t_ctd / t_sym))
        print("    CPU:  ctd %.3f s; %s %.3f s wavefront, %.3f s symbolic; ratio %.2f / %.2f"
              % (c_ctd, name, c_wf, c_sym, c_ctd / c_wf, c_ctd / c_sym))
    r = a.res // 2
    print("relative per-pixel variance across %d seeds, uniform sky, %dx%d, %d spp:"
          % (a.seeds, r, r, a.spp))
    for label, d in (("ctd p=1 sigma_s=0 (Beckmann 0.15)", BECKMANN),
                     ("roughconductor sample_visible=true", rs.ROUGHCONDUCTOR),
                     ("roughconductor sample_visible=false",
                      dict(rs.ROUGHCONDUCTOR, sample_visible=False)),
                     ("ctd nickel-like, all lobes", rs.NICKEL),
                     ("ctd plastic, all lobes", rs.PLASTIC),
                     ("roughplastic", rs.ROUGHPLASTIC)):
        print("  %-36s %.3e" % (label, rel_variance(d, r, a.spp, a.seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
