"""ctd.mitsuba, the Mitsuba 3 BSDF plugin, tested by rendering (make test-mitsuba).

Runs in the virtual environment of tools/mitsuba-venv.sh (mitsuba pinned):
  - the plugin's eval / pdf / sample equal ctd.BrdfPlan's, in llvm_ad_rgb,
    scalar_rgb and llvm_ad_spectral (scalar_spectral renders);
  - Mitsuba's chi-square test (mitsuba.chi2) of sample() against pdf() for
    a few materials and incidences;
  - a white furnace: a sphere under a uniform white sky, for the sweep of
    materials of tests/test_sample.c made white (a near-perfect conductor,
    a plastic with a white base): no pixel above 1 beyond the noise, and
    the image equals the albedo the plan predicts;
  - with p = 1 and sigma_s = 0 the image equals Mitsuba's roughconductor
    (Beckmann, alpha = beta) to 1e-3 mean relative difference, in a set-up
    where the estimate depends on eval only (direct lighting from point
    lights, emitter sampling only: both renders trace the same rays with
    the same random numbers);
  - no NaN or infinite value, at grazing views, for invalid lanes and with
    textured beta, p and sigma_s (checked lane by lane against uniform
    materials).
Small images, few samples, fixed seeds: a passing tree always passes.
"""
import math

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba", reason="mitsuba is not installed (tools/mitsuba-venv.sh)")
dr = pytest.importorskip("drjit")

import ctd                      # noqa: E402
import ctd.mitsuba as cm        # noqa: E402

WL = list(cm.RGB_WAVELENGTHS_UM)
NI = dict(eta=[1.98, 1.76, 1.66], k=[3.74, 3.29, 2.87])     # nickel-like
# The sweep of tests/test_sample.c: (beta, p, sigma_s, b, c, plastic).
SWEEP = [(0.15, 1.5, 0.03, 1.5, 2.5, 0), (0.1, 0.3, 0.03, 1.5, 2.5, 0),
         (0.5, 4.0, 0.03, 1.5, 2.5, 0), (0.02, 1.0, 0.03, 3.0, 2.5, 0),
         (0.3, 2.0, 0.0, 0.0, 0.0, 0), (0.1, 2.0, 0.0, 0.0, 0.0, 1),
         (0.5, 0.5, 0.1, 0.8, 2.0, 1), (0.05, 1.2, 0.05, 0.5, 3.0, 1)]


def sweep_dict(x, white=False):
    beta, p, s, b, c, plastic = x
    d = {"type": "ctd", "beta": beta, "p": p}
    if s > 0:
        d.update(sigma_s=s, b=b, c=c)
    if plastic:
        d.update(eta=1.5, albedo=1.0 if white else 0.5)
    elif white:
        d.update(eta=1.0, k=100.0)        # F > 0.9996: a near-perfect conductor
    else:
        d.update(eta=1.98, k=3.74)
    return d


def material(d):
    kw = {k: v for k, v in d.items() if k in ("beta", "p", "sigma_s", "b", "c", "eta", "k",
                                              "albedo", "q_scale")}
    return ctd.Material(**kw)


def variant(name):
    mi.set_variant(name)
    cm.register()


def rng_dirs(n, seed, grazing=False):
    r = np.random.default_rng(seed)
    v = r.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2])
    if grazing:
        v[: n // 2, 2] *= 1e-4
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def sphere_scene(bsdf, res=32, spp=4, integrator=None, emitters=None, ortho=True):
    if ortho:
        sensor = {"type": "orthographic",
                  "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 3], target=[0, 0, 0],
                                                             up=[0, 1, 0])
                  @ mi.ScalarTransform4f().scale([1.0, 1.0, 1.0])}
    else:
        sensor = {"type": "perspective", "fov": 40,
                  "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 3.2],
                                                             target=[0, 0, 0], up=[0, 1, 0])}
    sensor["film"] = {"type": "hdrfilm", "width": res, "height": res,
                      "rfilter": {"type": "box"}, "pixel_format": "rgb"}
    sensor["sampler"] = {"type": "independent", "sample_count": spp}
    d = {"type": "scene", "sensor": sensor, "sphere": {"type": "sphere", "bsdf": bsdf},
         "integrator": integrator or {"type": "path", "max_depth": 2, "hide_emitters": True}}
    d.update(emitters or {"sky": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}}})
    return mi.load_dict(d)


def render(scene, seed, spp=None):
    return np.array(mi.render(scene, seed=seed, spp=spp or 0), dtype=np.float64)


# --- the plugin is libctd's model ------------------------------------------

def si_of(wi, n):
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(np.ascontiguousarray(wi.T, dtype=np.float32))
    return si


