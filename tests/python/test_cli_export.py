"""End-to-end tests of ctdgen's exports (--format exr, hdf5, header).

Every export is checked by a reader that shares no code with ctdgen:
  * EXR: `exrheader` (OpenEXR's own tool) for the attributes, and a small
    reader of ZIP-compressed scanline EXR written here from the OpenEXR file
    layout document (magic, attributes, offset tables, zlib + predictor +
    byte interleave) for the pixels;
  * HDF5: h5py and h5dump;
  * C header: compiled by the system C and C++ compilers, its arrays printed;
and compared with the table values as libctd itself loads them from the
.ctd file (a tiny C program linked with libctd dumps them).
"""
import math
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
import ctdread as cr  # noqa: E402  (the spec-only reader and writer)
CTDGEN = os.environ.get("CTDGEN", os.path.join(REPO, "build", "ctdgen"))
CTD_LIB = os.environ.get("CTD_LIB", os.path.join(REPO, "build", "libctd.so"))
CC = os.environ.get("CC", "cc")
CXX = os.environ.get("CXX", "c++")

# A small renorm table (rank 3) that generates in well under a second.
SMALL_RENORM = ["--table", "renorm", "--range", "compact",
                "--axis", "sin_theta:n=5", "--axis", "b:n=6", "--axis", "c:n=4"]
# A small conv table (rank 4) and g1 (rank 2, t axis up to +inf).
SMALL_CONV = ["--axis", "conv.p:n=2", "--axis", "beta:n=3", "--axis", "conv.c:n=2",
              "--axis", "u:n=3"]
SMALL_G1 = ["--axis", "g1.p:n=4", "--axis", "t:n=9"]


