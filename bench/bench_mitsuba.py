"""Render time and noise of the ctd BSDF against Mitsuba's built-in BSDFs.

    CTD_LIB=build/libctd.so PYTHONPATH=bindings/python \\
        build/venv/bin/python bench/bench_mitsuba.py [--res 128] [--spp 16] [--repeat 7] \\
        [--only WORD] [--seeds 8] [--null]

llvm_ad_rgb, the scene of docs/examples/render_spheres.py.  For each pair
(ctd material, built-in BSDF) it prints the median wall and CPU time of
--repeat renders at the same resolution and spp, rendered in turn with the
built-in's (after one warm-up render each that compiles the kernels and
makes the plans), and the median of the rounds' ratios; the built-in both in evaluated
(wavefront) mode, which the plugin needs and register() switches on for
the whole process, and in Mitsuba's default symbolic mode; where the
plugin's time goes (inside libctd, in the plugin's Python and conversions,
the rest in Mitsuba); and the per-pixel variance across seeds of each
BSDF's image under a uniform sky (BSDF and emitter sampling both matter
there), as the mean over the sphere's pixels of the variance divided by
the mean image's squared mean.

Besides the untextured spheres, the nickel-like and the plastic sphere with
beta and p from smooth bitmaps (TEX_NICKEL, TEX_PLASTIC); --only renders the
pairs whose label holds a word (--only textured), --seeds 0 skips the
variance.

With --null, each round also renders the scene with a trivial Python BSDF
of the plugin's interface and conversions and no libctd (null_class): the
bound on the ratio that any BSDF written in Python reaches this way.
"""
import argparse
import gc
import math
import os
import statistics
import sys
import time

import numpy as np

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")
import ctd  # noqa: E402
import ctd.mitsuba as cm  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "docs", "examples"))
import render_spheres as rs  # noqa: E402

BECKMANN = {"type": "ctd", "beta": 0.15, "p": 1.0, "eta": rs.NICKEL["eta"],
            "k": rs.NICKEL["k"]}


def smooth_map(base, amp, res=32):
    """A smooth bilinear res x res bitmap (one channel) over the sphere's
    uv: base exp(amp sin(2 pi u) cos(2 pi v)), or with base a pair
    (mean, half range) mean + half range sin(2 pi (u + v))."""
    u, v = np.meshgrid((np.arange(res) + 0.5) / res, (np.arange(res) + 0.5) / res)
    if np.ndim(base):
        data = base[0] + base[1] * np.sin(2 * np.pi * (u + v))
    else:
        data = base * np.exp(amp * np.sin(2 * np.pi * u) * np.cos(2 * np.pi * v))
    return {"type": "bitmap", "data": data[..., None].astype(np.float32), "raw": True,
            "filter_type": "bilinear"}


# Textured spheres: beta (0.096 to 0.235 for the metal, 0.13 to 0.31 for
# the plastic) and p (1 to 2) from smooth bitmaps; the built-ins get the
# same beta map as alpha where they take a texture (roughconductor; 3.6.4's
# roughplastic takes a constant alpha only).
TEX_NICKEL = dict(rs.NICKEL, beta=smooth_map(0.15, 0.45), p=smooth_map((1.5, 0.5), 0))
TEX_PLASTIC = dict(rs.PLASTIC, beta=smooth_map(0.2, 0.45), p=smooth_map((1.5, 0.5), 0))
TEX_ROUGHCONDUCTOR = dict(rs.ROUGHCONDUCTOR, alpha=smooth_map(0.15, 0.45))
PAIRS = [("ctd p=1 sigma_s=0 (Beckmann)", BECKMANN, "roughconductor", rs.ROUGHCONDUCTOR),
         ("ctd nickel-like, all lobes", rs.NICKEL, "roughconductor", rs.ROUGHCONDUCTOR),
         ("ctd plastic, all lobes", rs.PLASTIC, "roughplastic", rs.ROUGHPLASTIC),
         ("ctd nickel-like, textured beta and p", TEX_NICKEL, "roughconductor (alpha texture)",
          TEX_ROUGHCONDUCTOR),
         ("ctd plastic, textured beta and p", TEX_PLASTIC, "roughplastic", rs.ROUGHPLASTIC)]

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