@pytest.mark.parametrize("name", ["nickel", "plastic"])
def test_llvm_matches_plan(name):
    variant("llvm_ad_rgb")
    d = ({"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5, **NI}
         if name == "nickel" else
         {"type": "ctd", "beta": 0.2, "p": 1.5, "sigma_s": 0.012, "b": 2.5, "c": 2.5,
          "eta": 1.5, "albedo": 0.5})
    bsdf = mi.load_dict(d)
    n = 4000
    wi, wo = rng_dirs(n, 1), rng_dirs(n, 2)
    wi32, wo32 = wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64)
    plan = ctd.BrdfPlan(cm.tables(), material(d), WL)
    si, ctx = si_of(wi, n), mi.BSDFContext()
    wom = mi.Vector3f(np.ascontiguousarray(wo.T, dtype=np.float32))
    val = np.asarray(bsdf.eval(ctx, si, wom).numpy()).T
    ref = plan(wi32, wo32) * wo32[:, 2:3]
    assert np.allclose(val, ref, rtol=2e-6, atol=1e-7)
    pdf = np.asarray(bsdf.pdf(ctx, si, wom).numpy())
    assert np.allclose(pdf, plan.pdf(wi32, wo32), rtol=2e-6, atol=1e-7)
    v2, p2 = bsdf.eval_pdf(ctx, si, wom)
    assert np.array_equal(np.asarray(v2.numpy()).T, val)
    assert np.array_equal(np.asarray(p2.numpy()), pdf)
    # sample: weight = eval / pdf at the returned direction, pdf = pdf(wo)
    u = np.random.default_rng(3).random((n, 3)).astype(np.float32)
    bs, w = bsdf.sample(ctx, si, mi.Float(u[:, 0]), mi.Vector2f(np.ascontiguousarray(u[:, 1:].T)))
    wo_s = np.asarray(bs.wo.numpy()).T.astype(np.float64)
    ps, w = np.asarray(bs.pdf.numpy()), np.asarray(w.numpy()).T
    ok = ps > 0
    assert ok.mean() > 0.9
    assert np.all(w[~ok] == 0)
    e = plan(wi32[ok], wo_s[ok]) * wo_s[ok, 2:3]
    assert np.allclose(w[ok] * ps[ok, None], e, rtol=2e-4, atol=1e-6)
    assert np.allclose(ps[ok], plan.pdf(wi32[ok], wo_s[ok]), rtol=2e-4, atol=1e-6)
    for a in (val, pdf, w, ps):
        assert np.isfinite(a).all()


def test_scalar_matches_plan():
    variant("scalar_rgb")
    d = {"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5, **NI}
    bsdf = mi.load_dict(d)
    plan = ctd.BrdfPlan(cm.tables(), material(d), WL)
    ctx = mi.BSDFContext()
    wi, wo = rng_dirs(50, 4), rng_dirs(50, 5)
    for a, b in zip(wi, wo):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*a)
        a64 = np.array(si.wi, dtype=np.float64)
        b64 = np.array(mi.Vector3f(*b), dtype=np.float64)
        v = np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)))
        assert np.allclose(v, plan(a64, b64) * b64[2], rtol=2e-6, atol=1e-7)
        assert math.isclose(bsdf.pdf(ctx, si, mi.Vector3f(*b)), float(plan.pdf(a64, b64)),
                            rel_tol=2e-6, abs_tol=1e-7)
        bs, w = bsdf.sample(ctx, si, 0.3, mi.Point2f(0.6, 0.2))
        if bs.pdf > 0:
            wo_s = np.array(bs.wo, dtype=np.float64)
            assert np.allclose(np.array(w) * bs.pdf, plan(a64, wo_s) * wo_s[2], rtol=2e-4,
                               atol=1e-6)
    # a small render: finite, and the same mean as the JIT variant's
    img = render(sphere_scene(d, res=16, spp=4), seed=1)
    assert np.isfinite(img).all() and img.max() > 0.1
    variant("llvm_ad_rgb")
    ref = render(sphere_scene(d, res=16, spp=16), seed=1)
    assert abs(img.mean() - ref.mean()) < 0.02 * ref.mean()


