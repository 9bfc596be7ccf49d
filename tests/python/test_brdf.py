"""ctd.brdf / ctd.Material over numpy arrays, against an independent numpy
Beckmann Cook-Torrance, closed forms, reciprocity and the C tables."""
import ctypes

import numpy as np
import pytest
from scipy import special

import ctd

WL = np.array([0.645, 0.526, 0.444])


@pytest.fixture(scope="module")
def tables():
    # small tables around p = 1.5, c = 2.5 (a conv table of the full range takes minutes)
    return {
        "g1": ctd.generate("g1", range="compact", overrides={"p": (1.4, 1.6, 3)}, threads=2),
        "renorm": ctd.generate("renorm", range="compact",
                               overrides={"sin_theta": {"n": 24}, "b": (1.5, 7.0, 8),
                                          "c": (2.4, 2.6, 2)}, threads=2),
        "conv": ctd.generate("conv", range="compact",
                             overrides={"p": (1.5, 1.5, 1), "beta": (0.15, 0.2, 2),
                                        "c": (2.5, 2.5, 1), "u": (0.0, 7.0, 6)}, threads=2),
    }


def dirs(rng, n):
    ct = rng.uniform(0.05, 1.0, n)
    ph = rng.uniform(0, 2 * np.pi, n)
    st = np.sqrt(1 - ct * ct)
    return np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)


def fresnel_ref(c, n):
    nct = np.sqrt(n * n - (1 - c * c) + 0j)
    rs = (c - nct) / (c + nct)
    rp = (n * n * c - nct) / (n * n * c + nct)
    return 0.5 * (abs(rs) ** 2 + abs(rp) ** 2)


def beckmann_ref(wi, wo, alpha, n):
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    ch = h[..., 2]
    tan2 = (1 - ch * ch) / (ch * ch)
    D = np.exp(-tan2 / alpha ** 2) / (np.pi * alpha ** 2 * ch ** 4)

    def lam(w):
        c = w[..., 2]
        nu = c / (np.sqrt(1 - c * c) * alpha)
        return -special.erfc(nu) / 2 + np.exp(-nu * nu) / (2 * nu * np.sqrt(np.pi))
    li, lo = lam(wi), lam(wo)
    phi = np.abs(np.angle(np.exp(1j * (np.arctan2(wi[..., 1], wi[..., 0]) -
                                        np.arctan2(wo[..., 1], wo[..., 0])))))
    lm = 4.41 * phi / (4.41 * phi + 1)
    G = 1 / (1 + np.maximum(li, lo) + lm * np.minimum(li, lo))
    cd = np.sum(wi * h, axis=-1)
    return fresnel_ref(cd, n) * D * G / (4 * wi[..., 2] * wo[..., 2])


def test_beckmann_p1():
    rng = np.random.default_rng(3)
    wi, wo = dirs(rng, 500), dirs(rng, 500)
    m = ctd.Material(beta=0.3, p=1.0, eta=1.98, k=3.74)
    got = ctd.brdf(None, m, wi, wo, WL)
    assert got.shape == (500, 3)
    want = beckmann_ref(wi, wo, 0.3, 1.98 + 3.74j)
    np.testing.assert_allclose(got, np.repeat(want[:, None], 3, axis=1), rtol=1e-9)


def test_shapes_broadcast_and_lobes(tables):
    m = ctd.Material(beta=0.17, p=1.5, sigma_s=0.03, b=1.2, c=2.5, eta=1.98, k=3.74)
    rng = np.random.default_rng(5)
    wo = dirs(rng, 12).reshape(3, 4, 3)
    wi = np.array([0.3, 0.1, 0.9])
    out = ctd.brdf(tables, m, wi, wo, WL)
    assert out.shape == (3, 4, 3)
    one = ctd.brdf(tables, m, wi, wo, 0.5)
    assert one.shape == (3, 4, 1)
    parts = [ctd.brdf(tables, m, wi, wo, WL, lobes=x) for x in ("specular", "diffraction", "diffuse")]
    np.testing.assert_allclose(out, parts[0] + parts[1] + parts[2], rtol=1e-14)
    assert np.all(parts[2] == 0) and np.all(parts[1] > 0)
    np.testing.assert_allclose(ctd.brdf(tables, m, wi, wo, WL, lobes="specular+diffraction"),
                               parts[0] + parts[1], rtol=1e-14)
    # reciprocity, with tables
    np.testing.assert_allclose(ctd.brdf(tables, m, wo, wi, WL), out, rtol=1e-12)
    # below the horizon: zero
    assert np.all(ctd.brdf(tables, m, [0.6, 0, -0.8], wo, WL) == 0)
    _, cl = ctd.brdf(tables, m, wi, wo, WL, return_clamped=True)
    assert cl.shape == (3, 4)


