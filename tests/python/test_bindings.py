"""Python bindings: tables, files, errors, dtypes, direct evaluators.
References are computed here independently (scipy / closed forms)."""
import math
import os

import mpmath
import numpy as np
import pytest
from scipy import integrate, special

import ctd


@pytest.fixture(scope="module")
def renorm():
    return ctd.generate("renorm", range="compact",
                        overrides={"sin_theta": {"n": 12}, "b": (0.5, 20.0, 10), "c": {"n": 5}},
                        threads=2)


@pytest.fixture(scope="module")
def g1tab():
    return ctd.generate("g1", range="compact", overrides={"p": (0.5, 2.0, 7)}, threads=2)


def T_ref(s, B, c):
    """PHYSICS.md 3, the exact 1-D form, by scipy quad."""
    def f(phi):
        R = s * math.cos(phi) + math.sqrt(1 - s * s * math.sin(phi) ** 2)
        return 1 - (1 + B * B * R * R) ** (-(c - 1) / 2)
    return integrate.quad(f, 0, math.pi, epsabs=1e-14, epsrel=1e-13)[0] / math.pi


def test_table_description(renorm):
    assert renorm.id == "renorm"
    assert renorm.channels == ("sigma_rel2",)
    assert list(renorm.axes) == ["sin_theta", "b", "c"]
    ax = renorm.axes
    assert ax["b"][0] == pytest.approx(0.5) and ax["b"][-1] == pytest.approx(20.0)
    assert len(ax["sin_theta"]) == 12 and len(ax["c"]) == 5
    ax["b"][0] = -1.0                       # a copy: the table is unchanged
    assert renorm.axes["b"][0] == pytest.approx(0.5)
    meta = renorm.meta
    assert "error.max_abs.sigma_rel2" in meta and meta["method"] == "exact"
    assert renorm.values.shape == (12, 10, 5, 1)


def test_eval_against_reference(renorm):
    rng = np.random.default_rng(7)
    s = rng.uniform(0.0, 0.95, 40)
    B = np.exp(rng.uniform(np.log(0.5), np.log(20.0), 40))
    c = rng.uniform(renorm.axes["c"][0], renorm.axes["c"][-1], 40)
    got = renorm.eval(sin_theta=s, b=B, c=c)
    assert got.shape == (40, 1)
    err = 2 * float(renorm.meta["error.max_abs.sigma_rel2"]) + 1e-12
    want = np.array([T_ref(*x) for x in zip(s, B, c)])
    assert np.all(np.abs(got[:, 0] - want) <= err)
    # and at the nodes the table holds the exact values
    n = renorm.axes
    v = renorm.eval(sin_theta=n["sin_theta"][3], b=n["b"][4], c=n["c"][2])
    assert v[0] == pytest.approx(T_ref(n["sin_theta"][3], n["b"][4], n["c"][2]), rel=1e-9)


def test_eval_broadcast_and_clamp(renorm):
    s = np.linspace(0, 0.9, 4)[:, None, None]
    b = np.array([1.0, 2.0, 3.0])[None, :, None]
    out, cl = renorm.eval(sin_theta=s, b=b, c=2.0, return_clamped=True)
    assert out.shape == (4, 3, 1, 1) and cl.shape == (4, 3, 1)
    assert np.all(cl == 0)
    _, cl = renorm.eval(sin_theta=0.3, b=[100.0, 2.0], c=2.0, return_clamped=True)
    assert cl.tolist() == [2, 0]            # bit 1: axis b clamped
    # threads do not change the values
    x = np.random.default_rng(1).uniform(0, 0.9, 300000)
    a1 = renorm.eval(sin_theta=x, b=3.0, c=2.0, threads=1)
    a2 = renorm.eval(sin_theta=x, b=3.0, c=2.0, threads=3)
    assert np.array_equal(a1, a2)