def null_class():
    """A Python BSDF with the plugin's interface and its conversions
    (Dr.Jit arrays to numpy views and back, evaluated wavefront mode) but
    no libctd: rho = 0.3 / pi (so value = 0.3 cos theta_o / pi), pdf =
    cos theta_o / pi, sample from the cosine law (weight 0.3), one-sided.
    What a render costs through Mitsuba's Python-BSDF dispatch alone."""
    A = 0.3

    def np_of(x, n, dtype=np.float32):
        if isinstance(x, (bool, int, float)):
            return np.full(n, x, dtype=dtype)
        a = x.numpy()
        return a if a.size == n else np.full(n, a.reshape(-1)[0], dtype=dtype)

    def width(*xs):
        return max(dr.width(x) for x in xs)

    def spectrum(v):
        f = mi.Float(v)
        return mi.Spectrum(f, f, f)

    class NullBSDF(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.m_flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            self.m_components = [self.m_flags]

        def _value_pdf(self, si, wo, active):
            n = width(si.wi, si.uv, wo)
            ci, co = np_of(si.wi.z, n), np_of(wo.z, n)
            ok = (ci > 0) & (co > 0) & np_of(active, n, bool)
            pdf = np.where(ok, co / np.float32(math.pi), np.float32(0))
            return pdf * np.float32(A), pdf

        def eval(self, ctx, si, wo, active=True):
            return spectrum(self._value_pdf(si, wo, active)[0])

        def pdf(self, ctx, si, wo, active=True):
            return mi.Float(self._value_pdf(si, wo, active)[1])

        def eval_pdf(self, ctx, si, wo, active=True):
            v, pdf = self._value_pdf(si, wo, active)
            return spectrum(v), mi.Float(pdf)

        def sample(self, ctx, si, sample1, sample2, active=True):
            n = width(si.wi, si.uv, sample1, sample2)
            ok = (np_of(si.wi.z, n) > 0) & np_of(active, n, bool)
            u1, u2 = np_of(sample2.x, n), np_of(sample2.y, n)
            r, phi = np.sqrt(u1), np.float32(2 * math.pi) * u2
            z = np.sqrt(np.maximum(np.float32(1) - u1, np.float32(0)))
            bs = dr.zeros(mi.BSDFSample3f, n)
            bs.wo = mi.Vector3f(mi.Float(r * np.cos(phi)), mi.Float(r * np.sin(phi)),
                                mi.Float(z))
            bs.pdf = mi.Float(np.where(ok, z / np.float32(math.pi), np.float32(0)))
            bs.eta = mi.Float(1.0)
            bs.sampled_type = mi.UInt32(int(+mi.BSDFFlags.GlossyReflection))
            bs.sampled_component = mi.UInt32(0)
            return bs, spectrum(np.where(ok, np.float32(A), np.float32(0)))

        def traverse(self, callback):
            pass

        def to_string(self):
            return "NullBSDF[]"

    return NullBSDF


def symbolic(on):
    dr.set_flag(dr.JitFlag.SymbolicLoops, on)
    dr.set_flag(dr.JitFlag.SymbolicCalls, on)


def one_render(sc, seed):
    """Wall and process CPU time (all threads: Dr.Jit's pool, the plugin's
    and Python's) of one render."""
    t, c = time.perf_counter(), time.process_time()
    np.array(mi.render(sc, seed=seed))
    return time.perf_counter() - t, time.process_time() - c


def alternated(scenes, repeat):
    """{name: [(wall, cpu)] * repeat} for scenes {name: (scene, symbolic)},
    rendered in turn (A, B, C, A, B, C, ...) after one warm-up render each
    (kernels, plans), so that a change of the machine's load falls on all."""
    for sc, sym in scenes.values():
        symbolic(sym)
        mi.render(sc, seed=0)
    out = {k: [] for k in scenes}
    for i in range(repeat):
        for k, (sc, sym) in scenes.items():
            symbolic(sym)
            out[k].append(one_render(sc, 1 + i))
    symbolic(False)
    return out


def med(xs):
    return statistics.median(xs)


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
    """CPU time per lane of the plugin's two calls a path makes at each
    bounce (Model.eval_pdf, Model.sample: libctd's ctd_brdf_plan_eval_pdf_lanes,
    ctd_brdf_plan_sample_lanes and the plugin's numpy around them), one
    thread, float32 component arrays: on the Beckmann material's own plan,
    and for the nickel-like material with its own beta and p per lane
    (uniform over the textured sphere's ranges, 0.096 to 0.235 and 1 to 2;
    the plans they make, made before the timing)."""
    r = np.random.default_rng(0)
    out = {}
    for key, d, tex in (("", BECKMANN, None),
                        ("textured ", rs.NICKEL, {"beta": r.uniform(0.096, 0.235, n),
                                                  "p": r.uniform(1.0, 2.0, n)})):
        out.update({key + k: v for k, v in per_point(d, tex, n, r).items()})
    return out


def per_point(d, tex, n, r):
    """{"eval_pdf": ns, "sample": ns} per lane of the material d (a BSDF dict),
    with the per-lane fields tex (or none)."""
    m = cm.Model(None, **{k: v for k, v in d.items() if k != "type"})
    wi, wo = ([np.ascontiguousarray(c, dtype=np.float32) for c in x.T] for x in
              (np.abs(r.normal(size=(n, 3))), np.abs(r.normal(size=(n, 3)))))
    wi = [c / np.sqrt(wi[0] ** 2 + wi[1] ** 2 + wi[2] ** 2) for c in wi]
    wo = [c / np.sqrt(wo[0] ** 2 + wo[1] ** 2 + wo[2] ** 2) for c in wo]
    u = [r.random(n).astype(np.float32) for _ in range(3)]
    wl = cm.RGB_WAVELENGTHS_UM
    out = {}
    from ctd import _util
    threads = _util._threads
    ctd.set_threads(1)
    try:
        for name, f in (("eval_pdf", lambda: m.eval_pdf(cm.Lanes(wi, wo, params=tex), wl)),
                        ("sample", lambda: m.sample(cm.Lanes(wi, params=tex), u, wl))):
            f()
            best = math.inf
            for _ in range(5):
                c = time.process_time()
                f()
                best = min(best, time.process_time() - c)
            out[name] = best / n * 1e9
    finally:
        ctd.set_threads(threads)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--seeds", type=int, default=8,
                    help="seeds of the variance measurement (0: none)")
    ap.add_argument("--only", default="",
                    help="render only the pairs whose label contains this (e.g. textured)")
    ap.add_argument("--null", action="store_true",
                    help="also render each scene with a Python BSDF that does no work "
                    "(null_class) in the same rounds")
    a = ap.parse_args(argv)
    cls = cm.register()
    instrument(cls)
    if a.null:
        null = null_class()
        mi.register_bsdf("ctd_null", lambda props: null(props))
    print("mitsuba %s, llvm_ad_rgb, %dx%d, %d spp, median of %d alternated renders; "
          "load average %.1f"
          % (mi.__version__, a.res, a.res, a.spp, a.repeat, os.getloadavg()[0]))
    pp = libctd_per_point()
    print("libctd and the plugin's numpy, CPU per lane, 1 thread, best of 5: Beckmann eval_pdf "
          "%.0f ns, sample %.0f ns; nickel-like with beta and p per lane: eval_pdf %.0f ns, "
          "sample %.0f ns" % (pp["eval_pdf"], pp["sample"], pp["textured eval_pdf"],
                              pp["textured sample"]))
    for label, ours, name, ref in PAIRS:
        if a.only and a.only not in label:
            continue
        _t["c"] = _t["plugin"] = _t["mitsuba_inputs"] = 0.0
        scenes = {"ctd": (rs.scene(ours, a.res, a.spp), False),
                  "wf": (rs.scene(ref, a.res, a.spp), False)}
        if a.null:
            scenes["null"] = (rs.scene({"type": "ctd_null"}, a.res, a.spp), False)
        runs = alternated(scenes, a.repeat)
        scenes = None
        # Symbolic mode records every BSDF instance alive (a ctd one cannot
        # be recorded): after the ctd scene is gone, on its own.
        gc.collect()
        runs.update(alternated({"sym": (rs.scene(ref, a.res, a.spp), True)}, a.repeat))
        # the counters include the warm-up render: scale to one render
        c, py = _t["c"] / (a.repeat + 1), (_t["plugin"] - _t["c"]) / (a.repeat + 1)
        w = {k: med([x[0] for x in v]) for k, v in runs.items()}
        u = {k: med([x[1] for x in v]) for k, v in runs.items()}
        # against wavefront: the median of the rounds' ratios (each round's
        # two renders adjacent); against symbolic: the ratio of the medians
        rw = med([x[0] / y[0] for x, y in zip(runs["ctd"], runs["wf"])])
        rc = med([x[1] / y[1] for x, y in zip(runs["ctd"], runs["wf"])])
        print("%s vs %s" % (label, name))
        print("    wall: ctd %.3f s (in libctd %.3f s, plugin Python %.3f s, Mitsuba %.3f s); "
              "%s %.3f s wavefront, %.3f s symbolic; ratio %.2f / %.2f"
              % (w["ctd"], c, py, w["ctd"] - c - py, name, w["wf"], w["sym"], rw,
                 w["ctd"] / w["sym"]))
        print("    CPU:  ctd %.3f s; %s %.3f s wavefront, %.3f s symbolic; ratio %.2f / %.2f"
              % (u["ctd"], name, u["wf"], u["sym"], rc, u["ctd"] / u["sym"]))
        if a.null:
            nw = med([x[0] / y[0] for x, y in zip(runs["null"], runs["wf"])])
            nc = med([x[1] / y[1] for x, y in zip(runs["null"], runs["wf"])])
            print("    --null (Python BSDF, no libctd): wall %.3f s, CPU %.3f s; ratio to %s "
                  "wavefront: wall %.2f, CPU %.2f"
                  % (w["null"], u["null"], name, nw, nc))
    if a.seeds <= 1:
        return 0
    r = a.res // 2
    print("relative per-pixel variance across %d seeds, uniform sky, %dx%d, %d spp:"
          % (a.seeds, r, r, a.spp))
    for label, d in (("ctd p=1 sigma_s=0 (Beckmann 0.15)", BECKMANN),
                     ("roughconductor sample_visible=true", rs.ROUGHCONDUCTOR),
                     ("roughconductor sample_visible=false",
                      dict(rs.ROUGHCONDUCTOR, sample_visible=False)),
                     ("ctd nickel-like, all lobes", rs.NICKEL),
                     ("ctd plastic, all lobes", rs.PLASTIC),
                     ("roughplastic", rs.ROUGHPLASTIC),
                     ("ctd nickel-like, textured beta and p", TEX_NICKEL),
                     ("roughconductor, textured alpha", TEX_ROUGHCONDUCTOR),
                     ("ctd plastic, textured beta and p", TEX_PLASTIC)):
        print("  %-36s %.3e" % (label, rel_variance(d, r, a.spp, a.seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
