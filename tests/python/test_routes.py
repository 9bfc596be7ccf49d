"""Every way of asking for a table keeps its promise.

A table can come from a preset, a preset with --axis overrides, --tol, a
scene (ctdgen --scene) or ctd.generate().  For each route this test makes a
small table, reads it back (the CLI's files with the spec-only reader
tests/tools/ctdread.py, the in-process tables with ctd's lookup) and checks,
at random points of the table's ranges drawn here (not the generator's cell
centres):
  - the error against an independent reference: scipy's quadrature of the
    renorm ray form (test_renorm_tables.ray_quad) and mpmath's integral of
    Lambda for g1 (test_g1_reference.lambda_mpmath), neither of which is
    libctd's code;
  - that the recorded error (error.max_abs.<channel>) is honest: the random
    points do not exceed it by more than the sampling can explain;
  - that the table meets the target it was asked for (error.target: --tol,
    or the preset's target), and that a target that cannot be met makes
    ctdgen fail instead of writing a table that misses it.
"""
import ctypes
import math
import os
import random
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
sys.path.insert(0, HERE)
import ctdread as cr  # noqa: E402
from test_renorm_tables import ray_quad  # noqa: E402
from test_g1_reference import lambda_mpmath  # noqa: E402

import ctd  # noqa: E402

CTDGEN = os.environ.get("CTDGEN", os.path.join(ROOT, "build", "ctdgen"))


def test_reference_at_the_default_corner():
    # mpmath (30 digits) value of T(1 - 1.447e-11, 1000, 101), where
    # ray_quad without its absolute breakpoints was off by 5.8e-6.
    assert abs(ray_quad(0.9999999999855287, 1000.0, 101.0) - 0.49997995929569094) <= 1e-12
    for (s, b, c), want in [((0.5, 10.0, 1.5), 0.655314542343), ((0.9, 100.0, 3.0), 0.997249856143),
                            ((0.99, 1000.0, 1.01), 0.0480805259344)]:
        assert abs(ray_quad(s, b, c) - want) <= 1e-11

# Random points may land nearer a cell's worst spot than the generator's
# cell centres (cubic error peaks off-centre): allow this factor over the
# recorded error before calling the record dishonest.
HONEST = 1.6