def test_spectral():
    """Each lane at its own four wavelengths: equal to the plan of the
    material at that wavelength (eta and k per RGB wavelength interpolated
    linearly in wavelength); sample's weight is rho cos / pdf at each."""
    variant("llvm_ad_spectral")
    for d in ({"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5,
               "eta": 1.9, "k": 3.5},
              {"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5,
               **NI}):
        bsdf = mi.load_dict(d)
        n = 500
        wi, wo = rng_dirs(n, 6), rng_dirs(n, 7)
        si = si_of(wi, n)
        lam = np.random.default_rng(8).uniform(360, 830, size=(n, 4)).astype(np.float32)
        si.wavelengths = mi.Spectrum(np.ascontiguousarray(lam.T))
        ctx = mi.BSDFContext()
        wom = mi.Vector3f(np.ascontiguousarray(wo.T, dtype=np.float32))
        val = np.asarray(bsdf.eval(ctx, si, wom).numpy()).T
        u = np.random.default_rng(9).random((n, 3)).astype(np.float32)
        bs, w = bsdf.sample(ctx, si, mi.Float(u[:, 0]),
                            mi.Vector2f(np.ascontiguousarray(u[:, 1:].T)))
        ws, ps = np.asarray(w.numpy()).T, np.asarray(bs.pdf.numpy())
        wos = np.asarray(bs.wo.numpy()).T.astype(np.float64)
        wi32, wo32 = (x.astype(np.float32).astype(np.float64) for x in (wi, wo))
        order = np.argsort(WL)
        for i in range(0, n, 50):
            for j in range(4):
                lum = float(lam[i, j]) * 1e-3
                kw = {k: v for k, v in d.items() if k != "type"}
                for f in ("eta", "k"):
                    if isinstance(kw[f], list):
                        kw[f] = float(np.interp(lum, np.asarray(WL)[order],
                                                np.asarray(kw[f])[order]))
                pl = ctd.BrdfPlan(cm.tables(), ctd.Material(**kw), [lum])
                r = pl(wi32[i], wo32[i])[0] * wo32[i, 2]
                assert math.isclose(val[i, j], r, rel_tol=2e-6, abs_tol=1e-7)
                if ps[i] > 0:
                    rs = pl(wi32[i], wos[i])[0] * wos[i, 2]
                    assert math.isclose(ws[i, j] * ps[i], rs, rel_tol=2e-4, abs_tol=1e-6)
        assert (ps > 0).mean() > 0.9
        img = render(sphere_scene(d, res=16, spp=4), seed=1)
        assert np.isfinite(img).all() and 0.2 < img.mean() < 1.0
    # the scalar variant
    variant("scalar_spectral")
    img = render(sphere_scene(dict(d, **NI), res=8, spp=2), seed=1)
    assert np.isfinite(img).all() and 0.2 < img.mean() < 1.0


# --- chi-square: sample() draws from pdf() ------------------------------------