def test_spectral_material_and_plastic(tables):
    eta = np.array([1.98, 1.76, 1.66])
    k = np.array([3.74, 3.29, 2.87])
    m = ctd.Material(beta=0.2, p=1.5, eta=eta, k=k)
    wi = np.array([0.0, 0.0, 1.0])
    out = ctd.brdf(tables, m, wi, wi, WL)
    for j in range(3):
        mj = ctd.Material(beta=0.2, p=1.5, eta=eta[j], k=k[j])
        assert out[j] == pytest.approx(ctd.brdf(tables, mj, wi, wi, WL[j])[0], rel=1e-14)
    with pytest.raises(ValueError):
        ctd.brdf(tables, m, wi, wi, [0.5, 0.6])           # 3 indices for 2 wavelengths
    # plastic: diffuse lobe = albedo/pi (1 - F(cos i)) (1 - F(cos o))
    p = ctd.Material(beta=0.2, p=1.5, eta=1.5, albedo=0.7)
    wo = np.array([0.6, 0.0, 0.8])
    d = ctd.brdf(tables, p, wi, wo, WL, lobes="diffuse")
    want = 0.7 / np.pi * (1 - fresnel_ref(1.0, 1.5)) * (1 - fresnel_ref(0.8, 1.5))
    np.testing.assert_allclose(d, want, rtol=1e-13)


def test_table_matches_direct_specular(tables):
    """Specular lobe (g1 + renorm tables) against the direct evaluators:
    g1 and T enter through smooth maps, so a few times the recorded errors."""
    m = ctd.Material(beta=0.17, p=1.5, sigma_s=0.03, b=1.2, c=2.5, eta=1.98, k=3.74)
    rng = np.random.default_rng(11)
    wi, wo = dirs(rng, 50), dirs(rng, 50)
    a = ctd.brdf(tables, m, wi, wo, WL, lobes="specular")
    b = ctd.brdf({}, m, wi, wo, WL, lobes="specular", direct=True)
    eg = float(tables["g1"].meta["error.max_abs.g1"])
    et = float(tables["renorm"].meta["error.max_abs.sigma_rel2"])
    assert np.all(np.abs(a - b) <= b * (40 * eg + 4 * et) + 1e-300)


def test_material_errors():
    with pytest.raises(ctd.CtdError) as e:
        ctd.Material(beta=0.1, p=1.0, sigma_s=0.1, b=1.0, c=1.0, eta=1.5)
    assert e.value.name == "CTD_E_INVAL"
    assert "c must be finite and > 1" in str(e.value)       # ctd_material_problem
    for bad, field in ((dict(beta=-0.1), "beta"), (dict(k=-1.0), "k"),
                       (dict(albedo=1.2), "albedo"), (dict(sigma_s=-0.01), "sigma_s")):
        kw = dict(beta=0.1, p=1.0, eta=1.5)
        kw.update(bad)
        with pytest.raises(ctd.CtdError) as e:
            ctd.Material(**kw)
        assert e.value.detail.startswith(field + " ")
    with pytest.raises(ctd.CtdError) as e:                  # per wavelength, at plan time
        ctd.brdf(None, ctd.Material(beta=0.1, p=1.0, eta=[1.5, -1.0]), [0, 0, 1], [0, 0, 1],
                 [0.5, 0.6])
    assert "eta_wl" in e.value.detail
    with pytest.raises(ValueError):
        ctd.Material(beta=0.1, p=1.0, sigma_s=0.1, eta=1.5)     # b, c missing
    with pytest.raises(ValueError):
        ctd.Material(beta=np.nan, p=1.0)
    with pytest.raises(TypeError):
        ctd.Material(beta=0.1, p=1.0, eta=1.5 + 3j)
    m = ctd.Material(beta=0.1, p=1.0, eta=1.5)
    with pytest.raises(ValueError):
        ctd.brdf(None, m, [0, 0, 1], [0, 1], 0.5)               # not (..., 3)
    with pytest.raises(ValueError):
        ctd.brdf(None, m, [0, 0, 1], [0, 0, np.nan], 0.5)
    with pytest.raises(ValueError):
        ctd.brdf(None, m, [0, 0, 0], [0, 0, 1], 0.5)
    with pytest.raises(ValueError):
        ctd.brdf(None, m, [0, 0, 1], [0, 0, 1], -0.5)
    with pytest.raises(ValueError):
        ctd.brdf(None, m, [0, 0, 1], [0, 0, 1], 0.5, lobes="glossy")


