"""Table "lobe" of the shipped files: its mesh coordinate against the closed
form of docs/lobe.md written out here, its certificate against the promises
(the form within 2% of the exact convolution, its energy within 1%), and the
table against the direct quadrature ctd.conv_direct (independent of the
zonal series the generator used) at random in-range points."""
import os

import numpy as np
import pytest

import ctd

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FILES = {r: os.environ.get("CTD_TEST_" + r.upper(), os.path.join(ROOT, "tables", "ctd-%s.ctd" % r))
         for r in ("default", "compact")}


def q_closed_form(p, beta, c, u, t):
    wd = beta * np.log(2.0) ** (1.0 / (2.0 * p))
    s = 0.5 / max(u, 1e-9)
    ws = s * np.sqrt(2.0 ** (2.0 / (c + 1.0)) - 1.0)
    w = np.hypot(wd, ws)
    w = w * (np.pi / 2) / np.hypot(w, np.pi / 2)
    te = np.arctan(beta)
    we = np.hypot(te / (2.0 * p), s)

    def F(x):
        return (np.log1p(x / w) + 0.4 * (np.log1p((np.pi / 2) / 0.01) - np.log1p((np.pi / 2 - x) / 0.01))
                + 0.6 * (np.sign(x - te) * np.log1p(np.abs(x - te) / we) + np.log1p(te / we)))
    return F(t) / F(np.pi / 2)


def test_lobe_q_closed_form():
    rng = np.random.default_rng(7)
    for _ in range(50):
        p, beta, c, u = rng.uniform(0.2, 5), np.exp(rng.uniform(np.log(0.002), np.log(0.5))), \
            rng.uniform(1.01, 7), rng.uniform(0, 100)
        t = rng.uniform(0, np.pi / 2, 20)
        q = ctd.lobe_q(p, beta, c, u, t)
        assert np.allclose(q, q_closed_form(p, beta, c, u, t), rtol=0, atol=1e-12)
    with pytest.raises(ctd.CtdError):
        ctd.lobe_q(1.0, 0.1, 2.0, 1.0, 2.0)


# What docs/lobe.md promises of each shipped file's certificate: the form
# within 2% of C at 99% of the points, the table's median error and its
# energy's maximum.
PROMISE = {"default": dict(form_p99=0.02, median=2e-3, energy=0.01),
           "compact": dict(form_p99=0.02, median=1e-2, energy=0.03)}


@pytest.fixture(scope="module", params=["default", "compact"])
def lobe(request):
    t = ctd.load(FILES[request.param])
    assert "lobe" in t, "the shipped %s file has no lobe table" % request.param
    return request.param, t["lobe"]


def test_certificate_promises(lobe):
    name, lobe = lobe
    meta, pr = lobe.meta, PROMISE[name]
    assert list(lobe.axis_names) == ["p", "beta", "c", "u", "q"]
    assert int(meta["error.points"]) >= 2000
    assert float(meta["error.form_rel.p99"]) <= pr["form_p99"]     # the representation
    assert float(meta["error.lobe_rel.median"]) <= pr["median"]    # the table
    assert float(meta["error.energy_rel.max"]) <= pr["energy"]     # its integral


def _region(text):
    """'points N, median a, p99 b, max c, energy max d' -> dict"""
    parts = dict(item.rsplit(" ", 1) for item in text.split(", "))
    return {k: (int(v) if k == "points" else float(v)) for k, v in parts.items()}


def test_certificate_by_region(lobe):
    """The regions partition the certificate's points, twice (by u, by wd/ws); each
    region's max is at most the whole certificate's; the default file is within
    2% where the diffraction lobe is the wider one and for u < 1 (docs/lobe.md)."""
    name, lobe = lobe
    meta = lobe.meta
    n = int(meta["error.points"])
    for names in (("u=0-1", "u=1-10", "u=10-inf"),
                  ("wd/ws=0-0.3", "wd/ws=0.3-3", "wd/ws=3-inf")):
        regs = [_region(meta["error.lobe_rel.region." + r]) for r in names]
        assert sum(r["points"] for r in regs) == n
        assert max(r["max"] for r in regs) == float(meta["error.lobe_rel.max"])
        for r in regs:
            assert r["median"] <= r["p99"] <= r["max"]
            assert r["energy max"] <= float(meta["error.energy_rel.max"])
    if name == "default":
        assert _region(meta["error.lobe_rel.region.wd/ws=0-0.3"])["max"] <= 0.02
        assert _region(meta["error.lobe_rel.region.u=0-1"])["max"] <= 0.02


def test_against_direct_quadrature(lobe):
    """At random in-range points and theta_h where C >= 1e-3 C(0), the table's
    lobe is within its certificate's maximum (plus 1e-6 for the quadratures)
    of the direct convolution."""
    lobe = lobe[1]
    cmax = float(lobe.meta["error.lobe_rel.max"])
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(8):
        p = 1.0 / rng.uniform(1 / 5.0, 1 / 0.2)
        beta = np.exp(rng.uniform(np.log(0.002), np.log(0.5)))
        c = 0.9 + np.exp(rng.uniform(np.log(0.11), np.log(6.1)))
        u = np.exp(rng.uniform(np.log(0.5), np.log(100.5))) - 0.5
        th = np.concatenate([[0.0], np.sort(rng.uniform(0, np.pi / 2, 5) ** 2 / (np.pi / 2))])
        ex = ctd.conv_direct(th, p, beta, c, u) * ctd.epd_norm(p) / beta ** 2
        q = ctd.lobe_q(p, beta, c, u, th)
        got = np.exp(lobe.eval(p=p, beta=beta, c=c, u=u, q=q)[:, 0])
        keep = ex >= 1e-3 * ex[0]
        worst = max(worst, float(np.max(np.abs(got[keep] / ex[keep] - 1.0))))
    assert worst <= cmax + 1e-6, (worst, cmax)


def test_lobe_lookup_is_the_tables_rule(lobe):
    """ctd.lobe (ctd_lobe_lookup: the cubic rule written out) against the table's
    general lookup at the same mesh coordinate (Table.eval of ln_lobe at
    ctd.lobe_q), inside the ranges and clamped, with the clamp bits."""
    lobe = lobe[1]
    rng = np.random.default_rng(11)
    ax = {a["name"]: a for a in lobe.axis_info}
    n = 300
    x = {}
    for k in ("p", "beta", "c", "u"):
        lo, hi = ax[k]["clamp"]
        x[k] = lo + (hi - lo) * rng.uniform(-0.1, 1.1, n)
    x["u"] = np.maximum(x["u"], 0.0)
    th = rng.uniform(0, np.pi / 2, n)
    v, cl = ctd.lobe(lobe, x["p"], x["beta"], x["c"], x["u"], th, return_clamped=True)
    inside = {k: np.clip(x[k], *ax[k]["clamp"]) for k in x}
    q = ctd.lobe_q(inside["p"], inside["beta"], inside["c"], inside["u"], th)
    ref = np.exp(lobe.eval(q=q, **inside)[:, 0])
    assert np.allclose(v, ref, rtol=1e-12, atol=0)
    for d, k in enumerate(("p", "beta", "c", "u")):
        out = (x[k] < ax[k]["clamp"][0]) | (x[k] > ax[k]["clamp"][1])
        assert np.array_equal((cl >> d) & 1 == 1, out)
    with pytest.raises(TypeError):
        ctd.lobe(ctd.load(FILES["compact"])["conv"], 1.0, 0.1, 2.0, 1.0, 0.1)
