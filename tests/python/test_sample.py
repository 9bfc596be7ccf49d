"""ctd.BrdfPlan.sample / .pdf / .albedo over numpy arrays, with the committed
tables/ctd-default.ctd: a chi-square fit of the draws against the pdf
(scipy's chi-square law, bins over the hemisphere, the pdf integrated on a
fine grid), the weight against plan(wi, wo) cos / pdf, the albedo against a
brute-force quadrature in numpy, broadcasting, threads and bad input."""
import pathlib

import numpy as np
import pytest
from scipy import stats

import ctd

WL = np.array([0.645, 0.526, 0.444])
DEFAULT = pathlib.Path(__file__).resolve().parents[2] / "tables" / "ctd-default.ctd"

NICKEL = dict(beta=0.15, p=1.5, sigma_s=0.03, b=1.5, c=2.5, eta=1.98, k=3.74)
PLASTIC = dict(beta=0.1, p=2.0, eta=1.5, k=0.0, albedo=0.5)
ROUGH = dict(beta=0.4, p=0.7, sigma_s=0.05, b=0.8, c=2.0, eta=1.5, k=0.0, albedo=0.3)


@pytest.fixture(scope="module")
def tables():
    if not DEFAULT.exists():
        pytest.skip("tables/ctd-default.ctd is not there (make tables)")
    return ctd.load(str(DEFAULT))


def plan_of(tables, kw, lobes="all"):
    return ctd.BrdfPlan(tables, ctd.Material(**kw), WL, lobes)


def wi_at(deg, phi=0.4):
    t = np.radians(deg)
    return np.array([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)])


def hemisphere(x, ph):
    """Directions at x = sqrt(1 - cos theta), azimuth ph."""
    mu = 1 - x * x
    s = np.sqrt(np.maximum(0.0, 1 - mu * mu))
    return np.stack([s * np.cos(ph), s * np.sin(ph), mu], axis=-1)


@pytest.mark.parametrize("kw,deg", [(NICKEL, 0.0), (NICKEL, 75.0), (NICKEL, 88.0),
                                    (PLASTIC, 60.0), (ROUGH, 30.0), (ROUGH, 85.0)])
def test_chi2(tables, kw, deg):
    plan = plan_of(tables, kw)
    wi = wi_at(deg)
    nx, nphi, sub = 24, 48, 12
    # expected probabilities: midpoint grid of sub x sub points per bin in
    # (x, phi), d omega = 2 x dx dphi
    xs = (np.arange(nx * sub) + 0.5) / (nx * sub)
    ps = (np.arange(nphi * sub) + 0.5) / (nphi * sub) * 2 * np.pi
    X, P = np.meshgrid(xs, ps, indexing="ij")
    dens = plan.pdf(wi, hemisphere(X, P)) * 2 * X / (nx * sub) * (2 * np.pi / (nphi * sub))
    prob = dens.reshape(nx, sub, nphi, sub).sum(axis=(1, 3)).ravel()
    assert prob.sum() <= 1 + 1e-3
    n = 200_000
    rng = np.random.default_rng(12345)
    wo, w, pdf = plan.sample(wi, rng.random((n, 3)))
    ok = pdf > 0
    x = np.sqrt(np.clip(1 - wo[ok, 2], 0, 1))
    ph = np.mod(np.arctan2(wo[ok, 1], wo[ok, 0]), 2 * np.pi)
    i = np.minimum((x * nx).astype(int), nx - 1)
    j = np.minimum((ph / (2 * np.pi) * nphi).astype(int), nphi - 1)
    cnt = np.bincount(i * nphi + j, minlength=nx * nphi).astype(float)
    exp = prob * n
    big = exp >= 5
    # the bins expecting fewer than 5 draws pooled with the draws that left
    # the hemisphere (expected: the mass the pdf misses)
    pool_obs = cnt[~big].sum() + (~ok).sum()
    pool_exp = exp[~big].sum() + max(0.0, 1 - prob.sum()) * n
    obs, want = cnt[big], exp[big]
    if pool_exp >= 5:
        obs, want = np.append(obs, pool_obs), np.append(want, pool_exp)
    else:
        assert pool_obs <= 20
    want *= obs.sum() / want.sum()
    chi2 = ((obs - want) ** 2 / want).sum()
    pval = stats.chi2.sf(chi2, obs.size - 1)
    assert pval > 1e-4, (chi2, obs.size - 1, pval)


def test_weight_is_rho_cos_over_pdf(tables):
    plan = plan_of(tables, NICKEL)
    rng = np.random.default_rng(7)
    ct = rng.uniform(0.01, 1, 5000)
    wi = np.stack([np.sqrt(1 - ct * ct), np.zeros_like(ct), ct], axis=-1)
    wo, w, pdf = plan.sample(wi, rng.random((5000, 3)))
    ok = pdf > 0
    assert ok.mean() > 0.9
    np.testing.assert_allclose(plan.pdf(wi[ok], wo[ok]), pdf[ok], rtol=1e-10)
    rho = plan(wi[ok], wo[ok])
    np.testing.assert_allclose(w[ok], rho * wo[ok, 2:3] / pdf[ok, None], rtol=1e-12)
    assert (w[~ok] == 0).all() and (wo[~ok] == 0).all()