def test_eval_rejects_bad_input(renorm):
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=0.1, b=1.0)                    # missing axis
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=0.1, b=1.0, c=2.0, q=1.0)       # unknown axis
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=np.array([0.1 + 1j]), b=1.0, c=2.0)
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=np.array(["0.1"]), b=1.0, c=2.0)
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=np.array([0.1], dtype=object), b=1.0, c=2.0)
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=[0.1, np.nan], b=1.0, c=2.0)
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=0.1, b=np.inf, c=2.0)
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=np.zeros(3), b=np.ones(2), c=2.0)   # shapes do not broadcast
    # integer and float32 inputs are converted explicitly
    a = renorm.eval(sin_theta=np.float32(0.25), b=np.int64(2), c=2)
    b = renorm.eval(sin_theta=0.25, b=2.0, c=2.0)
    assert np.array_equal(a, b)


def test_save_load_roundtrip(renorm, g1tab, tmp_path):
    p = tmp_path / "two.ctd"
    ctd.save({"renorm": renorm, "g1": g1tab}, p)
    d = ctd.load(p)
    assert sorted(d) == ["g1", "renorm"]
    for t in (renorm, g1tab):
        u = d[t.id]
        assert np.array_equal(u.values, t.values)
        assert u.meta == t.meta and u.channels == t.channels
        for k in t.axes:
            assert np.array_equal(u.axes[k], t.axes[k])
    assert ctd.loads(p.read_bytes())["g1"].meta == g1tab.meta
    x = dict(p=1.3, t=np.linspace(0.1, 8, 17))
    assert np.array_equal(d["g1"].eval(**x), g1tab.eval(**x))
    del d                                     # tables outlive their mapping
    u = ctd.load(p)["renorm"]
    assert u.eval(sin_theta=0.2, b=3.0, c=2.0).shape == (1,)


def test_file_errors(renorm, tmp_path):
    with pytest.raises(ctd.CtdError) as e:
        ctd.load(tmp_path / "missing.ctd")
    assert e.value.name == "CTD_E_IO"
    p = tmp_path / "r.ctd"
    ctd.save(renorm, p)
    data = bytearray(p.read_bytes())
    data[len(data) // 2] ^= 0x40
    with pytest.raises(ctd.CtdError) as e:
        ctd.loads(bytes(data))
    assert e.value.status < 0 and e.value.detail
    with pytest.raises(ctd.CtdError) as e:
        ctd.loads(b"not a ctd file at all, just text" * 4)
    assert e.value.name in ("CTD_E_MAGIC", "CTD_E_TRUNCATED")
    assert "magic" in str(e.value) or "truncated" in str(e.value)


def test_generate_errors():
    with pytest.raises(ctd.CtdError) as e:
        ctd.generate("nope")
    assert e.value.name == "CTD_E_NOTFOUND"
    with pytest.raises(ValueError):
        ctd.generate("g1", overrides={"p": {"n": 0}})
    with pytest.raises(TypeError):
        ctd.generate("g1", overrides={"p": {"bogus": 1}})


def test_generate_interp_override():
    kw = dict(range="compact")
    ovs = {"sin_theta": {"n": 10}, "b": {"n": 8}, "c": {"n": 5}}
    lin = ctd.generate("renorm", overrides={k: dict(v, interp="linear") for k, v in ovs.items()},
                       **kw)
    cub = ctd.generate("renorm", overrides={k: dict(v, interp="cubic") for k, v in ovs.items()},
                       **kw)
    assert [a["interp"] for a in lin.axis_info] == ["linear"] * 3
    assert [a["interp"] for a in cub.axis_info] == ["cubic"] * 3
    # same nodes and node values; the cubic rule measures a smaller error between them
    assert np.array_equal(lin.values, cub.values)
    e_lin = float(lin.meta["error.max_abs.sigma_rel2"])
    e_cub = float(cub.meta["error.max_abs.sigma_rel2"])
    assert e_cub < 0.5 * e_lin
    with pytest.raises(ValueError):
        ctd.generate("renorm", overrides={"b": {"interp": "quintic"}}, **kw)


def test_generate_progress_and_threads():
    seen = []
    kw = dict(range="compact", overrides={"sin_theta": {"n": 8}, "b": {"n": 6}, "c": {"n": 4}})
    a = ctd.generate("renorm", threads=1, progress=lambda s, f: seen.append(f), **kw)
    b = ctd.generate("renorm", threads=2, **kw)
    assert np.array_equal(a.values, b.values)
    assert seen == [] or seen[-1] == pytest.approx(1.0)


def test_gen_opts_struct_is_the_libraries():
    """ctd_gen_opts_init writes sizeof(ctd_gen_opts) bytes: the ctypes struct must be at
    least that large (a shorter one is overwritten past its end)."""
    from ctd import _lib as L
    import ctypes
    buf = (ctypes.c_ubyte * 4096)()
    L.ctd_gen_opts_init(ctypes.cast(buf, ctypes.POINTER(L.GenOpts)))
    c_size = ctypes.c_size_t.from_buffer(buf).value
    assert c_size == ctypes.sizeof(L.GenOpts)


def test_generate_cert_points():
    kw = dict(range="compact", overrides={"sin_theta": {"n": 8}, "b": {"n": 6}, "c": {"n": 4}})
    a = ctd.generate("renorm", cert_points=16, **kw)
    b = ctd.generate("renorm", **kw)
    assert a.meta["error.points"] == "16"
    assert int(b.meta["error.points"]) > 16
    assert np.array_equal(a.values, b.values)   # the certificate only
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="cert_points"):
            ctd.generate("renorm", cert_points=bad, **kw)
    with pytest.raises(ctd.CtdError, match="cert_points"):
        ctd.generate("renorm", cert_points=15, **kw)