CHI2 = [({"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03, "b": 1.5, "c": 2.5, **NI},
         (10.0, 60.0, 85.0)),
        ({"type": "ctd", "beta": 0.1, "p": 0.3, "eta": 1.98, "k": 3.74}, (30.0, 80.0)),
        ({"type": "ctd", "beta": 0.5, "p": 0.5, "sigma_s": 0.1, "b": 0.8, "c": 2.0, "eta": 1.5,
          "albedo": 0.5}, (0.0, 45.0, 75.0)),
        ({"type": "ctd", "beta": 0.3, "p": 4.0, "eta": 1.98, "k": 3.74}, (50.0,)),
        # textured: the lanes' own values, the proposal of their rounded ones
        ("textured plastic", (30.0,)),
        ("textured conductor", (70.0,))]
N_CHI2 = sum(len(x[1]) for x in CHI2)


def const_tex(v):
    """A texture of one value everywhere (a float, or 3 values: RGB)."""
    data = np.full((2, 2, 3 if np.ndim(v) else 1), v, dtype=np.float32)
    return {"type": "bitmap", "data": data, "raw": True, "filter_type": "nearest"}


def textured_case(name):
    if name == "textured plastic":
        return {"type": "ctd", "beta": const_tex(0.23), "p": 1.5, "sigma_s": const_tex(0.04),
                "b": const_tex(1.2), "c": 2.5, "eta": const_tex(1.45), "albedo": const_tex(0.6)}
    return {"type": "ctd", "beta": 0.12, "p": const_tex(0.7), "c": const_tex(2.2),
            "sigma_s": 0.03, "b": 1.5, "eta": const_tex([1.98, 1.76, 1.66]),
            "k": const_tex([3.74, 3.29, 2.87])}


@pytest.mark.parametrize("d,deg", [(d, t) for d, ts in CHI2 for t in ts],
                         ids=["m%d-%g" % (i, t) for i, (_, ts) in enumerate(CHI2) for t in ts])
def test_chi2(d, deg):
    variant("llvm_ad_rgb")
    if isinstance(d, str):
        d = textured_case(d)
    from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain
    # The pdf of each cell is integrated by the trapezoid rule on ires^2
    # points: 10 resolve these lobes, 20 the peaks at the horizon of grazing
    # incidence (at Mitsuba's default of 4 the quadrature error, not the
    # sampler, fails the flat-topped p = 4 and the grazing cases).
    th = math.radians(deg)
    sample, pdf = BSDFAdapter("ctd", d, wi=[math.sin(th), 0.0, math.cos(th)])
    chi2 = ChiSquareTest(domain=SphericalDomain(), sample_func=sample, pdf_func=pdf,
                         sample_dim=3, sample_count=200000, res=41,
                         ires=20 if deg >= 80 else 10, seed=int(deg))
    ok = chi2.run(significance_level=0.01, test_count=N_CHI2, quiet=True)
    print("chi2 %s at %g deg: p-value %.4g" % (
        {k: (v if not isinstance(v, dict) else "texture") for k, v in d.items() if k != "type"},
        deg, chi2.p_value))
    assert ok, chi2.messages


def test_chi2_detects_a_wrong_pdf():
    """The chi-square test above can fail: a pdf that is 10% too wide is rejected."""
    variant("llvm_ad_rgb")
    from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain
    d = {"type": "ctd", "beta": 0.15, "p": 1.5, "eta": 1.98, "k": 3.74}
    sample, _ = BSDFAdapter("ctd", d, wi=[0.5, 0.0, math.sqrt(0.75)])
    _, wrong = BSDFAdapter("ctd", dict(d, beta=0.165), wi=[0.5, 0.0, math.sqrt(0.75)])
    chi2 = ChiSquareTest(domain=SphericalDomain(), sample_func=sample, pdf_func=wrong,
                         sample_dim=3, sample_count=200000, res=41, ires=4, seed=1)
    assert not chi2.run(significance_level=0.01, test_count=N_CHI2, quiet=True)


# --- white furnace -------------------------------------------------------------

FURNACE_SEEDS = 16


def expected_albedo(d, res, sub=6):
    """The image a perfect renderer makes of the furnace: per pixel, the
    plan's albedo at the sphere's cos theta, averaged over sub x sub points
    of the pixel (0 off the sphere); orthographic view of the unit sphere."""
    plan = ctd.BrdfPlan(cm.tables(), material(d), WL)
    t = (np.arange(res * sub) + 0.5) / (res * sub) * 2.0 - 1.0
    x, y = np.meshgrid(t, t)
    r2 = x * x + y * y
    mu = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    a = np.where((r2 < 1.0)[..., None], plan.albedo(mu), 0.0)
    return a.reshape(res, sub, res, sub, 3).mean(axis=(1, 3))


# Materials whose own albedo exceeds 1 somewhere: white conductors with a
# diffraction lobe (with Q = F the lobe carries about, not at most, the
# (1 - A_spec) F G the specular lobe loses; with the shipped energy-fitted conv
# tables, whose two-parameter lobe still has too much energy at grazing
# incidence, docs/conv.md): index in SWEEP -> max albedo (1.043 and 1.032 with
# the previous, unweighted fit).
ABOVE_ONE = {0: 1.0166, 3: 1.0263}


@pytest.mark.parametrize("white", [False, True], ids=["sweep", "white"])
@pytest.mark.parametrize("i", range(len(SWEEP)))
def test_white_furnace(i, white):
    """A sphere under a uniform white sky.  The sweep's materials (nickel-
    like, plastic with albedo 0.5): no pixel above 1 beyond the noise.
    Their white versions (F ~ 1 conductor, white base): the image is the
    albedo the plan predicts, and no pixel is above 1 beyond the noise
    where that albedo is at most 1 (ABOVE_ONE lists the exceptions)."""
    variant("llvm_ad_rgb")
    d = sweep_dict(SWEEP[i], white=white)
    res, spp = 24, 4
    scene = sphere_scene(d, res=res, spp=spp)
    imgs = np.stack([render(scene, seed=s) for s in range(FURNACE_SEEDS)])
    assert np.isfinite(imgs).all()
    mean = imgs.mean(axis=0)
    se = imgs.std(axis=0, ddof=1) / math.sqrt(FURNACE_SEEDS)
    exp = expected_albedo(d, res)
    mu = np.linspace(0.005, 1.0, 200)
    amax = ctd.BrdfPlan(cm.tables(), material(d), WL).albedo(mu).max()
    top = max(1.0, amax) if white and i in ABOVE_ONE else 1.0
    excess = (mean - top) / np.maximum(se, 1e-4)
    diff = (mean - exp).mean()
    se_mean = math.sqrt((se ** 2).sum()) / mean.size
    print("furnace %s: max pixel %.4f, max (pixel - %.3f) / s.e. %.2f; max albedo %.4f; image "
          "mean %.5f, predicted %.5f, difference %.2e (s.e. %.1e)"
          % (d, mean.max(), top, excess.max(), amax, mean.mean(), exp.mean(), diff, se_mean))
    assert (mean <= top + 6.0 * se + 2e-3).all(), "pixels above %g beyond the noise" % top
    if white and i in ABOVE_ONE:
        assert abs(amax - ABOVE_ONE[i]) < 5e-3
    else:
        assert amax <= 1.0 + 2e-3
    # the sphere's mean is the albedo the plan predicts (unbiased weights)
    assert abs(diff) < 4.0 * se_mean + 2e-3


# --- roughconductor ------------------------------------------------------------

def direct_scene(bsdf, res=48, spp=4):
    lights = {"key": {"type": "point", "position": [2.0, 2.5, 3.0],
                      "intensity": {"type": "rgb", "value": 12.0}},
              "rim": {"type": "point", "position": [-3.0, 0.5, -1.0],
                      "intensity": {"type": "rgb", "value": 8.0}}}
    return sphere_scene(bsdf, res=res, spp=spp, ortho=False, emitters=lights,
                        integrator={"type": "direct", "emitter_samples": 1, "bsdf_samples": 0})


def mean_rel_diff(a, b, floor=1e-3):
    """mean over the pixels and channels where the reference b exceeds
    floor (relative to its maximum) of |a - b| / b."""
    m = b > floor * b.max()
    return float(np.mean(np.abs(a[m] - b[m]) / b[m]))


@pytest.mark.parametrize("beta", [0.05, 0.1, 0.2])
def test_roughconductor(beta):
    variant("llvm_ad_rgb")
    ours = {"type": "ctd", "beta": beta, "p": 1.0, **NI}
    ref = {"type": "roughconductor", "distribution": "beckmann", "alpha": beta,
           "eta": {"type": "srgb", "color": NI["eta"], "unbounded": True},
           "k": {"type": "srgb", "color": NI["k"], "unbounded": True}}
    a = render(direct_scene(ours), seed=3)
    b = render(direct_scene(ref), seed=3)
    d = mean_rel_diff(a, b)
    print("roughconductor beta = alpha = %g: mean relative difference %.2e, "
          "max relative %.2e over %d values" % (beta, d, np.max(np.abs(a - b)[b > 1e-3 * b.max()]
                                                           / b[b > 1e-3 * b.max()]),
                                                  int((b > 1e-3 * b.max()).sum())))
    assert d < 1e-3
    # and the test can fail: beta 2% off is seen
    c = render(direct_scene(dict(ours, beta=beta * 1.02)), seed=3)
    assert mean_rel_diff(c, b) > 2e-3


# --- no NaN, no infinity --------------------------------------------------------

def test_no_nan_direct_calls():
    variant("llvm_ad_rgb")
    for x in SWEEP:
        bsdf = mi.load_dict(sweep_dict(x))
        n = 3000
        wi = rng_dirs(n, 9, grazing=True)
        wo = rng_dirs(n, 10, grazing=True)
        wi[:10] = [0.0, 0.0, 0.0]                 # invalid lanes
        wi[10:20, 2] = -0.3                       # below the surface
        wi[20:30] = [1.0, 0.0, 0.0]               # at the horizon
        wo[30:40] = [0.0, 0.0, -1.0]
        wi[40:50] = [1.0, 0.0, 1e-7]
        si, ctx = si_of(wi, n), mi.BSDFContext()
        wom = mi.Vector3f(np.ascontiguousarray(wo.T, dtype=np.float32))
        v, p = bsdf.eval_pdf(ctx, si, wom)
        u = np.random.default_rng(11).random((n, 3)).astype(np.float32)
        bs, w = bsdf.sample(ctx, si, mi.Float(u[:, 0]),
                            mi.Vector2f(np.ascontiguousarray(u[:, 1:].T)))
        for a in (v, p, w, bs.pdf, bs.wo):
            a = np.asarray(a.numpy())
            assert np.isfinite(a).all()
        assert np.all(np.asarray(v.numpy())[:, :20] == 0)
        assert np.all(np.asarray(w.numpy())[:, :20] == 0)


def test_no_nan_renders_grazing():
    """Every material of the sweep, a sphere seen edge-on by a grazing light
    and a sky, path traced: every pixel finite."""
    variant("llvm_ad_rgb")
    for x in SWEEP:
        d = sweep_dict(x)
        em = {"sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}},
              "sun": {"type": "directional", "direction": [0.0, -1.0, -0.02],
                      "irradiance": {"type": "rgb", "value": 5.0}}}
        img = render(sphere_scene(d, res=24, spp=4, emitters=em,
                                  integrator={"type": "path", "max_depth": 4}), seed=2)
        assert np.isfinite(img).all(), d


def checker(v0, v1):
    return {"type": "checkerboard", "color0": v0, "color1": v1,
            "to_uv": mi.ScalarTransform4f().scale([4.0, 4.0, 1.0])}


def lanes_uv(n, seed):
    wi, wo = rng_dirs(n, seed), rng_dirs(n, seed + 1)
    uv = np.random.default_rng(seed + 2).random((n, 2)).astype(np.float32)
    si, ctx = si_of(wi, n), mi.BSDFContext()
    si.uv = mi.Point2f(np.ascontiguousarray(uv.T))
    wom = mi.Vector3f(np.ascontiguousarray(wo.T, dtype=np.float32))
    return si, ctx, wom


def proposal_plan(d, textured):
    """The plan whose proposal lanes of d's constant values sample when the
    fields `textured` are textures: their values rounded as the plugin
    rounds them."""
    kw = {k: v for k, v in d.items() if k != "type"}
    for f in set(textured) & set(kw):
        v = np.float64(np.float32(kw[f]) if np.ndim(kw[f]) == 0 else
                       np.mean(np.float32(kw[f])))
        kw[f] = float(cm._proposal_value(f, np.array([v]))[0])
    return ctd.BrdfPlan(cm.tables(), material(dict(kw, type="ctd")), WL)


@pytest.mark.parametrize("fields", ["beta p sigma_s", "eta k albedo b c"])
def test_textures_lane_by_lane(fields):
    """Textured fields (bitmaps; eta and k RGB-valued): each lane's
    value equals the uniform material of its texel, and its pdf equals the
    proposal's, the plan of the texel's values rounded to the grid."""
    variant("llvm_ad_rgb")
    if fields == "beta p sigma_s":
        base = {"type": "ctd", "b": 1.5, "c": 2.5, **NI}
        t0 = dict(beta=0.1, p=1.5, sigma_s=0.03)
        t1 = dict(beta=0.3, p=0.8, sigma_s=0.0)
    else:
        base = {"type": "ctd", "beta": 0.2, "p": 1.3, "sigma_s": 0.02}
        t0 = dict(eta=[1.98, 1.76, 1.66], k=[3.74, 3.29, 2.87], albedo=0.0, b=1.5, c=2.5)
        t1 = dict(eta=[1.5, 1.5, 1.5], k=[0.0, 0.0, 0.0], albedo=0.7, b=0.8, c=3.0)
    tex = mi.load_dict(dict(base, **{f: pattern(t0[f], t1[f]) for f in t0}))
    n = 2000
    si, ctx, wom = lanes_uv(n, 12)
    v = np.asarray(tex.eval(ctx, si, wom).numpy()).T
    v2, p = tex.eval_pdf(ctx, si, wom)
    v2, p = np.asarray(v2.numpy()).T, np.asarray(p.numpy())
    assert np.array_equal(v, v2)
    # which texel each lane reads: the checkerboard itself, evaluated
    cell = np.asarray(mi.load_dict(pattern(0.1, 0.3)).eval_1(si).numpy()) > 0.2
    assert 0.3 < cell.mean() < 0.7
    u = np.random.default_rng(15).random((n, 3)).astype(np.float32)
    bs, w = tex.sample(ctx, si, mi.Float(u[:, 0]), mi.Vector2f(np.ascontiguousarray(u[:, 1:].T)))
    ws, ps = np.asarray(w.numpy()).T, np.asarray(bs.pdf.numpy())
    wos = np.asarray(bs.wo.numpy()).T.astype(np.float64)
    for c, t in ((False, t0), (True, t1)):
        d = dict(base, **t)
        uni = mi.load_dict(d)
        vu = np.asarray(uni.eval(ctx, si, wom).numpy()).T
        # (texels hold float32 values: 0.1 there is 0.1 + 1.5e-9)
        assert np.allclose(v[cell == c], vu[cell == c], rtol=1e-5, atol=1e-9)
        assert not np.allclose(v[cell != c], vu[cell != c])
        a = np.asarray(si.wi.numpy()).T.astype(np.float64)[cell == c]
        b = np.asarray(wom.numpy()).T.astype(np.float64)[cell == c]
        pp = proposal_plan(d, t0)
        assert np.allclose(p[cell == c], pp.pdf(a, b), rtol=1e-5, atol=1e-9)
        # sample: the proposal's draw and density, the texel's own BRDF
        k = (cell == c) & (ps > 0)
        assert k.sum() > 0.8 * (cell == c).sum()
        a = np.asarray(si.wi.numpy()).T.astype(np.float64)[k]
        assert np.allclose(ps[k], pp.pdf(a, wos[k]), rtol=1e-4, atol=1e-7)
        ref = ctd.BrdfPlan(cm.tables(), material(d), WL)(a, wos[k]) * wos[k, 2:3]
        assert np.allclose(ws[k] * ps[k, None], ref, rtol=2e-4, atol=1e-6)
    assert np.isfinite(v).all() and np.isfinite(p).all()


def pattern(v0, v1, res=4):
    """A nearest-filtered res x res bitmap alternating v0 and v1 (floats or
    RGB values, unbounded).  (Mitsuba 3.6.4's checkerboard gives color1
    through eval_1 where eval gives color0, so it cannot stand for mixed
    float and RGB fields.)"""
    v0, v1 = np.atleast_1d(np.float32(v0)), np.atleast_1d(np.float32(v1))
    i, j = np.meshgrid(np.arange(res), np.arange(res), indexing="ij")
    data = np.where(((i + j) % 2 == 0)[..., None], v0, v1).astype(np.float32)
    return {"type": "bitmap", "data": data, "raw": True, "filter_type": "nearest"}


def test_textures_same_image_as_constants():
    """A BSDF whose eta, k, albedo, beta, b and c are textures of one value
    renders the image of the same constants (direct light, emitter sampling:
    eval alone), in llvm_ad_rgb and scalar_rgb; an RGB bitmap of albedo
    (bilinear, every lane distinct) equals per-lane plans lane by lane."""
    for var in ("llvm_ad_rgb", "scalar_rgb"):
        variant(var)
        for const in ({"type": "ctd", "beta": 0.25, "p": 1.5, "sigma_s": 0.03, "b": 1.5,
                       "c": 2.5, "eta": 1.5, "albedo": [0.5, 0.25, 0.75]},
                      {"type": "ctd", "beta": 0.125, "p": 1.0, "eta": [2.0, 1.75, 1.625],
                       "k": [3.75, 3.25, 2.875]}):
            tex = {k: (const_tex(v) if k not in ("type", "p", "sigma_s") else v)
                   for k, v in const.items()}
            a = render(direct_scene(const, res=16 if var == "scalar_rgb" else 24), seed=3)
            b = render(direct_scene(tex, res=16 if var == "scalar_rgb" else 24), seed=3)
            assert a.max() > 0.05
            assert np.allclose(a, b, rtol=1e-5, atol=1e-6 * a.max()), np.abs(a - b).max()
    variant("llvm_ad_rgb")
    data = np.random.default_rng(20).uniform(0.1, 0.9, size=(8, 8, 3)).astype(np.float32)
    d = {"type": "ctd", "beta": 0.2, "p": 1.5, "eta": 1.5,
         "albedo": {"type": "bitmap", "data": data, "raw": True, "filter_type": "bilinear"}}
    bsdf = mi.load_dict(d)
    n = 400
    si, ctx, wom = lanes_uv(n, 30)
    v = np.asarray(bsdf.eval(ctx, si, wom).numpy()).T
    alb = np.asarray(mi.load_dict(d["albedo"]).eval(si).numpy()).T
    assert len(np.unique(alb[:, 0])) > n // 2
    a = np.asarray(si.wi.numpy()).T.astype(np.float64)
    b = np.asarray(wom.numpy()).T.astype(np.float64)
    for i in range(0, n, 20):
        pl = ctd.BrdfPlan(cm.tables(), ctd.Material(beta=0.2, p=1.5, eta=1.5,
                                                    albedo=alb[i].astype(np.float64)), WL)
        assert np.allclose(v[i], pl(a[i], b[i]) * b[i, 2], rtol=1e-5, atol=1e-9)


def test_textures_render():
    """Textured spheres (checkerboards, and bilinear bitmaps, whose every
    lane differs) render finite in llvm_ad_rgb and scalar_rgb, with few
    plans: the proposals' grid bounds them."""
    for v in ("llvm_ad_rgb", "scalar_rgb"):
        variant(v)
        d = {"type": "ctd", "b": 1.5, "c": 2.5, **NI, "beta": checker(0.05, 0.3),
             "p": checker(2.0, 0.6), "sigma_s": checker(0.0, 0.05)}
        img = render(sphere_scene(d, res=16, spp=4), seed=5)
        assert np.isfinite(img).all() and img.max() > 0.05
    variant("llvm_ad_rgb")
    data = np.array([[0.05, 0.4], [0.2, 0.1]], dtype=np.float32)[..., None]
    rgb = np.random.default_rng(21).uniform(0.0, 1.0, size=(4, 4, 3)).astype(np.float32)
    d = {"type": "ctd", "p": 1.2, "eta": 1.5, "sigma_s": 0.02, "b": 1.5, "c": 2.5,
         "beta": {"type": "bitmap", "data": data, "raw": True, "filter_type": "bilinear"},
         "albedo": {"type": "bitmap", "data": rgb, "raw": True, "filter_type": "bilinear"}}
    cm.clear_caches()
    img = render(sphere_scene(d, res=16, spp=2), seed=6)
    assert np.isfinite(img).all() and img.max() > 0.05
    # beta over [0.05, 0.4] and albedo over [0, 1]: a few hundred grid cells
    # at most, far fewer than the 500 distinct lanes
    assert len(cm._plans) < 400, len(cm._plans)


def test_textured_lanes_model():
    """The numpy core (Model) on textured lanes that make many proposal
    plans (smooth beta, p, sigma_s per lane), lane by lane: rho equals the
    base material's plan with each lane's fields (ctd.BrdfPlan, texture=)
    and eval_pdf's pdf the proposal plan's (the lane's values rounded to the
    grid) to 1e-12; sample draws the proposal's wo and pdf (that plan's own
    sample at the same u) with weight rho cos theta_o / pdf, rho the lane's
    own at the drawn direction; lanes outside the domain (beta <= 0, an
    albedo above 1 whose proposal exists) and inactive lanes give zeros."""
    base = dict(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=1.5, albedo=0.5)
    m = cm.Model(None, **base)
    n = 800
    r = np.random.default_rng(31)
    wi, wo = rng_dirs(n, 32, grazing=True), rng_dirs(n, 33)
    wi[5] = wo[6] = 0.0                                   # bad directions
    tex = {"beta": r.uniform(0.1, 0.25, n), "p": r.uniform(1.0, 2.0, n),
           "sigma_s": r.uniform(0.015, 0.025, n), "albedo": r.uniform(0.4, 0.6, n)}
    tex["beta"][7] = -0.1                                 # no proposal
    tex["albedo"][8] = 1.2                                # a proposal, a bad material
    act = (r.random(n) < 0.8).astype(np.uint8)            # and inactive lanes
    act[5:9] = 1
    on = act.view(bool)
    comp = [np.ascontiguousarray(x, dtype=np.float32) for x in (*wi.T, *wo.T)]
    u = [r.random(n).astype(np.float32) for _ in range(3)]
    prm = {k: v.copy() for k, v in tex.items()}
    with pytest.warns(UserWarning, match="outside its domain"):
        rho, pdf = m.eval_pdf(cm.Lanes(comp[:3], comp[3:], act, prm), WL)
    wos, w, ps, lobe = m.sample(cm.Lanes(comp[:3], None, act, prm), u, WL)
    a, b = (np.column_stack(c).astype(np.float64) for c in (comp[:3], comp[3:]))
    ws = np.column_stack(wos).astype(np.float64)
    own = ctd.BrdfPlan(cm.tables(), ctd.Material(**base), WL)
    want, st = own(a, b, texture=tex, return_status=True)
    want[~on] = 0.0
    np.testing.assert_allclose(rho, want, rtol=1e-12, atol=0)
    q = np.column_stack([cm._proposal_value(f, tex[f]) for f in tex])
    keys = {tuple(x) for x in q[on & (st == 0)]}
    assert len(keys) > 40                                 # many proposal plans
    got_pdf, drawn = np.zeros(n), np.zeros(n, bool)
    for key in keys:
        k = on & (st == 0) & (q == key).all(axis=1)
        pp = ctd.BrdfPlan(cm.tables(), ctd.Material(**dict(base, **dict(zip(tex, key)))), WL)
        got_pdf[k] = pp.pdf(a[k], b[k])
        uu = np.column_stack(u).astype(np.float64)[k]
        wo_p, _, pdf_p = pp.sample(a[k], uu)
        np.testing.assert_array_equal(ws[k], wo_p.astype(np.float32).astype(np.float64))
        np.testing.assert_allclose(ps[k], pdf_p, rtol=1e-12, atol=0)
        drawn[k] = pdf_p > 0
    np.testing.assert_allclose(pdf, got_pdf, rtol=1e-12, atol=0)
    assert drawn.sum() > 0.8 * on.sum()
    rho_s, _ = own(a, ws, texture=tex, return_status=True)
    np.testing.assert_allclose(w[drawn] * ps[drawn, None], rho_s[drawn] * ws[drawn, 2:3],
                               rtol=1e-12, atol=0)
    zero = ~on | (st != 0)                 # eval_pdf: a bad wi, wo or material
    assert zero[[5, 6, 7, 8]].all()
    zero_s = ~on                           # sample: a bad wi or material
    zero_s[[5, 7, 8]] = True
    for x, z in ((rho, zero), (pdf, zero), (w, zero_s), (ps, zero_s), (ws, zero_s),
                 (lobe, zero_s)):
        assert np.isfinite(x).all() and (x[z] == 0).all()


def test_group_key():
    """Lanes get equal keys exactly when their cells are equal (zeros and
    lanes not ok included), also when the cells' spans overflow 64 bits
    combined (then renumbered) and beyond int16."""
    r = np.random.default_rng(40)
    n = 3000
    for spans in ([3, 5], [40] * 3, [2 ** 20] * 4):
        cells = [r.integers(-s, s, n).astype(np.float64) for s in spans]
        for c in cells:
            c[r.random(n) < 0.05] = -np.inf          # a value 0
        ok = r.random(n) < 0.9
        key = cm._group_key(cells, ok)
        assert (key[~ok] == -1).all() and (key[ok] >= 0).all()
        rows = np.column_stack(cells)[ok]
        _, want = np.unique(rows, axis=0, return_inverse=True)
        _, got = np.unique(key[ok], return_inverse=True)
        # the same partition: a one-to-one map between the two labelings
        pairs = set(zip(want.reshape(-1).tolist(), got.reshape(-1).tolist()))
        assert len(pairs) == len(set(want.reshape(-1).tolist())) == len(set(got.tolist()))