def test_pdf_positive_where_rho(tables):
    plan = plan_of(tables, ROUGH)
    rng = np.random.default_rng(3)
    a = hemisphere(np.sqrt(rng.random(20000)), 2 * np.pi * rng.random(20000))
    b = hemisphere(np.sqrt(rng.random(20000)), 2 * np.pi * rng.random(20000))
    keep = (a[:, 2] > 0) & (b[:, 2] > 0)
    rho, pdf = plan(a[keep], b[keep]), plan.pdf(a[keep], b[keep])
    assert (pdf[(rho > 0).any(axis=1)] > 0).all()


def brute_albedo(plan, ci, n=300):
    """rho cos over the hemisphere of wo by a midpoint grid on the projected
    disc (|wo_xy| = sin theta, theta uniform), wi in the xz plane."""
    wi = np.array([np.sqrt(1 - ci * ci), 0.0, ci])
    th = (np.arange(n) + 0.5) / n * np.pi / 2
    ph = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    T, P = np.meshgrid(th, ph, indexing="ij")
    wo = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)
    wt = np.sin(T) * np.cos(T) * (np.pi / 2 / n) * (np.pi / n)
    return (plan(wi, wo) * wt[..., None]).sum(axis=(0, 1))


@pytest.mark.parametrize("kw", [ROUGH, PLASTIC])
def test_albedo_against_brute_force(tables, kw):
    plan = plan_of(tables, kw)
    for ci in (1.0, 0.8, 0.5, 0.2, 0.05):
        # grazing lobes need the finer grid to converge to 1e-3
        ref = brute_albedo(plan, ci, 600 if ci < 0.3 else 300)
        np.testing.assert_allclose(plan.albedo(ci), ref, atol=4e-3)


def test_albedo_shapes_and_lobes(tables):
    plan = plan_of(tables, NICKEL)
    c = np.linspace(0, 1, 12).reshape(3, 4)
    a = plan.albedo(c)
    assert a.shape == (3, 4, 3)
    parts = sum(plan.albedo(c, lobes=x) for x in ("specular", "diffraction", "diffuse"))
    np.testing.assert_allclose(a, parts, rtol=1e-12, atol=1e-15)
    assert (plan.albedo(c, lobes="diffuse") == 0).all()  # a conductor has none
    assert (plan.albedo(-0.5) == 0).all()
    # the diffraction share falls with incidence (red), the numbers
    share = plan.albedo([1.0, np.cos(np.radians(85))], "diffraction")[:, 0] / \
        plan.albedo([1.0, np.cos(np.radians(85))])[:, 0]
    assert share[0] > 3 * share[1]


def test_broadcast_and_threads(tables):
    plan = plan_of(tables, NICKEL)
    rng = np.random.default_rng(5)
    u = rng.random((70_000, 3))
    wi = wi_at(45.0)
    wo1, w1, p1 = plan.sample(wi, u, threads=1)
    wo2, w2, p2 = plan.sample(np.broadcast_to(wi, u.shape), u, threads=2)
    assert np.array_equal(wo1, wo2) and np.array_equal(w1, w2) and np.array_equal(p1, p2)
    wo, w, p, lobe = plan.sample(wi, u[:10].reshape(2, 5, 3), return_lobe=True)
    assert wo.shape == (2, 5, 3) and w.shape == (2, 5, 3) and p.shape == (2, 5)
    assert set(np.unique(lobe)) <= {1, 2, 4}
    assert plan.pdf(wi, wo1[p1 > 0][:7]).shape == (7,)


def test_bad_input(tables):
    plan = plan_of(tables, NICKEL)
    good = wi_at(30.0)
    with pytest.raises(ValueError):
        plan.sample([np.nan, 0, 1], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError):
        plan.sample([0, 0, 0], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError):
        plan.sample(good, [1.0, 0.2, 0.3])
    with pytest.raises(ValueError):
        plan.sample(good, [0.1, -0.2, 0.3])
    with pytest.raises(ValueError):
        plan.pdf(good, [0, 0, 0])
    with pytest.raises(ValueError):
        plan.pdf(good, [np.inf, 0, 1])
    with pytest.raises(ValueError):
        plan.albedo(1.5)
    with pytest.raises(ValueError):
        plan.albedo(0.5, lobes="nope")
    # below the horizon: zeros, no exception, no NaN
    wo, w, p = plan.sample([0.3, 0.0, -0.5], [0.1, 0.2, 0.3])
    assert (wo == 0).all() and (w == 0).all() and p == 0
    assert plan.pdf(good, [0.3, 0.0, -0.5]) == 0
    assert plan.pdf([0.3, 0.0, -0.5], good) == 0
