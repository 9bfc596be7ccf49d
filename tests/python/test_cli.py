"""End-to-end tests of the ctdgen command line: exit statuses and messages,
--info, --compare, --dry-run, determinism across --threads, the recorded
command, atomic output, and --scene.  Tables are kept tiny (per-axis n=)
so the whole file runs in a few seconds."""
import math
import os
import re
import subprocess

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CTDGEN = os.environ.get("CTDGEN", os.path.join(REPO, "build", "ctdgen"))

SMALL_RENORM = ["--table", "renorm", "--range", "compact",
                "--axis", "sin_theta:n=5", "--axis", "b:n=6", "--axis", "c:n=4"]
# 16 nodes: each point of conv's certificate is an exact fit (~0.1 s)
SMALL_CONV = ["--table", "conv", "--range", "compact",
              "--axis", "p:lo=0.5,hi=3,n=2,interp=linear",
              "--axis", "beta:lo=0.05,hi=0.5,n=2,interp=linear",
              "--axis", "c:lo=1.5,hi=3.2,n=2,interp=linear",
              "--axis", "u:lo=0,hi=12,n=2,interp=linear"]


def run(args, cwd, check=None):
    r = subprocess.run([CTDGEN] + args, cwd=cwd, capture_output=True, text=True)
    if check is not None and r.returncode != check:
        raise AssertionError("ctdgen %s: exit %d, want %d\nstdout: %s\nstderr: %s"
                             % (args, r.returncode, check, r.stdout, r.stderr))
    return r


def info_meta(text, table):
    """metadata of one table from --info output."""
    block = text.split("\ntable %s:" % table, 1)[1].split("\ntable ", 1)[0]
    meta = {}
    for line in block.split("metadata", 1)[1].splitlines()[1:]:
        if " = " in line:
            k, v = line.strip().split(" = ", 1)
            meta[k] = v
    return block, meta


# ---- help, version, usage errors ---------------------------------------------

def test_help_and_version(tmp_path):
    for a in ["--help", "-h"]:
        r = run([a], tmp_path, check=0)
        assert r.stdout.startswith("Usage: ctdgen") and r.stderr == ""
        for opt in ["--table", "--range", "--axis", "--method", "--tol", "--cert-points",
                    "--dtype", "--threads", "--dry-run", "--info", "--compare", "--format",
                    "--scene", "--quiet"]:
            assert opt in r.stdout
    r = run(["--version"], tmp_path, check=0)
    assert re.match(r"ctdgen \d+\.\d+\.\d+ ", r.stdout) and r.stderr == ""
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("args,needle", [
    ([], "nothing to do"),
    (["--bogus"], "unknown option '--bogus'"),
    (["stray"], "unexpected argument"),
    (["--table"], "--table needs a value"),
    (["--table", "brdf"], "--table 'brdf'"),
    (["--table", "g1", "--range", "huge"], "--range 'huge'"),
    (["--table", "g1", "--axis", "t:n=zero"], "n='zero'"),
    (["--table", "g1", "--axis", "t:warp=rational"], "bad warp"),
    (["--table", "g1", "--axis", "sin_theta:n=4"], "no selected table has that axis"),
    (["--table", "g1", "--axis", "conv.u:n=4"], "no selected table has that axis"),
    (["--table", "g1", "--tol", "0"], "--tol '0'"),
    (["--table", "g1", "--tol", "abc"], "--tol 'abc'"),
    (["--table", "g1", "--cert-points", "15"], "--cert-points '15': expected a count 16.."),
    (["--table", "g1", "--cert-points", "0"], "--cert-points '0'"),
    (["--table", "g1", "--cert-points", "1000001"], "--cert-points '1000001'"),
    (["--table", "g1", "--cert-points", "-16"], "--cert-points '-16'"),
    (["--table", "g1", "--cert-points", "16", "--cert-points", "32"], "given twice"),
    (["--input", "x.ctd", "--format", "hdf5", "--cert-points", "16"],
     "generation options do not apply"),
    (["--table", "g1", "--dtype", "f16x"], "--dtype 'f16x'"),
    (["--table", "g1", "--dtype", "half"], "only available with --format exr"),
    (["--table", "g1", "--format", "exr", "--dtype", "f64"], "EXR stores f32 or half"),
    (["--table", "g1", "--format", "png"], "--format 'png'"),
    (["--table", "g1", "--threads", "-2"], "--threads '-2'"),
    (["--table", "all", "--method", "hp17"], "--method TABLE=NAME"),
    (["--table", "g1", "--method", "conv=hp17"], "not selected"),
    (["--info", "a.ctd", "--table", "g1"], "exclude each other"),
    (["--compare", "a.ctd"], "--compare needs two files"),
    (["--quiet=yes", "--table", "g1"], "takes no value"),
    (["--scene", "x.scene", "--table", "g1"], "drop --table"),
    (["--input", "x.ctd"], "--input needs --format"),
])
def test_usage_errors(tmp_path, args, needle):
    r = run(args, tmp_path, check=2)
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1, r.stderr          # one line
    assert r.stderr.startswith("ctdgen: ") and needle in r.stderr, r.stderr
    assert os.listdir(tmp_path) == []                   # nothing written