def run(args, cwd, check=True):
    r = subprocess.run([CTDGEN] + args, cwd=cwd, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError("ctdgen %s failed (%d): %s" % (args, r.returncode, r.stderr))
    return r


# ---- reference values straight from libctd ---------------------------------

DUMP_C = r"""
#include <stdio.h>
#include "ctd.h"
/* Prints every table of a ctd file: id, rank, node counts, channels, nodes
 * and values (%.17g), one item per line. */
int main(int argc, char **argv)
{
    ctd_file *f = ctd_file_new();
    size_t k, i;
    int d;
    if (argc != 2 || f == NULL || ctd_file_read(f, argv[1]) != CTD_OK)
        return 1;
    for (k = 0; k < ctd_file_count(f); k++) {
        const ctd_table *t = ctd_file_at(f, k);
        printf("table %s %d %d\n", ctd_table_id(t), ctd_table_rank(t), ctd_table_nchannels(t));
        for (d = 0; d < ctd_table_nchannels(t); d++)
            printf("channel %s %d\n", ctd_table_channel(t, d), ctd_table_encoding(t, d));
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis a;
            ctd_table_axis(t, d, &a);
            printf("axis %s %lu", a.name, (unsigned long)a.n);
            for (i = 0; i < a.n; i++)
                printf(" %.17g", a.nodes[i]);
            printf("\n");
            if (a.rel_n > 0) {
                printf("rel %s %d %lu", a.name, a.rel_axis, (unsigned long)a.rel_n);
                for (i = 0; i < a.rel_n; i++)
                    printf(" %.17g", a.rel_x[i]);
                for (i = 0; i < a.rel_n; i++)
                    printf(" %.17g", a.rel_y[i]);
                printf("\n");
            }
        }
        printf("values %lu", (unsigned long)ctd_table_value_count(t));
        for (i = 0; i < ctd_table_value_count(t); i++) {
            double v = 0.0;
            ctd_table_values_copy(t, i, 1, &v);
            printf(" %.17g", v);
        }
        printf("\n");
    }
    ctd_file_free(f);
    return 0;
}
"""


@pytest.fixture(scope="session")
def dumper(tmp_path_factory):
    d = tmp_path_factory.mktemp("dump")
    src = d / "dump.c"
    src.write_text(DUMP_C)
    exe = d / "dump"
    # Link the static library next to CTD_LIB (the shared one is named by its
    # soname libctd.so.0 at run time, which the build tree does not have).
    lib = os.path.join(os.path.dirname(os.path.abspath(CTD_LIB)), "libctd.a")
    subprocess.run([CC, "-std=c99", "-I", os.path.join(REPO, "src"), "-o", str(exe), str(src),
                    lib, "-lm", "-lpthread"], check=True)
    return str(exe)


def load_ref(dumper, path):
    """{id: {"axes": [(name, nodes)], "channels": [...], "values": ndarray}}"""
    out = subprocess.run([dumper, str(path)], capture_output=True, text=True, check=True).stdout
    tables, cur = {}, None
    for line in out.splitlines():
        w = line.split()
        if w[0] == "table":
            cur = {"axes": [], "channels": [], "rank": int(w[2]), "nch": int(w[3])}
            tables[w[1]] = cur
        elif w[0] == "channel":
            cur["channels"].append(w[1])
            cur.setdefault("enc", []).append(int(w[2]))
        elif w[0] == "axis":
            cur["axes"].append((w[1], np.array([float(x) for x in w[3:]])))
        elif w[0] == "rel":
            n = int(w[3])
            v = [float(x) for x in w[4:]]
            cur.setdefault("rel", {})[w[1]] = (int(w[2]), np.array(v[:n]), np.array(v[n:]))
        elif w[0] == "values":
            v = np.array([float(x) for x in w[2:]])
            shape = [len(n) for _, n in cur["axes"]] + [cur["nch"]]
            cur["stored"] = v.reshape(shape)
            # Channel values: decode the stored ones (ctd.h: log1m x = 1 - e^-v,
            # log x = e^v).
            x = cur["stored"].copy()
            for ch, enc in enumerate(cur["enc"]):
                if enc == 1:
                    x[..., ch] = -np.expm1(-x[..., ch])
                elif enc == 2:
                    x[..., ch] = np.exp(x[..., ch])
            cur["values"] = x
    return tables


# ---- an EXR reader written from the file layout specification --------------

def _cstr(buf, pos):
    end = buf.index(b"\0", pos)
    return buf[pos:end].decode(), end + 1


def _read_header(buf, pos):
    attrs = {}
    while buf[pos] != 0:
        name, pos = _cstr(buf, pos)
        typ, pos = _cstr(buf, pos)
        (size,) = struct.unpack_from("<i", buf, pos)
        pos += 4
        attrs[name] = (typ, buf[pos:pos + size])
        pos += size
    return attrs, pos + 1


def _chlist(raw):
    chans, pos = [], 0
    while raw[pos] != 0:
        name, pos = _cstr(raw, pos)
        ptype, _plin, xs, ys = struct.unpack_from("<iB3xii", raw, pos)
        pos += 16
        chans.append((name, ptype, xs, ys))
    return chans


def _unzip(data, expected):
    if len(data) == expected:        # stored uncompressed when that is smaller
        return data
    t = bytearray(zlib.decompress(data))
    assert len(t) == expected
    for i in range(1, len(t)):       # undo the predictor
        t[i] = (t[i - 1] + t[i] - 128) & 0xFF
    half = (len(t) + 1) // 2         # undo the byte interleave
    out = bytearray(len(t))
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return bytes(out)


def read_exr(path):
    """Returns [(attrs, {channel: 2-D array})] for every part."""
    buf = open(path, "rb").read()
    assert buf[:4] == b"\x76\x2f\x31\x01", "EXR magic"
    (ver,) = struct.unpack_from("<I", buf, 4)
    assert ver & 0xFF == 2
    multipart = bool(ver & 0x1000)
    assert not ver & 0x200 and not ver & 0x800, "scanline, not tiled or deep"
    pos, headers = 8, []
    while True:
        attrs, pos = _read_header(buf, pos)
        headers.append(attrs)
        if not multipart or buf[pos] == 0:
            break
    if multipart:
        pos += 1
    parts = []
    tables = []
    for attrs in headers:
        x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1])
        w, h = x1 - x0 + 1, y1 - y0 + 1
        comp = attrs["compression"][1][0]
        assert comp == 3, "ZIP compression (16 scanlines per block)"
        nchunks = (h + 15) // 16
        offs = struct.unpack_from("<%dQ" % nchunks, buf, pos)
        pos += 8 * nchunks
        tables.append((attrs, w, h, offs))
    for pi, (attrs, w, h, offs) in enumerate(tables):
        chans = _chlist(attrs["channels"][1])
        size = {1: 2, 2: 4}
        planes = {c[0]: np.zeros((h, w), dtype=np.float64) for c in chans}
        for off in offs:
            p = off
            if multipart:
                (part,) = struct.unpack_from("<i", buf, p)
                assert part == pi
                p += 4
            y, n = struct.unpack_from("<ii", buf, p)
            p += 8
            lines = min(16, h - (y - y0))
            expected = lines * w * sum(size[c[1]] for c in chans)
            raw = _unzip(buf[p:p + n], expected)
            q = 0
            for li in range(lines):
                for name, ptype, _, _ in chans:
                    dt = "<f2" if ptype == 1 else "<f4"
                    nb = size[ptype] * w
                    planes[name][y - y0 + li] = np.frombuffer(raw[q:q + nb], dtype=dt)
                    q += nb
        parts.append((attrs, planes))
    return parts


