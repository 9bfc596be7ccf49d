"""Python bindings, the fast paths: Table.eval through ctd_table_eval_columns
(inputs read in place when they are float64 C-contiguous arrays of the
broadcast shape, otherwise converted), preallocated outputs, the row-packed
fallback (ctd_table_eval_batch) as an independent second path, the struct
layouts shared with C (ctd_axis, ctd_axis_override: a mismatch would make C
write past a ctypes struct), and ctd.brdf over many points against the
per-point C evaluator."""
import ctypes
import pathlib

import numpy as np
import pytest

import ctd
from ctd import _lib as L


@pytest.fixture(scope="module")
def renorm():
    return ctd.generate("renorm", range="compact",
                        overrides={"sin_theta": {"n": 12}, "b": (0.5, 20.0, 10), "c": {"n": 5}})


@pytest.fixture(scope="module")
def tables():
    return {
        "g1": ctd.generate("g1", range="compact", overrides={"p": (1.3, 1.7, 4)}),
        "renorm": ctd.generate("renorm", range="compact",
                               overrides={"b": (1.5, 7.0, 8), "c": (2.4, 2.6, 2)}),
        "conv": ctd.generate("conv", range="compact",
                             overrides={"p": (1.5, 1.5, 1), "beta": (0.12, 0.2, 2),
                                        "c": (2.5, 2.5, 1), "u": (0.0, 7.0, 6)}),
    }


def rows_eval(t, coords):
    """Independent path: the coordinates packed into rows for
    ctd_table_eval_batch."""
    names = t.axis_names
    arrs = np.broadcast_arrays(*[np.asarray(coords[n], dtype=np.float64) for n in names])
    shape = arrs[0].shape
    pts = np.ascontiguousarray(np.stack([a.reshape(-1) for a in arrs], axis=1))
    out = np.empty((pts.shape[0], len(t.channels)))
    cl = np.empty(pts.shape[0], dtype=np.uint32)
    rc = L.ctd_table_eval_batch(t._ptr, pts.shape[0], pts.ctypes.data, out.ctypes.data,
                                cl.ctypes.data)
    assert rc == 0
    return out.reshape(shape + (out.shape[1],)), cl.reshape(shape)


def test_columns_path_is_used():
    assert L.ctd_table_eval_columns is not None


def test_eval_matches_row_batch(renorm):
    rng = np.random.default_rng(3)
    n = 5000
    pts = {"sin_theta": rng.uniform(-0.1, 1.0, n),        # some below the range: clamped
           "b": np.exp(rng.uniform(np.log(0.3), np.log(30.0), n)),
           "c": rng.uniform(1.0, 3.5, n)}
    got, gcl = renorm.eval(return_clamped=True, **pts)
    want, wcl = rows_eval(renorm, pts)
    assert np.array_equal(got, want)          # same lookup, bit for bit
    assert np.array_equal(gcl, wcl)
    assert gcl.any() and not gcl.all()


def test_eval_inputs_not_copied_and_not_modified(renorm):
    rng = np.random.default_rng(4)
    s = rng.uniform(0, 0.9, 1000)
    b = rng.uniform(1, 10, 1000)
    c = rng.uniform(1.5, 3.0, 1000)
    keep = [s.copy(), b.copy(), c.copy()]
    out = renorm.eval(sin_theta=s, b=b, c=c)
    for a, k in zip((s, b, c), keep):
        assert np.array_equal(a, k)
    # a later change of the inputs does not reach the returned array
    before = out.copy()
    s[:] = 0.5
    assert np.array_equal(out, before)


@pytest.mark.parametrize("layout", ["strided", "fortran", "int", "float32", "scalar", "list",
                                    "broadcast"])
def test_eval_converts_other_layouts(renorm, layout):
    rng = np.random.default_rng(5)
    base = {"sin_theta": rng.uniform(0, 0.9, (20, 30)),
            "b": rng.uniform(1, 10, (20, 30)),
            "c": rng.uniform(1.5, 3.0, (20, 30))}
    args = dict(base)
    if layout == "strided":
        big = np.zeros((20, 60))
        big[:, ::2] = base["b"]
        args["b"] = big[:, ::2]
    elif layout == "fortran":
        args["c"] = np.asfortranarray(base["c"])
    elif layout == "int":
        base["c"] = np.full((20, 30), 2.0)
        args["c"] = np.full((20, 30), 2, dtype=np.int64)
    elif layout == "float32":
        base["b"] = base["b"].astype(np.float32).astype(np.float64)
        args["b"] = base["b"].astype(np.float32)
    elif layout == "scalar":
        base["c"] = np.full((20, 30), 2.25)
        args["c"] = 2.25
    elif layout == "list":
        base["c"] = np.full((20, 30), 2.5)
        args["c"] = [2.5] * 30
    elif layout == "broadcast":
        base["sin_theta"] = np.broadcast_to(base["sin_theta"][:, :1], (20, 30)).copy()
        args["sin_theta"] = base["sin_theta"][:, :1]
    got = renorm.eval(**args)
    want, _ = rows_eval(renorm, base)
    assert got.shape == (20, 30, 1)
    assert np.array_equal(got, want)