def full_ref(tables, beta, p, sigma_s, b, c, n, wi, wo, wl):
    """The whole two-scale model (PHYSICS.md section 1) in numpy, with the
    tables looked up through Table.eval (ctd_table_eval), complex Fresnel,
    phi from the azimuths: independent of src/runtime/brdf.c's plans, whose
    straight-line path (quick_core) this exercises through ctd.brdf."""
    wi = wi / np.linalg.norm(wi, axis=-1, keepdims=True)
    wo = wo / np.linalg.norm(wo, axis=-1, keepdims=True)
    h = wi + wo
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    ch = h[..., 2]
    sh2 = 1 - ch * ch
    cd = np.clip(np.sum(wi * h, axis=-1), 0, 1)
    sd = np.sqrt(np.maximum(0, 1 - cd * cd))

    def g1(w):
        sn = np.hypot(w[..., 0], w[..., 1])
        g = tables["g1"].eval(p=np.full(sn.shape, p), t=beta * sn / w[..., 2])[..., 0]
        return np.clip(g, 0, 1)
    gi, go = g1(wi), g1(wo)
    ga, gb = np.minimum(gi, go), np.maximum(gi, go)
    phi = np.abs(np.angle(np.exp(1j * (np.arctan2(wi[..., 1], wi[..., 0]) -
                                        np.arctan2(wo[..., 1], wo[..., 0])))))
    lm = np.where(gb < 1, 4.41 * phi / (4.41 * phi + 1), 0.0)
    G = 1 / (1 + (1 / ga - 1) + lm * (1 / gb - 1))
    F = fresnel_ref(cd, n)
    norm = p / (np.pi * special.gamma(1 / p)) / beta ** 2
    D = norm * np.exp(-((sh2 / (ch * ch)) / beta ** 2) ** p) / ch ** 4
    out = []
    for lam in wl:
        B = b / lam
        ones = np.ones(cd.shape)
        T = tables["renorm"].eval(sin_theta=sd, b=B * ones, c=c * ones)[..., 0]
        A = np.exp(-(4 * np.pi * sigma_s * cd / lam) ** 2 * T)
        cv = tables["conv"].eval(p=p * ones, beta=beta * ones, c=c * ones, u=B * cd)
        C = cv[..., 0] * (1 + 4 * cv[..., 1] ** 2 * sh2) ** (-(c + 1) / 2)
        out.append(A * F * D * G / (4 * wi[..., 2] * wo[..., 2]) +
                   -np.expm1(-(4 * np.pi * sigma_s * cd / lam) ** 2 * T) * F * G * C * norm *
                   B * B * (c - 1) / (2 * np.pi) / T)
    return np.stack(out, axis=-1)


@pytest.mark.parametrize("nw", [1, 2, 3, 4])
def test_full_model_with_tables(tables, nw):
    """ctd.brdf with tables, 1 to 4 wavelengths (the plans' straight-line
    path), against full_ref at random pairs, grazing ones and mirror pairs
    (h = n): the same to rounding (the conditioning of D's tail e^-y is
    y ulps; y <= 746)."""
    rng = np.random.default_rng(17 + nw)
    wl = np.array([0.645, 0.526, 0.444, 0.58])[:nw]
    wi, wo = dirs(rng, 400), dirs(rng, 400)
    wi[::5, 2] = rng.uniform(0.002, 0.01, 80)
    wi[::5, :2] *= (np.sqrt(1 - wi[::5, 2] ** 2) / np.hypot(wi[::5, 0], wi[::5, 1]))[:, None]
    wo[::7] = wi[::7] * [-1, -1, 1]
    for beta, p in ((0.17, 1.5), (0.15, 1.0)):
        m = ctd.Material(beta=beta, p=p, sigma_s=0.03, b=1.2, c=2.5, eta=1.98, k=3.74)
        got = ctd.brdf(tables, m, wi, wo, wl)
        quick = getattr(ctd._lib.lib, "ctd__brdf_plan_quick", None)  # internal, src/runtime/brdf.c
        if quick is not None:
            quick.argtypes, quick.restype = [ctypes.c_void_p], ctypes.c_int
            plan = ctd._brdf.BrdfPlan(tables, m, wl)
            assert quick(plan._ptr) == nw                 # the path under test was taken
        want = full_ref(tables, beta, p, 0.03, 1.2, 2.5, 1.98 + 3.74j, wi, wo, wl)
        assert np.all(np.isfinite(got)) and np.all(got >= 0)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300)