def exr_string(attrs, name):
    typ, raw = attrs[name]
    assert typ == "string"
    return raw.decode()


def atlas_xy(shape, idx):
    """The documented atlas position of node index tuple idx (docs/ctdgen.md)."""
    n = shape
    if len(n) == 1:
        return idx[0], 0
    if len(n) == 2:
        return idx[1], idx[0]
    if len(n) == 3:
        return idx[2], idx[0] * n[1] + idx[1]
    if len(n) == 4:
        return idx[1] * n[3] + idx[3], idx[0] * n[2] + idx[2]
    return idx[1] * n[4] + idx[4], (idx[0] * n[2] + idx[2]) * n[3] + idx[3]


# ---- fixtures ------------------------------------------------------------------

@pytest.fixture(scope="module")
def renorm_ctd(tmp_path_factory):
    d = tmp_path_factory.mktemp("renorm")
    run(["-q"] + SMALL_RENORM + ["-o", "r.ctd"], cwd=d)
    return d / "r.ctd"


@pytest.fixture(scope="module")
def all_ctd(tmp_path_factory):
    d = tmp_path_factory.mktemp("all")
    run(["-q", "--table", "all", "--range", "compact", "-o", "all.ctd"] + SMALL_CONV + SMALL_G1
        + ["--axis", "sin_theta:n=5", "--axis", "b:n=6", "--axis", "renorm.c:n=4",
           "--axis", "lobe.p:n=2", "--axis", "lobe.c:n=2", "--axis", "q:n=8"], cwd=d)
    return d / "all.ctd"


# ---- EXR -------------------------------------------------------------------------

def check_exr_values(parts, ref, dtype, rtol=0.0):
    assert sorted(exr_string(p[0], "ctd.id") for p in parts) == sorted(ref)
    for attrs, planes in parts:
        tid = exr_string(attrs, "ctd.id")
        t = ref[tid]
        assert exr_string(attrs, "ctd.axes") == ",".join(a for a, _ in t["axes"])
        assert exr_string(attrs, "ctd.channels") == ",".join(t["channels"])
        assert sorted(planes) == sorted(t["channels"])
        shape = t["values"].shape[:-1]
        # Every node is where the documented atlas formula says.
        for idx in np.ndindex(*shape):
            x, y = atlas_xy(shape, idx)
            for ci, ch in enumerate(t["channels"]):
                want = np.asarray(t["values"][idx + (ci,)]).astype(dtype)
                assert abs(planes[ch][y, x] - want) <= rtol * abs(want), (tid, ch, idx)
        # Relative axes carry their reference axis and knots.
        for d, (name, _) in enumerate(t["axes"]):
            rec = exr_string(attrs, "ctd.axis%d" % d)
            assert rec.startswith("name=%s " % name)
            if name in t.get("rel", {}):
                ref_axis, kx, ky = t["rel"][name]
                assert "relative_to=%s " % t["axes"][ref_axis][0] in rec
                got_x = [float(v) for v in rec.split(" rel_x=")[1].split(" ")[0].split(",")]
                assert got_x == list(kx)
        # Node positions are exact (%.17g) in the attributes.
        for name, nodes in t["axes"]:
            got = [float(s) for s in exr_string(attrs, "ctd.nodes." + name).split(",")]
            assert got == list(nodes)


