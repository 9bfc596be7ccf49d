"""The spec-only reader tests/tools/ctdread.py against libctd (through ctypes
on $CTD_LIB): both must decode the golden files, a multi-table file written
by libctd and every hostile file identically, and both writers must produce
the same bytes.  Also checks that the committed hostile files and fuzz seeds
are exactly what their generators produce."""

import ctypes
import math
import os
import random
import struct
import sys
import tempfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tests", "tools"))
import ctdread as cr  # noqa: E402
import make_corpus  # noqa: E402
import make_hostile  # noqa: E402

GOLDEN = os.path.join(ROOT, "tests", "golden")
HOSTILE = os.path.join(ROOT, "tests", "hostile")


class CAxis(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("name", ctypes.c_char_p), ("unit", ctypes.c_char_p), ("warp", ctypes.c_int),
                ("warp_a", ctypes.c_double), ("n", ctypes.c_size_t),
                ("nodes", ctypes.POINTER(ctypes.c_double)), ("clamp_lo", ctypes.c_double),
                ("clamp_hi", ctypes.c_double), ("rel_axis", ctypes.c_int),
                ("rel_n", ctypes.c_size_t), ("rel_x", ctypes.POINTER(ctypes.c_double)),
                ("rel_y", ctypes.POINTER(ctypes.c_double)), ("interp", ctypes.c_int)]