def test_missing_table_is_an_error(tables):
    """A table a lobe needs must be given, or direct evaluation asked for:
    a dict without conv does not silently run the 15-40 ms convolution."""
    m = ctd.Material(beta=0.17, p=1.5, sigma_s=0.03, b=1.2, c=2.5, eta=1.98, k=3.74)
    wi, wo = [0.3, 0.0, 0.9], [-0.3, 0.1, 0.9]
    part = {"g1": tables["g1"], "renorm": tables["renorm"]}
    with pytest.raises(ctd.CtdError) as e:
        ctd.brdf(part, m, wi, wo, WL)
    assert e.value.name == "CTD_E_NOTFOUND"
    assert "direct=True" in str(e.value)
    # the specular lobe needs no conv; direct=True computes the missing term
    ctd.brdf(part, m, wi, wo, WL, lobes="specular")
    a = ctd.brdf(part, m, wi, wo, WL, lobes="diffraction", direct=True)
    b = ctd.brdf(None, m, wi, wo, WL, lobes="diffraction")
    np.testing.assert_allclose(a, b, rtol=1e-3)   # only g1 and renorm from tables


def test_texture_and_per_point_wavelengths(tables):
    """Material fields as arrays (a texture) and per-point wavelengths give,
    point by point, what a scalar Material at that point's values gives."""
    rng = np.random.default_rng(7)
    n = 60
    wi, wo = dirs(rng, n), dirs(rng, n)
    beta = rng.uniform(0.1, 0.25, n)
    p = rng.uniform(1.2, 1.8, n)
    sig = rng.uniform(0.0, 0.04, n)
    alb = rng.uniform(0.0, 1.0, (n, 1))
    wl = rng.uniform(0.4, 0.7, (n, 3))
    tex = ctd.Material(beta, p, sig, 2.0, 2.5, eta=1.6, k=0.0, albedo=alb)
    got = ctd.brdf(tables, tex, wi, wo, wl)
    assert got.shape == (n, 3)
    for i in range(n):
        m = ctd.Material(beta[i], p[i], sig[i], 2.0, 2.5, eta=1.6, k=0.0, albedo=alb[i, 0])
        ref = ctd.brdf(tables, m, wi[i], wo[i], wl[i])
        np.testing.assert_allclose(got[i], ref, rtol=1e-12, atol=1e-300)
    # a texture broadcast against directions: one roughness per row
    g2 = ctd.brdf(tables, ctd.Material(beta[:4, None], 1.5, 0.02, 2.0, 2.5), wi[None, :5],
                  wo[None, :5], WL)
    assert g2.shape == (4, 5, 3)


def test_float32_components_and_status(tables):
    """float32 directions are read in place and give the float64 result of
    the same (rounded) values; bad points read 0 with their status, the rest
    keep their values."""
    rng = np.random.default_rng(3)
    m = ctd.Material(0.15, 1.5, 0.02, 2.0, 2.5, eta=1.98, k=3.74)
    wi = dirs(rng, 40).astype(np.float32)
    wo = dirs(rng, 40).astype(np.float32)
    plan = ctd.BrdfPlan(tables, m, WL)
    np.testing.assert_allclose(plan(wi, wo), plan(wi.astype(np.float64), wo.astype(np.float64)),
                               rtol=1e-13, atol=1e-300)
    good = plan(wi, wo)
    wi[3] = np.nan
    wo[5] = 0.0
    wo[7, 2] = -wo[7, 2]                       # below the horizon: 0, status 0
    out, st = plan(wi, wo, return_status=True)
    assert st[3] != 0 and st[5] != 0 and st[7] == 0
    assert (out[[3, 5, 7]] == 0).all()
    keep = np.setdiff1d(np.arange(40), [3, 5, 7])
    np.testing.assert_array_equal(out[keep], good[keep])
    with pytest.raises(ValueError):
        plan(wi, wo)
    tex = ctd.Material(np.array([0.15, -1.0, 0.2]), 1.5, 0.02, 2.0, 2.5)
    out, st = ctd.brdf(tables, tex, wi[:3].astype(np.float64) * 0 + [0, 0, 1], wo[:3], WL,
                       return_status=True)
    assert st[1] != 0 and (out[1] == 0).all() and st[0] == 0


def test_thread_policy():
    """ctd.set_threads sets the default once for the process."""
    from ctd import _util
    try:
        ctd.set_threads(1)
        assert _util.default_threads() == 1
        with pytest.raises(ValueError):
            ctd.set_threads(0)
    finally:
        ctd.set_threads(None)
    assert _util.default_threads() >= 1