def test_eval_out_parameter(renorm):
    rng = np.random.default_rng(6)
    s, b, c = rng.uniform(0, 0.9, 100), rng.uniform(1, 10, 100), rng.uniform(1.5, 3, 100)
    out = np.full((100, 1), np.nan)
    r = renorm.eval(sin_theta=s, b=b, c=c, out=out)
    assert r is out
    assert np.array_equal(out, renorm.eval(sin_theta=s, b=b, c=c))
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=b, c=c, out=np.empty((100,)))
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=b, c=c, out=np.empty((100, 1), dtype=np.float32))
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=b, c=c, out=np.empty((100, 2))[:, :1])
    ro = np.empty((100, 1))
    ro.setflags(write=False)
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=b, c=c, out=ro)
    with pytest.raises(TypeError):
        renorm.eval(sin_theta=s, b=b, c=c, out=[0.0] * 100)


def test_eval_threads_do_not_change_values(renorm):
    rng = np.random.default_rng(8)
    n = 300_000                                  # above the chunking threshold
    pts = {"sin_theta": rng.uniform(0, 1, n), "b": rng.uniform(0.5, 20, n),
           "c": rng.uniform(1.1, 3.0, n)}
    a = renorm.eval(threads=1, **pts)
    b = renorm.eval(threads=3, **pts)
    assert np.array_equal(a, b)


def test_eval_rejects_non_finite_and_empty(renorm):
    s = np.linspace(0, 0.9, 5000)
    s[4321] = np.nan
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=2.0, c=2.0)
    s[4321] = np.inf
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=2.0, c=2.0)
    s[4321] = -np.inf
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=s, b=2.0, c=2.0)
    e = renorm.eval(sin_theta=np.empty(0), b=2.0, c=2.0)
    assert e.shape == (0, 1)
    # The check sums large arrays in one pass and tests exactly only when the
    # sum is not finite: finite values whose sum overflows pass, and an
    # infinity among them, or +inf with -inf (a NaN sum), still fails.
    b = np.full(6000, 1e308)
    assert np.isfinite(renorm.eval(sin_theta=0.3, b=b, c=2.0)).all()
    b[17] = np.inf
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=0.3, b=b, c=2.0)
    b[17], b[18] = np.inf, -np.inf
    with pytest.raises(ValueError):
        renorm.eval(sin_theta=0.3, b=b, c=2.0)
    # Each thread checks its own slice: a NaN in the last of three, named.
    c = np.full(3 * 65536, 2.0)
    c[-5] = np.nan
    with pytest.raises(ValueError, match="^c: contains NaN"):
        renorm.eval(sin_theta=0.3, b=2.0, c=c, threads=3)
    c[-5] = 2.0
    assert np.isfinite(renorm.eval(sin_theta=0.3, b=2.0, c=c, threads=3)).all()


def test_struct_layouts_match_the_header():
    """sizeof(ctd_axis) and sizeof(ctd_axis_override) from the C compiler's
    view, recomputed from the header's field list: ctd_table_axis fills a
    whole ctd_axis, so a short ctypes struct would be overrun."""
    P, SZ, D, I = 8, 8, 8, 4

    def layout(fields):
        off = 0
        for size in fields:
            off = (off + size - 1) // size * size + size
        return (off + 7) // 8 * 8
    axis = layout([SZ, P, P, I, D, SZ, P, D, D, I, SZ, P, P, I])
    override = layout([P, D, D, SZ, I, D, I])
    assert ctypes.sizeof(L.Axis) == axis
    assert ctypes.sizeof(L.AxisOverride) == override
    t = ctd.generate("g1", range="compact", overrides={"p": (1.0, 2.0, 3)})
    info = t.axis_info
    assert [a["name"] for a in info] == ["p", "t"]
    assert info[1]["rel_axis"] == "p"