def test_exr_rank3_f32(renorm_ctd, dumper, tmp_path):
    run(["-q", "--input", str(renorm_ctd), "--format", "exr", "-o", "r.exr"], cwd=tmp_path)
    ref = load_ref(dumper, renorm_ctd)
    parts = read_exr(tmp_path / "r.exr")
    assert len(parts) == 1
    check_exr_values(parts, ref, np.float32)
    attrs = parts[0][0]
    assert "top" in exr_string(attrs, "ctd.row_origin")
    assert exr_string(attrs, "ctd.atlas").startswith("x = i2, y = i0*6 + i1")
    assert exr_string(attrs, "ctd.meta.range") == "compact"
    assert "--axis" in exr_string(attrs, "ctd.meta.command")
    # OpenEXR's own tool reads it and sees the same things.
    h = subprocess.run(["exrheader", str(tmp_path / "r.exr")], capture_output=True,
                       text=True, check=True).stdout
    assert "sigma_rel2, 32-bit floating-point" in h
    assert "compression (type compression): zip" in h
    assert 'ctd.axes (type string): "sin_theta,b,c"' in h
    assert "dataWindow (type box2i): (0 0) - (3 29)" in h   # 4 wide, 5*6 high
    assert not [f for f in os.listdir(tmp_path) if ".tmp." in f]


IMF_READER = r"""
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <cstdio>
#include <vector>
// OpenEXR's own C++ reader: prints every pixel of one channel as float.
int main(int argc, char **argv)
{
    if (argc != 3)
        return 2;
    Imf::InputFile f(argv[1]);
    Imath::Box2i dw = f.header().dataWindow();
    int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    std::vector<float> px((size_t)w * h);
    Imf::FrameBuffer fb;
    fb.insert(argv[2], Imf::Slice(Imf::FLOAT, (char *)px.data(), sizeof(float), sizeof(float) * w));
    f.setFrameBuffer(fb);
    f.readPixels(dw.min.y, dw.max.y);
    std::printf("%d %d\n", w, h);
    for (size_t i = 0; i < px.size(); i++)
        std::printf("%.9g\n", px[i]);
    return 0;
}
"""


def imf_read(tmp_path, path, channel):
    exe = tmp_path / "imf_read"
    if not exe.exists():
        (tmp_path / "imf_read.cpp").write_text(IMF_READER)
        subprocess.run([CXX, "-std=c++11", "-I/usr/include/OpenEXR", "-I/usr/include/Imath",
                        "-o", str(exe), str(tmp_path / "imf_read.cpp"), "-lOpenEXR", "-lImath"],
                       check=True)
    out = subprocess.run([str(exe), str(path), channel], capture_output=True, text=True,
                         check=True).stdout.split()
    w, h = int(out[0]), int(out[1])
    # %.9g round-trips binary32: parse back to float32, then widen exactly
    px = np.array([float(x) for x in out[2:]], dtype=np.float32)
    return px.astype(np.float64).reshape(h, w)


def test_exr_half(renorm_ctd, dumper, tmp_path):
    run(["-q", "--input", str(renorm_ctd), "--format", "exr", "--dtype", "half",
         "-o", "h.exr"], cwd=tmp_path)
    parts = read_exr(tmp_path / "h.exr")
    check_exr_values(parts, load_ref(dumper, renorm_ctd), np.float16)
    # OpenEXR's own library sees the same pixels (this once caught OpenEXRCore
    # 3.1 storing the ZIP-transformed bytes of an incompressible chunk).
    assert np.array_equal(imf_read(tmp_path, tmp_path / "h.exr", "sigma_rel2"),
                          parts[0][1]["sigma_rel2"])
    h = subprocess.run(["exrheader", str(tmp_path / "h.exr")], capture_output=True,
                       text=True, check=True).stdout
    assert "sigma_rel2, 16-bit floating-point" in h