# ---- generation, --info, the recorded command --------------------------------

def test_generate_info_and_command(tmp_path):
    r = run(SMALL_RENORM + ["--threads", "2", "--quiet", "-o", "r.ctd"], tmp_path, check=0)
    assert r.stdout == "" and r.stderr == ""            # --quiet, and no tty: no bar
    r = run(["--info", "r.ctd"], tmp_path, check=0)
    size = os.path.getsize(tmp_path / "r.ctd")
    assert "file r.ctd: %d bytes" % size in r.stdout
    block, meta = info_meta(r.stdout, "renorm")
    assert re.search(r"axis 0 sin_theta\s+unit \S+\s+n 5\s+nodes \[0, 1\]", block)
    assert re.search(r"axis 1 b\s+unit \S+\s+n 6 ", block)
    assert re.search(r"axis 2 c\s+unit \S+\s+n 4 ", block)
    assert "warp" in block and "clamp" in block
    assert re.search(r"channel 0 sigma_rel2\s+values \[", block)
    # The exact command, minus the options that cannot change the bytes.
    assert meta["command"] == ("ctdgen --table renorm --range compact --axis sin_theta:n=5 "
                               "--axis b:n=6 --axis c:n=4 -o r.ctd")
    assert "error.max_abs.sigma_rel2" in meta
    assert meta["range"] == "compact"


def test_summary_on_stderr_without_quiet(tmp_path):
    r = run(SMALL_RENORM + ["-o", "r.ctd"], tmp_path, check=0)
    assert r.stdout == ""
    assert "renorm 5x6x4" in r.stderr and "max error sigma_rel2" in r.stderr
    assert "\r" not in r.stderr                          # stderr is not a terminal here


def test_quoting_in_command(tmp_path):
    run(SMALL_RENORM + ["-q", "-o", "my file.ctd"], tmp_path, check=0)
    _, meta = info_meta(run(["--info", "my file.ctd"], tmp_path, check=0).stdout, "renorm")
    assert meta["command"].endswith("-o 'my file.ctd'")


def test_default_output_name(tmp_path):
    run(SMALL_RENORM + ["-q"], tmp_path, check=0)
    assert os.listdir(tmp_path) == ["ctd-renorm-compact.ctd"]


def test_same_bytes_any_threads(tmp_path):
    outs = []
    for th in ["1", "2", "3", "0"]:
        d = tmp_path / ("t" + th)
        d.mkdir()
        run(SMALL_RENORM + ["-q", "--threads", th, "-o", "out.ctd"], d, check=0)
        outs.append((d / "out.ctd").read_bytes())
    assert all(o == outs[0] for o in outs)