def test_brdf_matches_per_point_c(tables):
    """ctd.brdf (ctd_brdf_eval_batch, which plans once per chunk) against
    the stateless C evaluator called point by point."""
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=1.98, k=3.74)
    rng = np.random.default_rng(9)
    n = 400
    ct = rng.uniform(0.02, 1, (2, n))
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    wl = np.array([0.645, 0.526, 0.444])
    got = ctd.brdf(tables, m, w[0], w[1], wl)
    f = L.lib.ctd_brdf_eval
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.POINTER(L.BrdfTables), ctypes.POINTER(L.MaterialC), ctypes.c_void_p,
                  ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_uint,
                  ctypes.c_void_p, ctypes.c_void_p]
    from ctd._brdf import _tables_struct
    mc, keep = m._struct(3)
    tc = _tables_struct(tables, False)
    want = np.empty((n, 3))
    for i in range(n):
        a = np.ascontiguousarray(w[0, i])
        b = np.ascontiguousarray(w[1, i])
        o = np.empty(3)
        assert f(ctypes.byref(tc), ctypes.byref(mc), a.ctypes.data, b.ctypes.data, 3,
                 wl.ctypes.data, 7, o.ctypes.data, None) == 0
        want[i] = o
    assert np.all(got > 0)
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=0)


def test_brdf_threads_do_not_change_values(tables):
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=1.98, k=3.74)
    rng = np.random.default_rng(10)
    n = 140_000                                  # two chunks or more
    ct = rng.uniform(0.02, 1, (2, n))
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    a, ca = ctd.brdf(tables, m, w[0], w[1], [0.645, 0.526, 0.444], threads=1,
                     return_clamped=True)
    b, cb = ctd.brdf(tables, m, w[0], w[1], [0.645, 0.526, 0.444], threads=3,
                     return_clamped=True)
    assert np.array_equal(a, b) and np.array_equal(ca, cb)
    # broadcasting one wi against many wo gives the same values as expanding it
    c = ctd.brdf(tables, m, w[0, :1], w[1, :1000], 0.5)
    d = ctd.brdf(tables, m, np.repeat(w[0, :1], 1000, axis=0), w[1, :1000], 0.5)
    assert np.array_equal(c, d)


def test_brdf_plan_object():
    """ctd.BrdfPlan gives ctd.brdf's values, keeps its tables alive after
    the caller dropped them, copies the material, and reports errors."""
    import gc
    tabs = {"g1": ctd.generate("g1", range="compact", overrides={"p": (1.3, 1.7, 4)}),
            "renorm": ctd.generate("renorm", range="compact",
                                   overrides={"b": (1.5, 7.0, 8), "c": (2.4, 2.6, 2)})}
    eta = np.array([1.98, 1.76, 1.66])
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=eta, k=3.74)
    rng = np.random.default_rng(11)
    ct = rng.uniform(0.05, 1, (2, 50))
    ph = rng.uniform(0, 2 * np.pi, (2, 50))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    wl = [0.645, 0.526, 0.444]
    want = ctd.brdf(tabs, m, w[0], w[1], wl, lobes="specular")
    plan = ctd.BrdfPlan(tabs, m, wl, lobes="specular")
    assert plan.n_wavelengths == 3
    del tabs
    m.eta[:] = 0.5                       # the plan holds its own copy
    gc.collect()
    got, cl = plan(w[0], w[1], return_clamped=True)
    assert np.array_equal(got, want)
    assert cl.shape == (50,)
    assert np.array_equal(plan(w[0, 3], w[1, 3]), want[3])
    with pytest.raises(ValueError):
        plan(w[0], np.zeros(3))
    with pytest.raises(ValueError):
        plan(w[0], w[1, :, :2])
    with pytest.raises(ValueError):
        ctd.BrdfPlan(None, m, [0.5, -1.0])
    with pytest.raises(ValueError):
        ctd.BrdfPlan(None, ctd.Material(beta=0.1, p=1.0, eta=[1.5, 1.4]), [0.5, 0.6, 0.7])
    renorm = ctd.generate("renorm", range="compact", overrides={"b": 4, "c": 3, "sin_theta": 4})
    with pytest.raises(ctd.CtdError) as e:              # a renorm table given as g1
        ctd.BrdfPlan({"g1": renorm}, m, wl, direct=True)
    assert e.value.name == "CTD_E_INVAL"


DEFAULT = pathlib.Path(__file__).resolve().parents[2] / "tables" / "ctd-default.ctd"


@pytest.fixture(scope="module")
def default_tables():
    if not DEFAULT.exists():
        pytest.skip("tables/ctd-default.ctd is not there (make tables)")
    return ctd.load(str(DEFAULT))