@pytest.fixture(scope="module")
def lib():
    path = os.environ.get("CTD_LIB")
    if not path or not os.path.exists(path):
        pytest.skip("CTD_LIB not set (run through make test-python)")
    L = ctypes.CDLL(path)
    P, I, S, D = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t, ctypes.c_double
    sig = {
        "ctd_file_new": (P, []), "ctd_file_free": (None, [P]),
        "ctd_file_read_mem": (I, [P, ctypes.c_char_p, S]),
        "ctd_file_detail": (ctypes.c_char_p, [P]), "ctd_file_count": (S, [P]),
        "ctd_file_at": (P, [P, S]), "ctd_file_add": (I, [P, P]),
        "ctd_file_encode": (I, [P, ctypes.POINTER(P), ctypes.POINTER(S)]),
        "ctd_table_create": (I, [ctypes.POINTER(P), ctypes.c_char_p, I, I,
                                 ctypes.POINTER(CAxis), I, ctypes.POINTER(ctypes.c_char_p)]),
        "ctd_table_values": (ctypes.POINTER(D), [P]),
        "ctd_table_values_const": (ctypes.POINTER(D), [P]),
        "ctd_table_values_copy": (I, [P, S, S, ctypes.POINTER(D)]),
        "ctd_table_value_count": (S, [P]), "ctd_table_id": (ctypes.c_char_p, [P]),
        "ctd_table_dtype": (I, [P]), "ctd_table_rank": (I, [P]),
        "ctd_table_nchannels": (I, [P]), "ctd_table_channel": (ctypes.c_char_p, [P, I]),
        "ctd_table_encoding": (I, [P, I]), "ctd_table_set_encoding": (I, [P, I, I]),
        "ctd_table_axis": (I, [P, I, ctypes.POINTER(CAxis)]),
        "ctd_table_meta_set": (I, [P, ctypes.c_char_p, ctypes.c_char_p]),
        "ctd_table_meta_count": (S, [P]),
        "ctd_table_meta_at": (I, [P, S, ctypes.POINTER(ctypes.c_char_p),
                                  ctypes.POINTER(ctypes.c_char_p)]),
        "ctd_table_eval": (I, [P, ctypes.POINTER(D), ctypes.POINTER(D),
                               ctypes.POINTER(ctypes.c_uint)]),
        "ctd_table_eval_batch": (I, [P, S, ctypes.POINTER(D), ctypes.POINTER(D),
                                     ctypes.POINTER(ctypes.c_uint)]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(L, name)
        fn.restype, fn.argtypes = res, args
    L.free = ctypes.CDLL(None).free
    L.free.argtypes = [P]
    return L


def lib_read(L, data):
    f = L.ctd_file_new()
    rc = L.ctd_file_read_mem(f, data, len(data))
    return f, rc


def lib_encode(L, f):
    buf, n = ctypes.c_void_p(), ctypes.c_size_t()
    rc = L.ctd_file_encode(f, ctypes.byref(buf), ctypes.byref(n))
    assert rc == 0
    out = ctypes.string_at(buf, n.value)
    L.free(buf)
    return out


def bits(x):
    return struct.pack("<d", x)


def lib_tables(L, f):
    """Everything libctd holds, in ctdread's model."""
    out = []
    for i in range(L.ctd_file_count(f)):
        t = L.ctd_file_at(f, i)
        axes = []
        for d in range(L.ctd_table_rank(t)):
            a = CAxis()
            assert L.ctd_table_axis(t, d, ctypes.byref(a)) == 0
            rel = a.rel_axis if a.rel_n else None
            axes.append(cr.Axis(a.name.decode(), a.unit.decode(), a.warp, a.warp_a,
                                [a.nodes[k] for k in range(a.n)], a.clamp_lo, a.clamp_hi, rel,
                                [a.rel_x[k] for k in range(a.rel_n)],
                                [a.rel_y[k] for k in range(a.rel_n)], cubic=a.interp == 3))
        meta = []
        for k in range(L.ctd_table_meta_count(t)):
            key, val = ctypes.c_char_p(), ctypes.c_char_p()
            assert L.ctd_table_meta_at(t, k, ctypes.byref(key), ctypes.byref(val)) == 0
            meta.append((key.value.decode(), val.value.decode("utf-8")))
        nv = L.ctd_table_value_count(t)
        v = (ctypes.c_double * nv)()  # as double, however the table holds them (f32: float)
        assert L.ctd_table_values_copy(t, 0, nv, v) == 0
        nch = L.ctd_table_nchannels(t)
        out.append(cr.Table(L.ctd_table_id(t).decode(), L.ctd_table_dtype(t), axes,
                            [L.ctd_table_channel(t, c).decode() for c in range(nch)],
                            [v[k] for k in range(L.ctd_table_value_count(t))], meta,
                            [L.ctd_table_encoding(t, c) for c in range(nch)]))
    return out


def assert_same(a, b):
    assert (a.id, a.dtype, a.channels, a.meta, a.encodings) == \
        (b.id, b.dtype, b.channels, b.meta, b.encodings)
    assert len(a.axes) == len(b.axes)
    for x, y in zip(a.axes, b.axes):
        assert (x.name, x.unit, x.warp, x.rel_axis) == (y.name, y.unit, y.warp, y.rel_axis)
        for u, v in [(x.warp_a, y.warp_a), (x.clamp_lo, y.clamp_lo), (x.clamp_hi, y.clamp_hi)]:
            assert bits(u) == bits(v)
        assert [bits(u) for u in x.nodes] == [bits(u) for u in y.nodes]
        assert [bits(u) for u in x.knot_x] == [bits(u) for u in y.knot_x]
        assert [bits(u) for u in x.knot_y] == [bits(u) for u in y.knot_y]
    assert [bits(u) for u in a.values] == [bits(u) for u in b.values]


def golden_files():
    return sorted(os.path.join(GOLDEN, n) for n in os.listdir(GOLDEN) if n.endswith(".ctd"))


# ---- the spec-only reader on its own ------------------------------------------------

@pytest.mark.parametrize("path", golden_files(), ids=os.path.basename)
def test_golden_reencodes_byte_for_byte(path):
    data = open(path, "rb").read()
    f = cr.decode(data)
    assert cr.encode(f) == data


def test_golden_small_contents():
    f = cr.decode(open(os.path.join(GOLDEN, "v1.0-small.ctd"), "rb").read())
    g1, conv, const = f.tables
    assert [t.id for t in f.tables] == ["g1", "conv", "const"]
    assert g1.values == [1 - j / 8 + i / 64 for i in range(5) for j in range(5)]
    assert conv.dtype == cr.F32 and conv.channels == ["scale", "uprime"]
    assert conv.values == [i + j / 4 + k / 16 + l / 64 + c / 2 for i in range(3) for j in range(3)
                           for k in range(2) for l in range(4) for c in range(2)]
    assert conv.axes[1].rel_axis == 0 and conv.axes[1].knot_y == [0.2, 0.1]
    assert (conv.axes[3].clamp_lo, conv.axes[3].clamp_hi) == (0.5, 8.0)
    assert g1.axes[1].nodes[-1] == math.inf
    assert dict(g1.meta)["utf8"] == "\u03b2 \u2264 1 \u2014 \u2713"
    assert const.values == [0.5] and const.axes[0].unit == "um"
    assert [t.encodings for t in f.tables] == [[cr.ENC_IDENTITY],
                                               [cr.ENC_IDENTITY, cr.ENC_LOG], [cr.ENC_LOG1M]]
    # The log-encoded uprime decodes to exp(stored) at a node.
    vals, flags = cr.evaluate(conv, [1.0, 0.5 * (0.2 - 0.1 / 3), 3.0, 1.0])  # node (1,1,1,1)
    assert flags == 0
    stored = 1 + 1 / 4 + 1 / 16 + 1 / 64
    assert abs(vals[0] - stored) < 1e-12 and abs(vals[1] - math.exp(stored + 0.5)) < 1e-11


def test_hostile_rejected_by_second_reader():
    rows = [l.rstrip("\n").split("\t") for l in open(os.path.join(HOSTILE, "MANIFEST.tsv"))
            if not l.startswith("#")]
    assert len(rows) >= 100
    for name, code, what in rows:
        data = open(os.path.join(HOSTILE, name), "rb").read()
        with pytest.raises(cr.CtdError) as e:
            cr.decode(data)
        assert e.value.code == code, (name, what, e.value.detail)


def test_committed_files_match_generators():
    with tempfile.TemporaryDirectory() as tmp:
        make_hostile.main(["make_hostile", os.path.join(GOLDEN, "v1.0-small.ctd"), tmp])
        ours = sorted(os.listdir(tmp))
        assert ours == sorted(n for n in os.listdir(HOSTILE) if n.endswith(".ctd") or
                              n == "MANIFEST.tsv")
        for n in ours:
            if n == "MANIFEST.tsv":
                continue  # its first line names the golden path; rows compared below
            assert open(os.path.join(tmp, n), "rb").read() == \
                open(os.path.join(HOSTILE, n), "rb").read(), n
        rows = lambda p: [l for l in open(p) if not l.startswith("#")]  # noqa: E731
        assert rows(os.path.join(tmp, "MANIFEST.tsv")) == rows(os.path.join(HOSTILE,
                                                                             "MANIFEST.tsv"))
    with tempfile.TemporaryDirectory() as tmp:
        make_corpus.main(["make_corpus", tmp])
        for n in os.listdir(tmp):
            assert open(os.path.join(tmp, n), "rb").read() == \
                open(os.path.join(ROOT, "tests", "fuzz-corpus", n), "rb").read(), n


# ---- against libctd ------------------------------------------------------------------

@pytest.mark.parametrize("path", golden_files(), ids=os.path.basename)
def test_golden_agrees_with_libctd(lib, path):
    data = open(path, "rb").read()
    f, rc = lib_read(lib, data)
    try:
        assert rc == 0, lib.ctd_file_detail(f)
        ours = cr.decode(data).tables
        theirs = lib_tables(lib, f)
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs):
            assert_same(a, b)
        assert lib_encode(lib, f) == data
        check_eval(lib, f, ours)
    finally:
        lib.ctd_file_free(f)


def check_eval(L, f, tables, npts=300):
    rng = random.Random(7)
    for ti, t in enumerate(tables):
        h = L.ctd_file_at(f, ti)
        nch = len(t.channels)
        vmax = max(abs(v) for v in t.values) + 1.0  # of the stored values
        pts, singles = [], []
        for _ in range(npts):
            x = []
            for a in t.axes:
                lo = a.nodes[0]
                hi = a.nodes[-1] if math.isfinite(a.nodes[-1]) else 2 * a.nodes[-2] + 1
                span = hi - lo
                x.append(lo - 0.1 * span + 1.2 * span * rng.random())
                if a.rel_axis is not None:
                    x[-1] *= 0.2  # absolute beta ~ beta_rel * betamax
            want, wflags = cr.evaluate(t, x)
            cx = (ctypes.c_double * len(x))(*x)
            out = (ctypes.c_double * nch)()
            fl = ctypes.c_uint()
            assert L.ctd_table_eval(h, cx, out, ctypes.byref(fl)) == 0
            assert fl.value == wflags, (t.id, x)
            for c in range(nch):
                # Stored values agree to 1e-12 vmax; decoding by exp scales
                # that by |x| (log) or 1 - x <= 1 (log1m).
                tol = 1e-12 * vmax * (abs(want[c]) if t.encodings[c] == cr.ENC_LOG else 1.0)
                assert abs(out[c] - want[c]) <= tol, (t.id, x, c, out[c], want[c])
            pts += x
            singles.append((list(out), fl.value))
        # The batch lookup (staged in blocks for some layouts, with a
        # partial last block: npts is not a multiple of 16) gives the single
        # lookups' bits and flags.
        cx = (ctypes.c_double * len(pts))(*pts)
        out = (ctypes.c_double * (nch * npts))()
        fl = (ctypes.c_uint * npts)()
        assert L.ctd_table_eval_batch(h, npts, cx, out, fl) == 0
        for k, (one, f1) in enumerate(singles):
            assert fl[k] == f1, (t.id, k)
            assert list(out[k * nch:(k + 1) * nch]) == one, (t.id, k)


def build_lib_file(L):
    """Several tables made through libctd (the same ones ctdread builds in
    build_model), with values that are not float-representable."""
    rng = random.Random(11)
    f = L.ctd_file_new()
    keep = []
    for spec in table_specs():
        axes = (CAxis * len(spec["axes"]))()
        for d, a in enumerate(spec["axes"]):
            nodes = (ctypes.c_double * len(a.nodes))(*a.nodes)
            keep.append(nodes)
            axes[d].name, axes[d].unit = a.name.encode(), a.unit.encode()
            axes[d].warp, axes[d].warp_a, axes[d].n, axes[d].nodes = a.warp, a.warp_a, \
                len(a.nodes), nodes
            axes[d].clamp_lo, axes[d].clamp_hi = a.clamp_lo, a.clamp_hi
            axes[d].rel_axis = -1 if a.rel_axis is None else a.rel_axis
            axes[d].interp = 3 if a.cubic else 0
            if a.rel_axis is not None:
                kx = (ctypes.c_double * len(a.knot_x))(*a.knot_x)
                ky = (ctypes.c_double * len(a.knot_y))(*a.knot_y)
                keep += [kx, ky]
                axes[d].rel_n, axes[d].rel_x, axes[d].rel_y = len(a.knot_x), kx, ky
        chans = (ctypes.c_char_p * len(spec["channels"]))(*[c.encode() for c in spec["channels"]])
        t = ctypes.c_void_p()
        rc = L.ctd_table_create(ctypes.byref(t), spec["id"].encode(), spec["dtype"],
                                len(spec["axes"]), axes, len(spec["channels"]), chans)
        assert rc == 0
        for c, e in enumerate(spec["encodings"]):
            assert L.ctd_table_set_encoding(t, c, e) == 0
        v = L.ctd_table_values(t)
        n = L.ctd_table_value_count(t)
        vals = [rng.uniform(-3, 3) for _ in range(n)]
        for k in range(n):
            v[k] = vals[k]
        spec["values"] = vals
        for k, val in spec["meta"]:
            assert L.ctd_table_meta_set(t, k.encode(), val.encode("utf-8")) == 0
        assert L.ctd_file_add(f, t) == 0
    return f


def table_specs():
    inf = math.inf
    A = cr.Axis
    return [
        {"id": "g1", "dtype": cr.F64, "channels": ["g1"],
         "axes": [A("p", "1", cr.LOG, 0.0, [0.05, 0.2, 1.0, 5.0]),
                  A("t", "1", cr.EXPINVPOW, 20.0, [0.0, 0.01, 0.5, 3.0, inf])],
         "meta": [("writer", "test_second_reader"), ("command", "ctdgen g1"),
                  ("note", "\u03b2 \u2248 0.3")], "encodings": [cr.ENC_LOG1M]},
        {"id": "renorm", "dtype": cr.F32, "channels": ["sigma_rel2"],
         "axes": [A("sin_theta", "1", cr.LINEAR, 0.0, [0.0, 0.33, 0.66, 0.99]),
                  A("b", "1", cr.RECIPROCAL, 10.0, [0.1, 1.0, 10.0, 1000.0]),
                  A("c", "1", cr.RECIPROCAL, 0.0, [1.01, 2.0, 101.0])],
         "meta": [("method", "exact")], "encodings": [cr.ENC_IDENTITY]},
        {"id": "conv", "dtype": cr.F32, "channels": ["scale", "uprime", "resid"],
         "axes": [A("p", "1", cr.LINEAR, 0.0, [0.5, 1.0, 2.0, 5.0]),
                  A("beta_rel", "1", cr.POW, 0.5, [0.0, 0.1, 0.5, 1.0], rel_axis=0,
                    knot_x=[0.5, 2.0, 5.0], knot_y=[0.4, 0.2, 0.058]),
                  A("c", "1", cr.LOG, 0.0, [1.5, 3.0, 10.0]),
                  A("u", "um", cr.RATIONAL, 2.0, [0.0, 0.5, 5.0, 50.0, inf], 0.1, 40.0)],
         "meta": [("error.max_abs.scale", "2e-7"), ("range", "hp17")],
         "encodings": [cr.ENC_LOG, cr.ENC_IDENTITY, cr.ENC_LOG1M]},
        {"id": "warps", "dtype": cr.F64, "channels": ["v"],
         "axes": [A("s", "1", cr.LOG1PSQ, 0.5, [0.0, 0.1, 1.0, 4.0]),
                  A("q", "1", cr.NEGLOG, 1.0, [0.0, 0.9, 0.99, 0.999])],
         "meta": [], "encodings": [cr.ENC_IDENTITY]},
        # Format 1.1: cubic axes (uniform and non-uniform in w, a shifted
        # stencil at the ends, n < 4 falling back to linear, a cubic
        # relative axis) mixed with a linear one; random values, so the
        # limiter of spec 7.3 is active at many points.
        {"id": "cubic", "dtype": cr.F64, "channels": ["v", "w"],
         "axes": [A("p", "1", cr.LOG, 0.0, [0.5, 0.7, 1.0, 1.6, 2.0, 4.0], cubic=True),
                  A("r", "1", cr.POW, 2.0, [0.0, 0.2, 0.4, 0.6, 0.8], rel_axis=0,
                    knot_x=[0.5, 4.0], knot_y=[1.0, 2.0], cubic=True),
                  A("q", "1", cr.LINEAR, 0.0, [0.0, 1.0, 3.0], cubic=True),
                  A("u", "1", cr.LINEAR, 0.0, [0.0, 0.5, 1.0, 2.0])],
         "meta": [], "encodings": [cr.ENC_IDENTITY, cr.ENC_LOG1M]},
        # Rank 3 with every axis cubic: libctd's cubic3 lookup and its staged
        # batch.  Non-uniform axes in three warps (the bucket search in w),
        # one channel (contiguous rows: the SIMD sums) ...
        {"id": "cubic3", "dtype": cr.F64, "channels": ["v"],
         "axes": [A("s", "1", cr.POW, 2.0, [0.0, 0.1, 0.3, 0.35, 0.6, 0.9, 1.0], cubic=True),
                  A("b", "1", cr.LOG1PSQ, 0.5, [0.05, 0.2, 1.0, 3.0, 10.0, 300.0],
                    cubic=True),
                  A("c", "1", cr.LOG, -0.4, [1.01, 1.2, 1.5, 2.0, 3.1], cubic=True)],
         "meta": [], "encodings": [cr.ENC_LOG1M]},
        # ... and uniform axes (linear, log, reciprocal) with two channels
        # (strided rows), an inner clamp range on one.
        {"id": "cubic3m", "dtype": cr.F32, "channels": ["v", "w"],
         "axes": [A("s", "1", cr.LINEAR, 0.0, [0.0, 0.25, 0.5, 0.75, 1.0], cubic=True),
                  A("b", "1", cr.LOG, 0.0, [0.1, 1.0, 10.0, 100.0, 1000.0], 0.5, 500.0,
                    cubic=True),
                  A("c", "1", cr.RECIPROCAL, 0.0, [1.0, 4.0 / 3.0, 2.0, 4.0], cubic=True)],
         "meta": [], "encodings": [cr.ENC_IDENTITY, cr.ENC_LOG]},
        # Format 1.2: rank 5, multilinear (a relative axis, a 1-node axis,
        # an inner clamp range) ...
        {"id": "rank5", "dtype": cr.F32, "channels": ["v", "w"],
         "axes": [A("p", "1", cr.RECIPROCAL, 0.0, [0.2, 0.5, 1.0, 5.0]),
                  A("beta", "1", cr.LOG, 0.0, [0.002, 0.05, 0.5], rel_axis=0,
                    knot_x=[0.2, 5.0], knot_y=[1.0, 0.5]),
                  A("k", "1", cr.LINEAR, 0.0, [0.5]),
                  A("u", "1", cr.LOG, 0.5, [0.0, 1.0, 10.0, 100.0], 0.5, 80.0),
                  A("c", "1", cr.LOG, -0.9, [1.01, 2.0, 7.0])],
         "meta": [("note", "rank 5")], "encodings": [cr.ENC_LOG, cr.ENC_IDENTITY]},
        # ... and with every axis cubic (the lobe's layout: four parameter
        # axes and a mesh coordinate q in [0, 1]); random values, so the
        # limiter is active at many points.
        {"id": "rank5c", "dtype": cr.F64, "channels": ["v"],
         "axes": [A("p", "1", cr.RECIPROCAL, 0.0, [0.2, 0.3, 0.6, 1.5, 5.0], cubic=True),
                  A("beta", "1", cr.LOG, 0.0, [0.002, 0.01, 0.05, 0.5], cubic=True),
                  A("c", "1", cr.LOG, -0.9, [1.01, 1.5, 3.0, 7.0], cubic=True),
                  A("u", "1", cr.LOG, 0.5, [0.0, 1.0, 5.0, 20.0, 100.0], cubic=True),
                  A("q", "1", cr.LINEAR, 0.0, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], cubic=True)],
         "meta": [], "encodings": [cr.ENC_IDENTITY]},
    ]