def test_direct_evaluators():
    # Lambda at p = 1 has a closed form; PHYSICS.md 5 reference values at other p
    t = np.array([0.3, 1.0, 2.0, 7.0])
    mpmath.mp.dps = 40                          # the closed form cancels at small t
    lam1 = np.array([float(-mpmath.erfc(1 / mpmath.mpf(x)) / 2 +
                           mpmath.exp(-1 / mpmath.mpf(x) ** 2) * x / (2 * mpmath.sqrt(mpmath.pi)))
                     for x in t])
    assert np.allclose(ctd.g1_lambda(t, 1.0), lam1, rtol=1e-11, atol=0)
    assert np.allclose(ctd.g1(t, 1.0), 1 / (1 + lam1), rtol=1e-11)
    assert ctd.g1_lambda(2.0, 0.5) == pytest.approx(0.8496290667, rel=1e-9)
    assert ctd.g1_lambda(10.0, 2.0) == pytest.approx(1.733209446, rel=1e-9)
    p = np.array([0.3, 1.0, 2.5])
    assert np.allclose(ctd.epd_norm(p), p / (np.pi * special.gamma(1 / p)), rtol=1e-13)
    s = ctd.sigma_rel2(np.array([0.0, 0.5]), 1.0, 2.0)
    assert s.shape == (2,)
    assert s[0] == pytest.approx(1 - 2 ** -0.5, rel=1e-12)
    assert s[1] == pytest.approx(0.260553122232, rel=1e-10)
    # the fitted lobe matches the exact convolution near its peak
    sc, up, res = ctd.conv_fit(1.5, 0.2, 2.5, 2.0)
    c0 = ctd.conv_direct(0.0, 1.5, 0.2, 2.5, 2.0)
    assert abs(sc - c0) <= res * c0 + 1e-12
    with pytest.raises(ctd.CtdError):
        ctd.sigma_rel2(0.5, 1.0, 0.5)            # c <= 1
    with pytest.raises(ValueError):
        ctd.g1(np.nan, 1.0)
    eta, k = 1.98, 3.74
    f0 = ((eta - 1) ** 2 + k * k) / ((eta + 1) ** 2 + k * k)
    assert ctd.fresnel(1.0, eta, k) == pytest.approx(f0, rel=1e-13)


def test_library_path_env():
    assert os.path.exists(ctd.lib_path)
    assert ctd.library_version.count(".") == 2