def run(args, ok=True):
    p = subprocess.run([CTDGEN] + args, capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def meta(t):
    return {(k.decode() if isinstance(k, bytes) else k): (v.decode() if isinstance(v, bytes) else v)
            for k, v in t.meta}


def read(path):
    with open(path, "rb") as fh:
        f = cr.decode(fh.read())
    return {t.id: t for t in f.tables}


def ends(t):
    return [(a.nodes[0], a.nodes[-1]) for a in t.axes]


def renorm_points(rng, box, n):
    """n points of box [(s0, s1), (b0, b1), (c0, c1)]: a third uniform in s,
    a third with 1 - s log-uniform down to 1e-10 (grazing), the rest at the
    ends of the axes; b log-uniform, c uniform."""
    (s0, s1), (b0, b1), (c0, c1) = box
    for i in range(n):
        u = rng.random()
        if i % 3 == 0:
            s = s0 + (s1 - s0) * u
        elif i % 3 == 1:
            s = 1.0 - 10.0 ** rng.uniform(-10.0, -1.0)
        else:
            s = (s0, s1)[i % 2]
        s = min(max(s, s0), s1)
        b = b0 * (b1 / b0) ** rng.random() if b1 > b0 else b0
        if i % 7 == 0:
            b = (b0, b1)[i % 2]
        c = c0 + (c1 - c0) * rng.random()
        if i % 5 == 0:
            c = (c0, c1)[(i // 5) % 2]
        yield s, b, c


def renorm_error_file(t, n=90, seed=1):
    worst = (0.0, None)
    for x in renorm_points(random.Random(seed), ends(t), n):
        got, flags = cr.evaluate(t, list(x))
        assert flags == 0
        e = abs(got[0] - ray_quad(*x))
        if e > worst[0]:
            worst = (e, x)
    return worst


def check_promise(t, measured, channel):
    """measured (worst random error) against the record and the target."""
    m = meta(t)
    recorded = float(m["error.max_abs." + channel])
    assert measured[0] <= HONEST * recorded + 1e-9, (measured, recorded)
    target = m["error.target"]
    if not target.startswith("none"):
        target = float(target.split()[0])
        assert recorded <= target, (recorded, target)
        assert measured[0] <= target, (measured, target)
    return recorded


# ---- presets -------------------------------------------------------------------------

@pytest.mark.parametrize("dtype", ["f64", "f32"])
def test_compact_preset_meets_target_in_every_dtype(tmp_path, dtype):
    # The command of the design card: without --dtype it writes f64.
    path = str(tmp_path / "c.ctd")
    run(["--table", "renorm", "--range", "compact", "-o", path] +
        (["--dtype", dtype] if dtype == "f32" else []))
    t = read(path)["renorm"]
    assert t.dtype == (cr.F32 if dtype == "f32" else cr.F64)
    m = meta(t)
    assert m["error.target"].startswith("1.000e-05")
    assert ends(t)[0] == (0.0, 1.0)
    rec = check_promise(t, renorm_error_file(t, 80, seed=7), "sigma_rel2")
    assert rec <= 1e-5


def test_default_preset_covers_grazing():
    # The default preset's sin_theta axis, alone (b and c pinned), at the
    # corners that decide it: it must end at s = 1 and meet 1e-6 there.
    rng = random.Random(11)
    for b, c in [(1000.0, 101.0), (1000.0, 1.01), (300.0, 3.0), (30.0, 60.0), (0.3, 80.0)]:
        t = ctd.generate("renorm", range="default",
                         overrides={"b": (b, b, 1), "c": (c, c, 1)})
        s = t.axes["sin_theta"]
        assert s[0] == 0.0 and s[-1] == 1.0
        worst = 0.0
        for k in range(25):
            x = 1.0 - 10.0 ** rng.uniform(-11.0, -0.3) if k % 5 else rng.random()
            got, clamped = t.eval(sin_theta=x, b=b, c=c, return_clamped=True)
            assert int(clamped) == 0
            worst = max(worst, abs(float(got[0]) - ray_quad(x, b, c)))
        assert worst <= 1e-6, (b, c, worst)


def test_g1_compact_preset(tmp_path):
    path = str(tmp_path / "g.ctd")
    run(["--table", "g1", "--range", "compact", "-o", path])
    t = read(path)["g1"]
    m = meta(t)
    assert m["error.target"].startswith("1.000e-04")
    rng = random.Random(3)
    worst = (0.0, None)
    for _ in range(4):
        p = 0.1 * 50.0 ** rng.random()
        tt = 10.0 ** rng.uniform(-0.3, 2.5)
        got, _ = cr.evaluate(t, [p, tt])
        e = abs(got[0] - float(1 / (1 + lambda_mpmath(tt, p))))
        worst = max(worst, (e, (p, tt)))
    check_promise(t, worst, "g1")


# ---- overrides -------------------------------------------------------------------------

def test_override_to_grazing_keeps_the_preset_error(tmp_path):
    # A range that ends at s = 1 used to leave one cubic cell over [0.545, 1]
    # (error 5.7e-3); it now keeps the preset's layout up to s = 1.
    path = str(tmp_path / "o.ctd")
    run(["--table", "renorm", "--axis", "sin_theta:hi=1",
         "--axis", "b:lo=0.775,hi=3.15,n=41", "--axis", "c:lo=2.2,hi=2.8,n=8", "-o", path])
    t = read(path)["renorm"]
    assert meta(t)["error.target"].startswith("none")   # the overrides set the grid
    worst = renorm_error_file(t, 60, seed=5)
    rec = check_promise(t, worst, "sigma_rel2")
    assert rec <= 1e-6 and worst[0] <= 1e-6
    got, _ = cr.evaluate(t, [0.805, 3.15, 2.8])
    assert abs(got[0] - ray_quad(0.805, 3.15, 2.8)) <= 1e-6


def test_misspelt_override_is_an_error():
    with pytest.raises(ValueError, match="no axis 'zz'"):
        ctd.generate("renorm", range="compact", overrides={"zz": {"n": 3}})
    # The library checks too (for C callers): CTD_E_NOTFOUND.
    lib = ctd._lib
    opts = lib.GenOpts()
    lib.ctd_gen_opts_init(ctypes.byref(opts))
    ov = (lib.AxisOverride * 1)(lib.AxisOverride(b"zz", math.nan, math.nan, 3, -1, 0.0))
    opts.n_overrides = 1
    opts.overrides = ctypes.cast(ov, ctypes.POINTER(lib.AxisOverride))
    out = ctypes.c_void_p()
    assert lib.ctd_generate(b"renorm", ctypes.byref(opts), ctypes.byref(out)) == -11
    assert not out.value


def test_python_override_route():
    t = ctd.generate("renorm", range="compact",
                     overrides={"b": {"lo": 2.0, "hi": 40.0}, "c": {"lo": 2.0, "hi": 3.0}})
    m = t.meta
    # lo/hi alone keep the preset's counts, hence its target
    assert m["error.target"].startswith("1.000e-05")
    ax = t.axes
    worst = (0.0, None)
    box = [(0.0, 1.0), (ax["b"][0], ax["b"][-1]), (ax["c"][0], ax["c"][-1])]
    for x in renorm_points(random.Random(9), box, 60):
        got = float(t.eval(sin_theta=x[0], b=x[1], c=x[2])[0])
        worst = max(worst, (abs(got - ray_quad(*x)), x))
    recorded = float(m["error.max_abs.sigma_rel2"])
    assert worst[0] <= HONEST * recorded + 1e-9 and worst[0] <= 1e-5, (worst, recorded)


# ---- --tol ---------------------------------------------------------------------------------

def test_tol_is_met(tmp_path):
    path = str(tmp_path / "t.ctd")
    run(["--table", "renorm", "--range", "compact", "--tol", "4e-6",
         "--axis", "b:lo=5,hi=300", "--axis", "c:lo=2.5,hi=3.1", "-o", path])
    t = read(path)["renorm"]
    assert meta(t)["error.target"].startswith("4.000e-06")
    check_promise(t, renorm_error_file(t, 60, seed=13), "sigma_rel2")


def test_unreachable_tol_fails_and_writes_nothing(tmp_path):
    path = str(tmp_path / "x.ctd")
    p = run(["--table", "renorm", "--range", "compact", "--tol", "1e-10", "-o", path], ok=False)
    assert p.returncode == 1
    assert "target 1e-10" in p.stderr and "was not met" in p.stderr
    assert not os.path.exists(path)


# ---- scenes ------------------------------------------------------------------------------

SCENE = """[scene]
wavelengths = 500nm, 600nm
[material m]
beta = 0.6
p = 2.0
sigma_s = 0.01
b = 0.3 .. 3.0
c = 2.0 .. 2.5
eta = 1.5
"""


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    sc = d / "s.scene"
    sc.write_text(SCENE)
    path = str(d / "s.ctd")
    # conv's counts are given so that ctdgen need not probe conv (slow);
    # the renorm and g1 counts come from the scene sizing.
    run(["--scene", str(sc), "--axis", "conv.u:n=3", "--axis", "conv.c:n=2", "-q", "-o", path])
    return read(path)


def test_scene_renorm_keeps_the_preset_promise(scene):
    t = scene["renorm"]
    (s0, s1), (b0, b1), (c0, c1) = ends(t)
    assert (s0, s1) == (0.0, 1.0)
    assert b0 <= 0.3 / 0.6 and b1 >= 3.0 / 0.5 and c0 <= 2.0 and c1 >= 2.5
    m = meta(t)
    assert m["error.target"].startswith("1.000e-06")
    rec = check_promise(t, renorm_error_file(t, 60, seed=21), "sigma_rel2")
    assert rec <= 1e-6


def test_scene_g1(scene):
    t = scene["g1"]
    m = meta(t)
    assert m["error.target"].startswith("1.000e-06")
    rng = random.Random(4)
    worst = (0.0, None)
    (p0, p1), _ = ends(t)
    for _ in range(5):
        p = p0 + (p1 - p0) * rng.random()
        tt = 10.0 ** rng.uniform(-0.3, 3.0)
        got, _ = cr.evaluate(t, [p, tt])
        worst = max(worst, (abs(got[0] - float(1 / (1 + lambda_mpmath(tt, p)))), (p, tt)))
    check_promise(t, worst, "g1")


# ---- the betamax knots in the repo -----------------------------------------------------------

def test_betamax_file_matches_the_compiled_knots():
    rows = [line.split() for line in open(os.path.join(ROOT, "docs", "betamax.tsv"))
            if line.strip() and not line.startswith("#")]
    assert len(rows) == 98
    src = open(os.path.join(ROOT, "src", "physics", "conv.c")).read()

    def array(name):
        body = src[src.index(name):]
        body = body[body.index("{") + 1:body.index("}")]
        return [float(x) for x in body.replace("\n", " ").split(",") if x.strip()]
    ps, vs = array("ctd__conv_betamax_p[98]"), array("ctd__conv_betamax_v[98]")
    got = sorted(zip(ps, vs))
    want = sorted((float(p), float(v)) for p, v in rows)
    assert got == want