def build_model(specs):
    tables = []
    for s in specs:
        vals = s["values"]
        if s["dtype"] == cr.F32:
            vals = [struct.unpack("<f", struct.pack("<f", v))[0] for v in vals]
        tables.append(cr.Table(s["id"], s["dtype"], s["axes"], s["channels"], vals,
                               sorted(s["meta"], key=lambda kv: kv[0].encode()),
                               s["encodings"]))
    return cr.CtdFile(tables)


def test_libctd_file_agrees_with_second_reader(lib):
    f = build_lib_file(lib)
    try:
        data = lib_encode(lib, f)
        ours = cr.decode(data)
        assert [t.id for t in ours.tables] == ["g1", "renorm", "conv", "warps", "cubic",
                                              "cubic3", "cubic3m", "rank5", "rank5c"]
        assert ours.minor == 2 and data[10] == 2  # rank 5: format 1.2
        # Same content as what libctd holds (f32 values as libctd rounds them).
        for a, b in zip(ours.tables, lib_tables(lib, f)):
            if b.dtype == cr.F32:
                b.values = [struct.unpack("<f", struct.pack("<f", v))[0] for v in b.values]
            assert_same(a, b)
        # Both writers give the same bytes.
        assert cr.encode(ours) == data
        g, rc = lib_read(lib, data)
        try:
            assert rc == 0
            check_eval(lib, g, ours.tables)
            assert lib_encode(lib, g) == data
        finally:
            lib.ctd_file_free(g)
    finally:
        lib.ctd_file_free(f)