def test_exr_multipart_all_ranks(all_ctd, dumper, tmp_path):
    run(["-q", "--input", str(all_ctd), "--format", "exr", "-o", "all.exr"], cwd=tmp_path)
    ref = load_ref(dumper, all_ctd)
    assert sorted(ref) == ["conv", "g1", "lobe", "renorm"]
    parts = read_exr(tmp_path / "all.exr")
    assert len(parts) == 4
    check_exr_values(parts, ref, np.float32)
    conv = [a for a, _ in parts if exr_string(a, "ctd.id") == "conv"][0]
    n = [len(x) for _, x in ref["conv"]["axes"]]
    assert exr_string(conv, "ctd.atlas").startswith(
        "x = i1*%d + i3, y = i0*%d + i2" % (n[3], n[2]))
    h = subprocess.run(["exrheader", str(tmp_path / "all.exr")], capture_output=True,
                       text=True, check=True).stdout
    assert "uprime, 32-bit floating-point" in h
    assert 'name (type string): "g1"' in h and 'name (type string): "conv"' in h


@pytest.fixture(scope="module")
def rank5_ctd(tmp_path_factory):
    """A rank-5 f32 file (format 1.2) written by the spec-only writer
    tests/tools/ctdread.py: four parameter axes and a mesh coordinate, two
    channels (one log-encoded), random values."""
    A = cr.Axis
    axes = [A("p", "1", cr.RECIPROCAL, 0.0, [0.2, 0.5, 5.0], cubic=False),
            A("beta", "1", cr.LOG, 0.0, [0.002, 0.02, 0.1, 0.5], cubic=True),
            A("c", "1", cr.LOG, -0.9, [1.01, 3.0]),
            A("u", "1", cr.LOG, 0.5, [0.0, 1.0, 10.0, 100.0], cubic=True),
            A("q", "1", cr.LINEAR, 0.0, [0.0, 0.25, 0.5, 0.75, 1.0], cubic=True)]
    rng = random.Random(5)
    n = 2 * 3 * 4 * 2 * 4 * 5
    vals = [struct.unpack("<f", struct.pack("<f", rng.uniform(-3, 3)))[0] for _ in range(n)]
    t = cr.Table("lobe", cr.F32, axes, ["lnc", "w"], vals, [("command", "test")],
                 [cr.ENC_LOG, cr.ENC_IDENTITY])
    path = tmp_path_factory.mktemp("rank5") / "r5.ctd"
    data = cr.encode(cr.CtdFile([t]))
    assert data[10] == 2  # format 1.2
    path.write_bytes(data)
    return path


def test_rank5_exports(rank5_ctd, dumper, tmp_path):
    """A rank-5 table: the EXR atlas of the documented formula (n0 n2 rows x
    n1 columns of n3 x n4 tiles) and the HDF5 dataset of its shape, values as
    libctd reads them."""
    ref = load_ref(dumper, rank5_ctd)
    assert ref["lobe"]["rank"] == 5
    run(["-q", "--input", str(rank5_ctd), "--format", "exr", "-o", "r5.exr"], cwd=tmp_path)
    parts = read_exr(tmp_path / "r5.exr")
    check_exr_values(parts, ref, np.float32)
    n = [len(x) for _, x in ref["lobe"]["axes"]]
    assert exr_string(parts[0][0], "ctd.atlas").startswith(
        "x = i1*%d + i4, y = (i0*%d + i2)*%d + i3" % (n[4], n[2], n[3]))
    h5py = pytest.importorskip("h5py")
    run(["-q", "--input", str(rank5_ctd), "--format", "hdf5", "-o", "r5.h5"], cwd=tmp_path)
    with h5py.File(tmp_path / "r5.h5", "r") as f:
        v = f["lobe"]["values"]
        assert v.shape == ref["lobe"]["values"].shape == tuple(n) + (2,)
        assert v.dtype == np.float32  # as stored
        assert np.array_equal(v[()], ref["lobe"]["values"].astype(np.float32))


def test_exr_generated_directly_matches_conversion(tmp_path):
    """Generating with --format exr and converting a generated f32 .ctd give the
    same pixels."""
    run(["-q"] + SMALL_RENORM + ["--format", "exr", "-o", "a.exr"], cwd=tmp_path)
    run(["-q"] + SMALL_RENORM + ["--dtype", "f32", "-o", "a.ctd"], cwd=tmp_path)
    run(["-q", "--input", "a.ctd", "--format", "exr", "-o", "b.exr"], cwd=tmp_path)
    pa, pb = read_exr(tmp_path / "a.exr"), read_exr(tmp_path / "b.exr")
    for ch in pa[0][1]:
        assert np.array_equal(pa[0][1][ch], pb[0][1][ch])


# ---- HDF5 ------------------------------------------------------------------------