def test_f32_dtype(tmp_path):
    run(SMALL_RENORM + ["-q", "--dtype", "f32", "-o", "a.ctd"], tmp_path, check=0)
    block, _ = info_meta(run(["--info", "a.ctd"], tmp_path, check=0).stdout, "renorm")
    assert ", f32, 120 values (480 bytes" in block


def test_info_bad_files(tmp_path):
    r = run(["--info", "missing.ctd"], tmp_path, check=1)
    assert r.stderr.startswith("ctdgen: missing.ctd: ") and r.stdout == ""
    (tmp_path / "junk.ctd").write_bytes(b"this is not a table file at all" * 4)
    r = run(["--info", "junk.ctd"], tmp_path, check=1)
    assert r.stderr.startswith("ctdgen: junk.ctd: ") and "(" in r.stderr   # with detail
    run(SMALL_RENORM + ["-q", "-o", "good.ctd"], tmp_path, check=0)
    data = (tmp_path / "good.ctd").read_bytes()
    (tmp_path / "cut.ctd").write_bytes(data[: len(data) // 2])
    r = run(["--info", "cut.ctd"], tmp_path, check=1)
    assert "cut.ctd" in r.stderr and r.stderr.count("\n") == 1


def test_failures_write_nothing(tmp_path):
    # A directory that does not exist: exit 1, no file, no temporary left.
    r = run(SMALL_RENORM + ["-q", "-o", "nodir/x.ctd"], tmp_path, check=1)
    assert r.stderr.startswith("ctdgen: ")
    assert os.listdir(tmp_path) == []
    # An override the generator must refuse (sin_theta beyond 1).
    r = run(SMALL_RENORM + ["-q", "--axis", "sin_theta:lo=0,hi=2", "-o", "x.ctd"], tmp_path,
            check=1)
    assert "renorm" in r.stderr
    assert os.listdir(tmp_path) == []


def test_dry_run_writes_nothing(tmp_path):
    r = run(SMALL_RENORM + ["--dry-run", "-o", "x.ctd"], tmp_path, check=0)
    assert "dry run" in r.stdout
    assert re.search(r"axis sin_theta .* n 5", r.stdout)
    assert re.search(r"120 nodes x 1 channel: .* MB on disk \(960 bytes of values\)", r.stdout)
    assert os.listdir(tmp_path) == []
    # It checks what the real run checks before generating: the output directory.
    r = run(SMALL_RENORM + ["--dry-run", "-o", "nodir/x.ctd"], tmp_path, check=1)
    assert "cannot create a file in directory 'nodir'" in r.stderr and r.stdout == ""
    # The HP17 grid is published: its counts are known without generating it.
    r = run(["--table", "renorm", "--range", "hp17", "--dry-run"], tmp_path, check=0)
    assert "1000000 nodes x 1 channel: 8 MB on disk" in r.stdout
    assert os.listdir(tmp_path) == []


def dry_tables(text):
    """{table: ({axis: (lo, hi, warp, n)}, channels, bytes)} of --dry-run output."""
    out = {}
    for block in text.split("\ntable ")[1:]:
        name = block.split(":", 1)[0].split()[0]
        axes = {m.group(1): (float(m.group(2)), float(m.group(3)), m.group(4), int(m.group(5)))
                for m in re.finditer(r"axis (\S+)\s+\[(\S+), (\S+)\] warp (\S+)\s+n (\d+)", block)}
        m = re.search(r"(\d+) nodes x (\d+) channels?: \S+ MB on disk \((\d+) bytes of values\)",
                      block)
        assert m, block
        nodes = 1
        for a in axes.values():
            nodes *= a[3]
        assert int(m.group(1)) == nodes
        out[name] = (axes, int(m.group(2)), int(m.group(3)))
    return out


def info_tables(text):
    """The same from --info of the generated file (the axis range is the clamp range)."""
    out = {}
    for block in text.split("\ntable ")[1:]:
        m = re.match(r"(\S+): rank \d+, (\d+) channels?, \S+, \d+ values \((\d+) bytes", block)
        assert m, block
        axes = {a.group(1): (float(a.group(4)), float(a.group(5)), a.group(3), int(a.group(2)))
                for a in re.finditer(r"axis \d+ (\S+)\s+unit \S+\s+n (\d+)\s+nodes \[[^]]*\]"
                                     r"\s+warp (\S+)\s+clamp \[(\S+), (\S+)\]", block)}
        out[m.group(1)] = (axes, int(m.group(2)), int(m.group(3)))
    return out


@pytest.mark.parametrize("args", [
    SMALL_RENORM,                                                      # overrides set the grid
    SMALL_RENORM + ["--dtype", "f32"],
    ["--table", "g1,renorm", "--range", "compact"],                    # the presets, one file
    ["--table", "g1", "--axis", "p:lo=0.5,hi=2,n=5", "--axis", "t:hi=10,n=9,warp=log:1",
     "--format", "header"],                                            # ranges, warps, f32
    # a scene: renorm sized by the scene rule, conv's p with its pad nodes
    ["--scene", os.path.join(REPO, "docs", "example.scene"), "--axis", "conv.p:n=4",
     "--axis", "beta:n=2", "--axis", "conv.c:n=2", "--axis", "u:n=2", "--axis", "g1.p:n=3",
     "--axis", "t:n=5"],
])
def test_dry_run_matches_real(tmp_path, args):
    """--dry-run computes no value (a plan-only generation) yet prints the
    shapes and byte sizes of the real run's tables."""
    dry = dry_tables(run(args + ["--dry-run", "-o", "x.ctd"], tmp_path, check=0).stdout)
    assert os.listdir(tmp_path) == []
    real = args + ["-q", "-o", "x.ctd"]
    if "header" in args:                # a header stores f32: its ctd twin, to read back
        real = [a for a in args if a not in ("--format", "header")] + ["-q", "--dtype", "f32",
                                                                         "-o", "x.ctd"]
    run(real, tmp_path, check=0)
    got = info_tables(run(["--info", "x.ctd"], tmp_path, check=0).stdout)
    assert sorted(got) == sorted(dry)
    for t, (axes, nch, nbytes) in dry.items():
        raxes, rnch, rbytes = got[t]
        assert (nch, nbytes) == (rnch, rbytes), t
        assert list(axes) == list(raxes), t
        for name, (lo, hi, w, n) in axes.items():
            rlo, rhi, rw, rn = raxes[name]
            assert (w, n) == (rw, rn), (t, name)
            assert (lo, hi) == pytest.approx((rlo, rhi), rel=1e-5), (t, name)


# ---- --compare ----------------------------------------------------------------------

def parse_compare(text):
    out = {}
    for m in re.finditer(r"channel (\S+)\s+max \|A-B\| (\S+)\s+rms (\S+)\s+max at \(([^)]*)\) "
                         r"A=(\S+) B=(\S+)", text):
        out[m.group(1)] = (float(m.group(2)), float(m.group(3)), m.group(4),
                           float(m.group(5)), float(m.group(6)))
    return out


def test_compare_identical_and_f32(tmp_path):
    run(SMALL_RENORM + ["-q", "-o", "a.ctd"], tmp_path, check=0)
    run(SMALL_RENORM + ["-q", "--dtype", "f32", "-o", "b.ctd"], tmp_path, check=0)
    r = run(["--compare", "a.ctd", "a.ctd"], tmp_path, check=0)
    assert "same grid" in r.stdout
    assert parse_compare(r.stdout)["sigma_rel2"][:2] == (0.0, 0.0)
    # f64 against its own rounding to f32: the largest difference is below
    # half an f32 ulp of the largest value (<= 1, so < 2^-24), and not zero.
    r = run(["--compare", "a.ctd", "b.ctd"], tmp_path, check=0)
    mx, rms, where, va, vb = parse_compare(r.stdout)["sigma_rel2"]
    assert 0.0 < mx <= 2.0 ** -24 and 0.0 < rms <= mx
    assert abs(abs(va - vb) - mx) <= 1e-3 * mx           # A and B at the reported point
    assert "sin_theta=" in where and "b=" in where and "c=" in where


def test_compare_different_grids(tmp_path):
    """B on a finer grid evaluated at A's nodes: A's nodes are not all nodes of B,
    and the report says so; at nodes B shares with A (the axis ends) values agree."""
    run(SMALL_RENORM + ["-q", "-o", "a.ctd"], tmp_path, check=0)
    run(["-q", "--table", "renorm", "--range", "compact", "--axis", "sin_theta:n=9",
         "--axis", "b:n=11", "--axis", "c:n=7", "-o", "b.ctd"], tmp_path, check=0)
    r = run(["--compare", "a.ctd", "b.ctd"], tmp_path, check=0)
    assert "grids differ, B evaluated at A's 120 nodes" in r.stdout
    mx, rms, where, va, vb = parse_compare(r.stdout)["sigma_rel2"]
    assert mx > 0 and rms > 0 and abs(abs(va - vb) - mx) <= 1e-9 + 1e-6 * mx
    # Interpolation error of a coarse table is far below the value range (0..1).
    assert mx < 0.5


def test_compare_missing_tables(tmp_path):
    run(SMALL_RENORM + ["-q", "-o", "a.ctd"], tmp_path, check=0)
    (tmp_path / "bad.ctd").write_bytes(b"\0" * 100)
    r = run(["--compare", "a.ctd", "bad.ctd"], tmp_path, check=1)
    assert "bad.ctd" in r.stderr


# ---- --scene ------------------------------------------------------------------------

def test_scene_bad_file(tmp_path):
    (tmp_path / "bad.scene").write_text("[scene]\nwavelengths = 0.6\n\n[material m]\n"
                                        "beta = 0.1\np = 9\n")
    r = run(["--scene", "bad.scene"], tmp_path, check=1)
    assert r.stderr.startswith("ctdgen: bad.scene:6: field 'p': ")
    assert sorted(os.listdir(tmp_path)) == ["bad.scene"]
    r = run(["--scene", "nope.scene"], tmp_path, check=1)
    assert "nope.scene" in r.stderr


def dry_axes(text, table):
    """{axis: (lo, hi, n)} of one table in --dry-run output."""
    block = text.split("\ntable %s" % table, 1)[1].split("\ntable ", 1)[0]
    out = {}
    for m in re.finditer(r"axis (\S+)\s+\[(\S+), (\S+)\] warp (\S+)\s+n (\d+)", block):
        out[m.group(1)] = (float(m.group(2)), float(m.group(3)), m.group(4), int(m.group(5)))
    return out


def warp(name, x):
    kind, _, a = name.partition(":")
    a = float(a) if a else 0.0
    return {"linear": lambda: x, "log": lambda: math.log(x + a),
            "reciprocal": lambda: -1.0 / (x + a), "pow": lambda: x ** a,
            "rational": lambda: 1.0 if math.isinf(x) else x / (x + a)}[kind]()


def test_scene_example_dry_run(tmp_path):
    scene = os.path.join(REPO, "docs", "example.scene")
    # g1 and conv are sized explicitly to keep the probes tiny (conv nodes
    # are expensive); renorm is sized by the scene rule.
    r = run(["--scene", scene, "--dry-run", "--axis", "conv.p:n=2", "--axis", "beta:n=2",
             "--axis", "conv.c:n=2", "--axis", "u:n=2", "--axis", "g1.p:n=3",
             "--axis", "t:n=5"], tmp_path, check=0)
    assert "tables: g1 renorm conv" in r.stderr
    g1, rn, cv = (dry_axes(r.stdout, t) for t in ("g1", "renorm", "conv"))
    # The derived box (PHYSICS.md; docs/scene.md): p over all materials for g1,
    # B = b/lambda from min b / max lambda to max b / min lambda, u in [0, max B].
    assert g1["p"][:2] == (0.4, 1.6)
    assert g1["t"][0] == 0.0 and math.isinf(g1["t"][1])
    assert rn["sin_theta"][:2] == (0.0, 1.0)
    assert rn["b"][:2] == pytest.approx((0.5 / 0.645, 1.4 / 0.444), rel=1e-5)
    assert rn["c"][:2] == (2.2, 2.8)
    assert cv["p"][:2] == (1.0, 1.6) and cv["beta"][:2] == (0.05, 0.16)
    assert cv["c"][:2] == (2.2, 2.8)
    assert cv["u"][:2] == pytest.approx((0.0, 1.4 / 0.444), rel=1e-5)
    assert cv["u"][3] == 2
    # Scene sizing keeps the preset's node spacing in the warped coordinate:
    # n = ceil(f (N - 1)) + 1 with f the fraction of the warped range used.
    full = dry_axes(run(["--table", "renorm", "--dry-run"], tmp_path, check=0).stdout, "renorm")
    exact = {"b": (0.5 / 0.645, 1.4 / 0.444), "c": (2.2, 2.8)}
    for name in ("b", "c"):
        _, _, w, n = rn[name]
        LO, HI, W, N = full[name]
        assert w == W
        lo, hi = exact[name]
        f = (warp(w, hi) - warp(w, lo)) / (warp(w, HI) - warp(w, LO))
        assert n == math.ceil(f * (N - 1) - 1e-9) + 1, (name, n, f, N)
        assert n < N
    assert rn["sin_theta"][3] == full["sin_theta"][3]      # the whole axis: same count
    assert os.listdir(tmp_path) == []


def test_scene_without_diffraction_makes_only_g1(tmp_path):
    (tmp_path / "plain.scene").write_text(
        "[material a]\nbeta = 0.2\np = 0.8 .. 1.2\nsigma_s = 0\nalbedo = 0.5\n")
    r = run(["--scene", "plain.scene", "--dry-run"], tmp_path, check=0)
    assert "tables: g1\n" in r.stderr
    assert "table renorm" not in r.stdout and "table conv" not in r.stdout


def test_scene_generation_single_value(tmp_path):
    """One material, no diffraction: only g1 is written; its single p becomes
    the 2-node interval [p, p (1 + 1e-6)] because g1 needs two nodes."""
    (tmp_path / "one.scene").write_text(
        "[material a]\nbeta = 0.2\np = 1.5\nsigma_s = 0\nalbedo = 0.5\n")
    r = run(["--scene", "one.scene", "--axis", "t:n=5"], tmp_path, check=0)
    assert "widened" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["ctd-scene-one.ctd", "one.scene"]
    info = run(["--info", "ctd-scene-one.ctd"], tmp_path, check=0).stdout
    assert "1 table\n" in info and "\ntable g1:" in info
    block, meta = info_meta(info, "g1")
    assert re.search(r"axis 0 p\s+unit \S+\s+n 2\s+nodes \[1\.5, 1\.5000015\]", block)
    assert meta["scene"] == "one.scene"
    assert meta["command"] == "ctdgen --scene one.scene --axis t:n=5"


def test_tol_is_met_and_recorded(tmp_path):
    """--tol reaches the generator: the recorded measured error meets it."""
    tol = 0.02
    run(["-q", "--table", "renorm", "--range", "compact", "--tol", str(tol), "-o", "t.ctd"],
        tmp_path, check=0)
    _, meta = info_meta(run(["--info", "t.ctd"], tmp_path, check=0).stdout, "renorm")
    assert 0.0 < float(meta["error.max_abs.sigma_rel2"]) <= tol
    assert "--tol 0.02" in meta["command"]


def test_cert_points_recorded(tmp_path):
    """--cert-points reaches the generators: error.points is the count used (conv exactly
    N, renorm at most N cells), the command records it, the threads change no byte, and the
    values are those of the preset certificate's table."""
    outs = []
    for th in ["1", "2"]:
        d = tmp_path / ("t" + th)
        d.mkdir()
        run(SMALL_CONV + ["-q", "--cert-points", "20", "--threads", th, "-o", "c.ctd"], d,
            check=0)
        outs.append((d / "c.ctd").read_bytes())
    assert outs[0] == outs[1]
    _, meta = info_meta(run(["--info", "t1/c.ctd"], tmp_path, check=0).stdout, "conv")
    assert meta["error.points"] == "20" and "at 20 points" in meta["error.method"]
    assert "--cert-points 20" in meta["command"]
    med, p99, mx = (float(meta["error.lobe_rel." + k]) for k in ("median", "p99", "max"))
    assert 0.0 <= med <= p99 <= mx and math.isfinite(mx)
    # The preset certificate of this 16-node grid has 32 points, the first 20 of which are
    # the ones above: its maximum is no smaller.  The values are the same.
    run(SMALL_CONV + ["-q", "-o", "p.ctd"], tmp_path, check=0)
    _, pmeta = info_meta(run(["--info", "p.ctd"], tmp_path, check=0).stdout, "conv")
    assert pmeta["error.points"] == "32" and float(pmeta["error.lobe_rel.max"]) >= mx
    diffs = parse_compare(run(["--compare", "t1/c.ctd", "p.ctd"], tmp_path, check=0).stdout)
    assert sorted(diffs) == ["resid", "scale", "uprime"]
    assert all(d[:2] == (0.0, 0.0) for d in diffs.values())
    # renorm: 16 of its 60 cells
    run(SMALL_RENORM + ["-q", "--cert-points", "16", "-o", "r.ctd"], tmp_path, check=0)
    _, rmeta = info_meta(run(["--info", "r.ctd"], tmp_path, check=0).stdout, "renorm")
    assert rmeta["error.points"] == "16"
    assert 0.0 < float(rmeta["error.max_abs.sigma_rel2"]) < 1.0


def _run_with_tty_stderr(args, cwd):
    import pty
    master, slave = pty.openpty()
    p = subprocess.Popen([CTDGEN] + args, cwd=cwd, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:          # EIO once the child has closed the pty
            break
        if not data:
            break
        chunks.append(data)
    p.wait()
    os.close(master)
    return p.returncode, b"".join(chunks).decode(errors="replace")


def test_progress_bar_only_on_a_terminal(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    rc, err = _run_with_tty_stderr(SMALL_RENORM + ["-o", "t.ctd"], tmp_path / "a")
    assert rc == 0
    assert "\r" in err and "renorm (1/1)" in err and "100%" in err and "left" in err
    rc, err = _run_with_tty_stderr(SMALL_RENORM + ["-q", "-o", "t.ctd"], tmp_path / "b")
    assert rc == 0 and err == ""
    # Neither the bar nor --quiet changes the bytes.
    assert (tmp_path / "a" / "t.ctd").read_bytes() == (tmp_path / "b" / "t.ctd").read_bytes()


def test_default_output_names_per_format(tmp_path):
    run(SMALL_RENORM + ["-q", "--format", "hdf5"], tmp_path, check=0)
    run(SMALL_RENORM + ["-q", "--format", "header"], tmp_path, check=0)
    run(SMALL_RENORM + ["-q", "--format", "exr"], tmp_path, check=0)
    assert sorted(os.listdir(tmp_path)) == ["ctd-renorm-compact.exr", "ctd-renorm-compact.h",
                                            "ctd-renorm-compact.h5"]