def test_second_writer_matches_libctd(lib):
    """Tables built independently in Python encode to libctd's bytes."""
    specs = table_specs()
    f = build_lib_file(lib)
    try:
        data = lib_encode(lib, f)
    finally:
        lib.ctd_file_free(f)
    # Rebuild the values exactly as build_lib_file drew them.
    rng = random.Random(11)
    for s in specs:
        n = len(s["channels"])
        for a in s["axes"]:
            n *= len(a.nodes)
        s["values"] = [rng.uniform(-3, 3) for _ in range(n)]
    assert cr.encode(build_model(specs)) == data


def test_hostile_same_code_in_libctd(lib):
    rows = [l.rstrip("\n").split("\t") for l in open(os.path.join(HOSTILE, "MANIFEST.tsv"))
            if not l.startswith("#")]
    bad = []
    for name, code, what in rows:
        data = open(os.path.join(HOSTILE, name), "rb").read()
        try:
            cr.decode(data)
            ours = "CTD_OK"
        except cr.CtdError as e:
            ours = e.code
        f, rc = lib_read(lib, data)
        lib.ctd_file_free(f)
        if cr.CODE_NAMES.get(rc) != ours:
            bad.append("%s: libctd %s, ctdread %s (%s)" % (name, cr.CODE_NAMES.get(rc), ours,
                                                            what))
    assert not bad, "\n".join(bad)