def test_hdf5(all_ctd, dumper, tmp_path):
    h5py = pytest.importorskip("h5py")
    run(["-q", "--input", str(all_ctd), "--format", "hdf5", "-o", "all.h5"], cwd=tmp_path)
    ref = load_ref(dumper, all_ctd)
    path = tmp_path / "all.h5"
    # Superblock version 0: what HDF5 1.8 (and older) readers expect.
    raw = open(path, "rb").read(9)
    assert raw[:8] == b"\x89HDF\r\n\x1a\n" and raw[8] == 0
    with h5py.File(path, "r") as f:
        assert sorted(f.keys()) == sorted(ref)
        assert list(f.attrs["tables"]) == list(ref)
        for tid, t in ref.items():
            g = f[tid]
            names = [a for a, _ in t["axes"]]
            assert list(g.attrs["axes"]) == names
            assert list(g.attrs["channels"]) == t["channels"]
            v = g["values"]
            assert v.shape == t["values"].shape
            assert v.dtype == np.float64
            # The reference decodes with numpy's expm1/exp, the exporter with
            # libm's: the two may differ in the last bit (SIMD kernels).
            np.testing.assert_array_max_ulp(v[()], t["values"], maxulp=2)
            for d, (name, nodes) in enumerate(t["axes"]):
                ax = g["axes"][name]
                assert np.array_equal(ax[()], nodes)
                # attached as the dimension scale of dimension d
                assert v.dims[d][0].name == "/%s/axes/%s" % (tid, name)
                assert ax.attrs["warp"] in ("linear", "log", "reciprocal", "rational",
                                            "expinvpow", "pow", "log1psq", "neglog")
                assert ax.attrs["interp"] in ("linear", "cubic")
                assert "unit" in ax.attrs
            for name, (ref_axis, kx, ky) in t.get("rel", {}).items():
                ax = g["axes"][name]
                assert ax.attrs["relative_to"] == t["axes"][ref_axis][0]
                assert np.array_equal(g[ax.attrs["knots"]]["x"][()], kx)
                assert np.array_equal(g[ax.attrs["knots"]]["y"][()], ky)
            assert g.attrs["range"] == "compact"
            assert "command" in g.attrs
            assert any(k.startswith("error.max_abs." if tid != "lobe" else "error.lobe_rel.")
                       for k in g.attrs)
    # h5dump (the HDF5 tools) reads it too.
    out = subprocess.run(["h5dump", "-H", str(path)], capture_output=True, text=True, check=True)
    assert 'DATASET "values"' in out.stdout


def test_hdf5_f32_and_deterministic(renorm_ctd, dumper, tmp_path):
    h5py = pytest.importorskip("h5py")
    run(["-q", "--input", str(renorm_ctd), "--format", "hdf5", "--dtype", "f32", "-o", "a.h5"],
        cwd=tmp_path)
    run(["-q", "--input", str(renorm_ctd), "--format", "hdf5", "--dtype", "f32", "-o", "b.h5"],
        cwd=tmp_path)
    ref = load_ref(dumper, renorm_ctd)
    with h5py.File(tmp_path / "a.h5", "r") as f:
        v = f["renorm"]["values"]
        assert v.dtype == np.float32
        assert np.array_equal(v[()], ref["renorm"]["values"].astype(np.float32))
    # No time stamps: same tables, same bytes (up to the recorded output name).
    a = open(tmp_path / "a.h5", "rb").read()
    b = open(tmp_path / "b.h5", "rb").read()
    assert len(a) == len(b)
    assert a.replace(b"a.h5", b"b.h5") == b


# ---- C header --------------------------------------------------------------------

HEADER_MAIN = r"""
#include <stdio.h>
#include "%s"
int main(void)
{
    size_t i;
    for (i = 0; i < CTD_%s_NVALUES; i++)
        printf("%%.17g\n", (double)ctd_%s_values[i]);
    for (i = 0; i < CTD_%s_N_%s; i++)
        printf("%%.17g\n", ctd_%s_%s_nodes[i]);
    return 0;
}
"""