@pytest.mark.parametrize("kind", ["nickel", "plastic"])
def test_plan_lanes_flag_keeps_values(default_tables, kind):
    """BrdfPlan(lanes=True) (CTD_PLAN_LANES: conv and renorm pre-summed over
    c) gives the values of a plan without it to 1e-12 relative, lane by
    lane, for textured beta, p, sigma_s, albedo (the lanes keep the plan's
    c: the pre-summed tables), per-lane wavelengths (renorm at each lane's
    b / lambda), and lanes with their own b and c (the typed lookups); the
    sampling tables are unchanged."""
    if kind == "nickel":
        m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.03, b=1.5, c=2.5,
                         eta=[1.98, 1.76, 1.66], k=[3.74, 3.29, 2.87])
    else:
        m = ctd.Material(beta=0.2, p=1.5, sigma_s=0.012, b=2.5, c=2.5, eta=1.5, albedo=0.5)
    wl = [0.645, 0.526, 0.444]
    rng = np.random.default_rng(21)
    n = 3000
    ct = np.concatenate([rng.uniform(0.02, 1, (2, n - 100)), rng.uniform(1e-4, 0.02, (2, 100))],
                        axis=1)
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    tex = {"beta": rng.uniform(0.05, 0.4, n), "p": rng.uniform(0.6, 3.0, n),
           "sigma_s": rng.uniform(0.0, 0.05, n)}
    if kind == "plastic":
        tex["albedo"] = rng.uniform(0.0, 1.0, n)
    plain = ctd.BrdfPlan(default_tables, m, wl)
    fast = ctd.BrdfPlan(default_tables, m, wl, lanes=True)
    assert fast.lanes and not plain.lanes
    cases = [dict(texture=tex),
             dict(texture=tex, wavelength_um=rng.uniform(0.38, 0.78, (n, 3))),
             dict(texture=dict(tex, b=rng.uniform(0.8, 3.0, n), c=rng.uniform(1.5, 4.0, n)))]
    for kw in cases:
        want = plain(w[0], w[1], **kw)
        got = fast(w[0], w[1], **kw)
        assert (want > 0).mean() > 0.9
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300)
        got32 = fast(w[0].astype(np.float32), w[1].astype(np.float32), **kw)
        want32 = plain(w[0].astype(np.float32), w[1].astype(np.float32), **kw)
        np.testing.assert_allclose(got32, want32, rtol=1e-12, atol=1e-300)
    # the flag leaves the sampling tables alone; sampling=True makes them in
    # the one C plan, which evaluates as well
    u = rng.uniform(0, 1, (200, 3))
    one = ctd.BrdfPlan(default_tables, m, wl, lanes=True, sampling=True)
    for p in (fast, one):
        for a, b in zip(p.sample(w[0, :200], u), plain.sample(w[0, :200], u)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(p.pdf(w[0], w[1]), plain.pdf(w[0], w[1]))
    assert one._ptr == one._sptr and fast._ptr != fast._sptr
    np.testing.assert_array_equal(one(w[0], w[1], **cases[0]), fast(w[0], w[1], **cases[0]))
    del one
    # and ctd.brdf passes it on
    tm = ctd.Material(**dict({k: getattr(m, k) for k in ("beta", "b", "c", "eta", "k")},
                             p=tex["p"], sigma_s=tex["sigma_s"], albedo=m.albedo))
    np.testing.assert_allclose(ctd.brdf(default_tables, tm, w[0], w[1], wl, lanes=True),
                               ctd.brdf(default_tables, tm, w[0], w[1], wl), rtol=1e-12,
                               atol=1e-300)


def test_brdf_lanes_auto(default_tables):
    """ctd.brdf's lanes=None picks CTD_PLAN_LANES for per-point calls of at least
    LANES_AUTO_POINTS points and not otherwise; the values are those of
    lanes=False to 1e-12 either way."""
    from ctd import _brdf
    k = _brdf.LANES_AUTO_POINTS
    assert _brdf._auto_lanes(None, k, True) and not _brdf._auto_lanes(None, k - 1, True)
    assert not _brdf._auto_lanes(None, 10 * k, False)
    assert _brdf._auto_lanes(True, 1, False) and not _brdf._auto_lanes(False, 10 * k, True)
    rng = np.random.default_rng(5)
    n = k + 10
    ct = rng.uniform(0.05, 1, (2, n))
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    m = ctd.Material(beta=rng.uniform(0.05, 0.4, n), p=1.5, sigma_s=0.012, b=2.5, c=2.5,
                     eta=1.5, albedo=0.5)
    wl = [0.645, 0.526, 0.444]
    auto = ctd.brdf(default_tables, m, w[0], w[1], wl)
    off = ctd.brdf(default_tables, m, w[0], w[1], wl, lanes=False)
    assert (off > 0).mean() > 0.9
    np.testing.assert_allclose(auto, off, rtol=1e-12, atol=1e-300)