@pytest.mark.parametrize("dtype", ["f32", "f64"])
def test_header(all_ctd, dumper, tmp_path, dtype):
    run(["-q", "--input", str(all_ctd), "--format", "header", "--dtype", dtype, "-o",
         "tables.h"], cwd=tmp_path)
    text = (tmp_path / "tables.h").read_text()
    assert "DO NOT EDIT" in text
    assert "ctdgen --input" in text
    ref = load_ref(dumper, all_ctd)
    for tid, axis in [("g1", "t"), ("conv", "u"), ("renorm", "b")]:
        main = tmp_path / ("m_%s.c" % tid)
        main.write_text(HEADER_MAIN % ("tables.h", tid.upper(), tid, tid.upper(), axis.upper(),
                                       tid, axis))
        exe = tmp_path / ("m_%s" % tid)
        subprocess.run([CC, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                        "-Wno-unused-const-variable", "-Wno-unused-variable",
                        "-o", str(exe), str(main), "-lm"], cwd=tmp_path, check=True)
        out = [float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True,
                                                check=True).stdout.split()]
        vals = ref[tid]["values"].ravel()
        nodes = dict(ref[tid]["axes"])[axis]
        want = vals.astype(np.float32).astype(np.float64) if dtype == "f32" else vals
        # numpy's and libm's expm1 may differ in the last bit (see test_hdf5).
        np.testing.assert_array_max_ulp(np.array(out[:len(vals)]), want, maxulp=2)
        assert out[len(vals):] == list(nodes)
        for name, (_, kx, _) in ref[tid].get("rel", {}).items():
            assert "ctd_%s_%s_rel_x[%d]" % (tid, name, len(kx)) in text
    # ... and as C++.
    cpp = tmp_path / "m.cpp"
    cpp.write_text('#include "tables.h"\nint main() { return ctd_g1_values[0] < 0; }\n')
    if shutil.which(CXX):
        subprocess.run([CXX, "-std=c++11", "-Wall", "-Werror", "-Wno-unused-variable",
                        "-o", str(tmp_path / "mcpp"), str(cpp)], cwd=tmp_path, check=True)


def test_g1_inf_node_in_exports(all_ctd, tmp_path):
    """t runs to +inf: written as inf / HUGE_VAL, never as a bogus number."""
    run(["-q", "--input", str(all_ctd), "--format", "header", "-o", "t.h"], cwd=tmp_path)
    text = (tmp_path / "t.h").read_text()
    if "HUGE_VAL" in text:
        assert "#include <math.h>" in text
    run(["-q", "--input", str(all_ctd), "--format", "exr", "-o", "t.exr"], cwd=tmp_path)
    for attrs, _ in read_exr(tmp_path / "t.exr"):
        for k in attrs:
            if k.startswith("ctd.nodes."):
                assert "nan" not in exr_string(attrs, k)


def test_export_failures_leave_nothing(renorm_ctd, tmp_path):
    for fmt in ["exr", "hdf5", "header"]:
        r = run(["-q", "--input", str(renorm_ctd), "--format", fmt, "-o",
                 str(tmp_path / "missing-dir" / ("x." + fmt))], cwd=tmp_path, check=False)
        assert r.returncode == 1
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("ctdgen: ")
    assert os.listdir(tmp_path) == []
    # f64 pixels do not exist in EXR: a usage error.
    r = run(["--input", str(renorm_ctd), "--format", "exr", "--dtype", "f64"], cwd=tmp_path,
            check=False)
    assert r.returncode == 2


ENCODED_C = r"""
#include <math.h>
#include <stdio.h>
#include "ctd.h"
/* A 2-D table with channels stored as log1m and log (ctd.h encodings):
 * a(x, y) = 1 - exp(-(x + 3 y)), b(x, y) = 10^(x/2 - y), on 4 x 3 nodes. */
int main(int argc, char **argv)
{
    static const double xs[4] = {0.0, 1.0, 5.0, 40.0}, ys[3] = {0.0, 0.5, 2.0};
    static const char *const ch[2] = {"a", "b"};
    ctd_axis ax[2] = {{0}, {0}};
    ctd_table *t;
    ctd_file *f = ctd_file_new();
    double *v;
    int i, j;
    ax[0].name = "x"; ax[0].unit = "1"; ax[0].n = 4; ax[0].nodes = xs;
    ax[1].name = "y"; ax[1].unit = "1"; ax[1].n = 3; ax[1].nodes = ys;
    ax[0].clamp_lo = ax[0].clamp_hi = ax[1].clamp_lo = ax[1].clamp_hi = NAN;
    if (argc != 2 || f == NULL || ctd_table_create(&t, "enc", CTD_F64, 2, ax, 2, ch) != CTD_OK ||
        ctd_table_set_encoding(t, 0, CTD_ENC_LOG1M) != CTD_OK ||
        ctd_table_set_encoding(t, 1, CTD_ENC_LOG) != CTD_OK)
        return 1;
    v = ctd_table_values(t);
    for (i = 0; i < 4; i++)
        for (j = 0; j < 3; j++) {
            if (ctd_encode_value(CTD_ENC_LOG1M, 1.0 - exp(-(xs[i] + 3.0 * ys[j])), &v[(i * 3 + j) * 2]) != CTD_OK ||
                ctd_encode_value(CTD_ENC_LOG, pow(10.0, 0.5 * xs[i] - ys[j]), &v[(i * 3 + j) * 2 + 1]) != CTD_OK)
                return 2;
        }
    if (ctd_file_add(f, t) != CTD_OK || ctd_file_write(f, argv[1], NULL, 0) != CTD_OK)
        return 3;
    ctd_file_free(f);
    return 0;
}
"""


@pytest.fixture(scope="module")
def encoded_ctd(tmp_path_factory):
    d = tmp_path_factory.mktemp("enc")
    (d / "mk.c").write_text(ENCODED_C)
    lib = os.path.join(os.path.dirname(os.path.abspath(CTD_LIB)), "libctd.a")
    subprocess.run([CC, "-std=c99", "-I", os.path.join(REPO, "src"), "-o", str(d / "mk"),
                    str(d / "mk.c"), lib, "-lm", "-lpthread"], check=True)
    subprocess.run([str(d / "mk"), str(d / "enc.ctd")], check=True)
    return d / "enc.ctd"


def test_encoded_channels_are_exported_decoded(encoded_ctd, dumper, tmp_path):
    ref = load_ref(dumper, encoded_ctd)
    assert ref["enc"]["enc"] == [1, 2]
    x = ref["enc"]["values"]
    # The decoded reference is the function the table was built from.
    xs, ys = np.array([0.0, 1.0, 5.0, 40.0]), np.array([0.0, 0.5, 2.0])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    assert np.allclose(x[..., 0], 1 - np.exp(-(X + 3 * Y)), rtol=1e-15, atol=0)
    assert np.allclose(x[..., 1], 10.0 ** (X / 2 - Y), rtol=1e-14, atol=0)
    # --info shows decoded ranges and the encodings.
    info = run(["--info", str(encoded_ctd)], cwd=tmp_path).stdout
    assert "stored with encoding log1m" in info and "stored with encoding log" in info
    assert re.search(r"channel 1 b\s+values \[0\.01, 1e\+20\]", info), info
    # EXR, HDF5 and the header hold channel values, not stored ones.
    run(["-q", "--input", str(encoded_ctd), "--format", "exr", "-o", "e.exr"], cwd=tmp_path)
    parts = read_exr(tmp_path / "e.exr")
    check_exr_values(parts, ref, np.float32, rtol=1.2e-7)
    assert exr_string(parts[0][0], "ctd.encodings") == "log1m,log"
    h5py = pytest.importorskip("h5py")
    run(["-q", "--input", str(encoded_ctd), "--format", "hdf5", "-o", "e.h5"], cwd=tmp_path)
    with h5py.File(tmp_path / "e.h5", "r") as f:
        assert np.allclose(f["enc/values"][()], x, rtol=1e-15, atol=0)
        assert list(f["enc"].attrs["encodings"]) == ["log1m", "log"]
    # 1e20 does not fit in half: refused, not written as inf.
    r = run(["-q", "--input", str(encoded_ctd), "--format", "exr", "--dtype", "half", "-o",
             "h.exr"], cwd=tmp_path, check=False)
    assert r.returncode == 1 and "half" in r.stderr and not os.path.exists(tmp_path / "h.exr")
    # --compare decodes too: a file against itself is exact.
    r = run(["--compare", str(encoded_ctd), str(encoded_ctd)], cwd=tmp_path)
    assert r.stdout.count("max |A-B| 0.000000e+00") == 2
