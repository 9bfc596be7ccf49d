#!/usr/bin/python3
"""make_hostile.py - generates tests/hostile/ from the golden file.

Every file breaks exactly one rule of spec/ctd-format.md (section 10) and
is listed in tests/hostile/MANIFEST.tsv as
    file <TAB> expected libctd status name <TAB> what it breaks
CRC-32s (zlib.crc32) are recomputed wherever the file must fail for another
reason than a checksum.  Structural mutations are made on the model decoded
by the spec-only reader tests/tools/ctdread.py and re-encoded by it; byte
patches are applied to the golden bytes.  Before writing, each file is
checked to be rejected by ctdread with its expected code, so a file that
fails for an unintended reason stops the generator.

    /usr/bin/python3 tests/tools/make_hostile.py [GOLDEN] [OUTDIR]

tests/test_format.c then checks that libctd rejects each file with the code
of the manifest, and tests/python/test_second_reader.py that ctdread does.
"""

import copy
import math
import os
import re
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ctdread as cr  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def u16(v):
    return struct.pack("<H", v)


def u32(v):
    return struct.pack("<I", v)


def u64(v):
    return struct.pack("<Q", v)


def f64(v):
    return struct.pack("<d", v)


def patch(b, off, data):
    b = bytearray(b)
    b[off:off + len(data)] = data
    return bytes(b)


def fix_crcs(b, header_only=False):
    """Recomputes every CRC whose span lies inside b: descriptors and
    payloads of each directory entry, then the directory and the header."""
    b = bytearray(b)
    n = len(b)
    count = struct.unpack_from("<I", b, 24)[0]
    if not header_only and 64 + 48 * count <= n and count <= 64:
        for i in range(count):
            e = 64 + 48 * i
            o1, s1, o2, s2 = struct.unpack_from("<QQQQ", b, e)
            if o1 + s1 <= n:
                b[e + 32:e + 36] = u32(cr.crc32(bytes(b[o1:o1 + s1])))
            if o2 + s2 <= n:
                b[e + 36:e + 40] = u32(cr.crc32(bytes(b[o2:o2 + s2])))
        b[44:48] = u32(cr.crc32(bytes(b[64:64 + 48 * count])))
    b[60:64] = u32(cr.crc32(bytes(b[:60])))
    return bytes(b)


def dirent(b, i):
    return struct.unpack_from("<QQQQII", b, 64 + 48 * i)


class Gen:
    def __init__(self, golden):
        self.golden = golden
        self.layout = []
        self.model = cr.decode(golden, layout=self.layout)
        self.files = []  # (name, code, what, bytes)

    def add(self, name, code, what, data):
        try:
            cr.decode(data)
        except cr.CtdError as e:
            if e.code != code:
                raise SystemExit("make_hostile: %s: ctdread says %s (%s), want %s"
                                 % (name, e.code, e.detail, code))
        else:
            raise SystemExit("make_hostile: %s: ctdread accepts it, want %s" % (name, code))
        if any(f[0] == name for f in self.files):
            raise SystemExit("make_hostile: duplicate name " + name)
        self.files.append((name, code, what, data))

    def model_copy(self):
        return copy.deepcopy(self.model)

    def add_model(self, name, code, what, mutate):
        m = self.model_copy()
        mutate(m)
        self.add(name, code, what, cr.encode(m))


def slug(s):
    return re.sub(r"[^A-Za-z0-9]+", "-", s).strip("-").lower()


def build(g):
    G = g.golden
    n = len(G)
    tabs = g.model.tables
    ents = [dirent(G, i) for i in range(len(tabs))]

    # ---- truncation at every structure boundary -------------------------------
    cuts = {0: "empty", 1: "1 byte", 7: "inside magic", 8: "after magic", 63: "inside header"}
    for off, label in g.layout:
        if 0 < off < n:
            cuts.setdefault(off, "before " + label)
    for i, (o1, s1, o2, s2, _, _) in enumerate(ents):
        cuts.setdefault(o1 + s1, "after descriptor of table %d" % i)
        cuts.setdefault(o2 + s2 // 2, "inside payload of table %d" % i)
    cuts.setdefault(64 + 48 * len(tabs), "after directory")
    cuts.setdefault(n - 1, "last byte missing")
    for off in sorted(cuts):
        g.add("trunc-%04x-%s.ctd" % (off, slug(cuts[off])), "CTD_E_TRUNCATED",
              "file truncated to %d bytes: %s" % (off, cuts[off]), G[:off])

    # ---- descriptors cut at each field group (sizes and CRCs consistent) -------
    for i, (o1, s1, o2, s2, _, _) in enumerate(ents):
        inner = sorted({off for off, label in g.layout if o1 < off < o1 + s1} | {o1 + 8})
        for off in [o1] + inner:
            lbl = next((label for o, label in g.layout if o == off), "inside head")
            b = patch(G, 64 + 48 * i + 8, u64(off - o1))
            g.add("desc%d-cut-%03d-%s.ctd" % (i, off - o1, slug(lbl)), "CTD_E_FORMAT",
                  "descriptor_size of table %d says %d bytes: ends before %s (CRCs fixed)"
                  % (i, off - o1, lbl), fix_crcs(b))
        b = patch(G, 64 + 48 * i + 8, u64(s1 + 1))
        g.add("desc%d-trailing-byte.ctd" % i, "CTD_E_FORMAT",
              "descriptor_size of table %d one byte longer than its records" % i, fix_crcs(b))

    # ---- header --------------------------------------------------------------------
    g.add("magic-wrong.ctd", "CTD_E_MAGIC", "first magic bytes 'CTF'", patch(G, 1, b"CTF"))
    g.add("magic-png.ctd", "CTD_E_MAGIC", "a PNG signature instead of the ctd magic",
          patch(G, 0, b"\x89PNG\r\n\x1a\n"))
    g.add("magic-crlf-to-lf.ctd", "CTD_E_MAGIC",
          "text-mode transfer: every CR LF became LF", G.replace(b"\r\n", b"\n"))
    g.add("magic-lf-to-crlf.ctd", "CTD_E_MAGIC",
          "text-mode transfer: every LF became CR LF", G.replace(b"\n", b"\r\n"))
    g.add("magic-7bit.ctd", "CTD_E_MAGIC", "7-bit transfer cleared every high bit",
          bytes(c & 0x7F for c in G))
    g.add("magic-only.ctd", "CTD_E_TRUNCATED", "just the 8 magic bytes", G[:8])
    g.add("version-major-2.ctd", "CTD_E_VERSION", "major version 2 (CRC fixed)",
          fix_crcs(patch(G, 8, u16(2)), header_only=True))
    g.add("version-major-0.ctd", "CTD_E_VERSION", "major version 0 (CRC fixed)",
          fix_crcs(patch(G, 8, u16(0)), header_only=True))
    g.add("version-major-2-badcrc.ctd", "CTD_E_VERSION",
          "major version 2 with the old header CRC: the major is checked first",
          patch(G, 8, u16(2)))
    g.add("version-major-65535.ctd", "CTD_E_VERSION", "major version 65535 (CRC fixed)",
          fix_crcs(patch(G, 8, u16(65535)), header_only=True))
    g.add("crc-header.ctd", "CTD_E_CRC", "header_crc off by one bit",
          patch(G, 60, bytes([G[60] ^ 1])))
    g.add("crc-header-field.ctd", "CTD_E_CRC", "minor version changed without fixing header_crc",
          patch(G, 10, u16(1)))
    g.add("crc-directory.ctd", "CTD_E_CRC", "directory_crc off by one bit",
          fix_crcs(patch(G, 44, bytes([G[44] ^ 0x80])), header_only=True))
    g.add("crc-directory-entry.ctd", "CTD_E_CRC",
          "a directory byte changed without fixing directory_crc",
          fix_crcs(patch(G, 64 + 41, b"\x00"), header_only=True) if G[64 + 41] else
          fix_crcs(patch(G, 64 + 36, bytes([G[64 + 36] ^ 4])), header_only=True))
    for i, (o1, s1, o2, s2, _, _) in enumerate(ents):
        g.add("crc-descriptor%d.ctd" % i, "CTD_E_CRC",
              "a byte of descriptor %d changed, descriptor_crc not fixed" % i,
              patch(G, o1 + s1 - 1, bytes([G[o1 + s1 - 1] ^ 0x01])))
        g.add("crc-payload%d.ctd" % i, "CTD_E_CRC",
              "a byte of payload %d changed, payload_crc not fixed" % i,
              patch(G, o2 + s2 - 1, bytes([G[o2 + s2 - 1] ^ 0x10])))
    g.add("header-size-128.ctd", "CTD_E_FORMAT", "header_size 128 (CRC fixed)",
          fix_crcs(patch(G, 12, u32(128)), header_only=True))
    g.add("file-size-short.ctd", "CTD_E_FORMAT",
          "file_size one less than the file: a byte follows file_size",
          fix_crcs(patch(G, 16, u64(n - 1)), header_only=True))
    g.add("file-size-long.ctd", "CTD_E_TRUNCATED", "file_size one more than the file",
          fix_crcs(patch(G, 16, u64(n + 1)), header_only=True))
    g.add("file-size-huge.ctd", "CTD_E_TRUNCATED", "file_size 2^64-1",
          fix_crcs(patch(G, 16, u64(2 ** 64 - 1)), header_only=True))
    g.add("trailing-garbage.ctd", "CTD_E_FORMAT", "one byte appended after file_size",
          G + b"\x00")
    g.add("flags-1.ctd", "CTD_E_FORMAT", "header flags 1 (CRC fixed)",
          fix_crcs(patch(G, 28, u32(1)), header_only=True))
    g.add("header-reserved.ctd", "CTD_E_FORMAT", "a reserved header byte is 1 (CRC fixed)",
          fix_crcs(patch(G, 55, b"\x01"), header_only=True))
    g.add("table-count-0.ctd", "CTD_E_FORMAT", "table_count 0 (CRCs fixed)",
          fix_crcs(patch(G, 24, u32(0))))
    g.add("table-count-65.ctd", "CTD_E_LIMIT", "table_count 65 above the default limit 64",
          fix_crcs(patch(G, 24, u32(65)), header_only=True))
    g.add("table-count-huge.ctd", "CTD_E_LIMIT", "table_count 2^32-1",
          fix_crcs(patch(G, 24, u32(2 ** 32 - 1)), header_only=True))
    g.add("table-count-43.ctd", "CTD_E_FORMAT",
          "table_count 43: the directory would extend past file_size",
          fix_crcs(patch(G, 24, u32(43)), header_only=True))
    g.add("table-count-4.ctd", "CTD_E_FORMAT",
          "table_count 4: the fourth entry is padding pointing into the header (CRCs fixed)",
          fix_crcs(patch(G, 24, u32(4))))
    g.add("directory-offset-128.ctd", "CTD_E_FORMAT", "directory_offset 128 (CRC fixed)",
          fix_crcs(patch(G, 32, u64(128)), header_only=True))
    g.add("directory-offset-huge.ctd", "CTD_E_FORMAT", "directory_offset 2^64-64 (CRC fixed)",
          fix_crcs(patch(G, 32, u64(2 ** 64 - 64)), header_only=True))
    g.add("directory-entry-size-40.ctd", "CTD_E_FORMAT", "directory_entry_size 40 (CRC fixed)",
          fix_crcs(patch(G, 40, u32(40)), header_only=True))

    # ---- padding (no CRC covers it) -------------------------------------------------------
    dir_end = 64 + 48 * len(ents)
    gaps = []
    for k, (a1, b1, a2, b2, _, _) in enumerate(ents):
        gaps.append(("after descriptor %d" % k, a1 + b1, a2))
        later = [e[0] for e in ents if e[0] >= a2 + b2]
        if later:
            gaps.append(("after payload %d" % k, a2 + b2, min(later)))
    starts = sorted([e[0] for e in ents] + [e[2] for e in ents])
    gaps.insert(0, ("after the directory", dir_end, starts[0]))
    for what, lo, hi in gaps:
        if hi > lo:
            g.add("padding-%s.ctd" % slug(what), "CTD_E_FORMAT",
                  "a padding byte %s (0x%x) is 1" % (what, lo),
                  patch(G, lo, b"\x01"))
    g.add("padding-last-byte-before-descriptor.ctd", "CTD_E_FORMAT",
          "the padding byte at 0x%x (just before the first descriptor) is 0x80" % (starts[0] - 1),
          patch(G, starts[0] - 1, b"\x80"))

    # ---- directory entries -------------------------------------------------------------
    e0 = 64
    o1, s1, o2, s2, _, _ = ents[0]
    g.add("dirent-reserved.ctd", "CTD_E_FORMAT", "directory entry 0 reserved field not zero",
          fix_crcs(patch(G, e0 + 40, u64(1))))
    g.add("offset-descriptor-past-end.ctd", "CTD_E_FORMAT",
          "descriptor_offset of table 0 beyond the file",
          fix_crcs(patch(G, e0, u64(_align(n) + 64))))
    g.add("offset-payload-past-end.ctd", "CTD_E_FORMAT",
          "payload_offset of table 0 beyond the file",
          fix_crcs(patch(G, e0 + 16, u64(_align(n) + 64))))
    g.add("size-payload-huge.ctd", "CTD_E_FORMAT",
          "payload_size 2^64-8: offset + size wraps around",
          fix_crcs(patch(G, e0 + 24, u64(2 ** 64 - 8))))
    g.add("size-descriptor-huge.ctd", "CTD_E_FORMAT",
          "descriptor_size 2^63: far past the file",
          fix_crcs(patch(G, e0 + 8, u64(2 ** 63))))
    g.add("offset-wraps.ctd", "CTD_E_FORMAT",
          "descriptor_offset 2^64-64 with size 128: wraps to inside the file",
          fix_crcs(patch(patch(G, e0, u64(2 ** 64 - 64)), e0 + 8, u64(128))))
    g.add("offset-into-header.ctd", "CTD_E_FORMAT",
          "descriptor_offset 0: the descriptor would be the header",
          fix_crcs(patch(G, e0, u64(0))))
    g.add("offset-into-directory.ctd", "CTD_E_FORMAT",
          "payload_offset 64: the payload would be the directory",
          fix_crcs(patch(patch(G, e0 + 16, u64(64)), e0 + 24, u64(48))))
    g.add("misaligned-payload.ctd", "CTD_E_FORMAT",
          "payload_offset of table 0 moved by 8 bytes (CRCs fixed)",
          fix_crcs(patch(G, e0 + 16, u64(o2 + 8))))
    g.add("misaligned-descriptor.ctd", "CTD_E_FORMAT",
          "descriptor_offset of table 0 moved back by 1 byte (CRCs fixed)",
          fix_crcs(patch(G, e0, u64(o1 - 1))))
    g.add("overlap-descriptor-payload.ctd", "CTD_E_FORMAT",
          "payload_offset of table 0 equal to its descriptor_offset (CRCs fixed)",
          fix_crcs(patch(G, e0 + 16, u64(o1))))

    # ---- descriptor head -------------------------------------------------------------------
    def head(field, value, code, what, table=0):
        def m(f):
            setattr(f.tables[table], field, value)
        return (field, value, code, what, m)

    def mut(name, code, what, fn):
        g.add_model(name, code, what, fn)

    mut("dtype-0.ctd", "CTD_E_FORMAT", "dtype 0", lambda f: setattr(f.tables[0], "dtype", 0))
    mut("dtype-3.ctd", "CTD_E_FORMAT", "dtype 3 (no such element type in 1.0)",
        lambda f: setattr(f.tables[0], "dtype", 3))
    mut("rank-0.ctd", "CTD_E_FORMAT", "rank 0", lambda f: setattr(f.tables[0], "rank", 0))
    mut("rank-5.ctd", "CTD_E_FORMAT", "rank 5 in a minor-0 file (rank 5 needs 1.2; axis records "
        "of rank 4 follow)", lambda f: setattr(f.tables[1], "rank", 5))

    def rank5_minor2(f):
        f.minor = 2
        f.tables[1].rank = 5
    mut("rank-5-minor2.ctd", "CTD_E_FORMAT", "rank 5 in a minor-2 file, axis records of rank 4 "
        "follow", rank5_minor2)
    mut("rank-6.ctd", "CTD_E_FORMAT", "rank 6", lambda f: setattr(f.tables[1], "rank", 6))
    mut("channels-0.ctd", "CTD_E_FORMAT", "channel_count 0",
        lambda f: setattr(f.tables[0], "channel_count", 0))
    mut("channels-17.ctd", "CTD_E_FORMAT", "channel_count 17",
        lambda f: setattr(f.tables[1], "channel_count", 17))
    mut("value-count-plus-1.ctd", "CTD_E_FORMAT", "value_count one more than the shape product",
        lambda f: setattr(f.tables[0], "value_count", 26))
    mut("value-count-huge.ctd", "CTD_E_FORMAT", "value_count 2^64-1 (not the shape product)",
        lambda f: setattr(f.tables[0], "value_count", 2 ** 64 - 1))

    def short_payload(f):
        t = f.tables[0]
        t.value_count = len(t.values)
        t.values = t.values[:-1]
    mut("payload-size-short.ctd", "CTD_E_FORMAT",
        "payload_size one element short of value_count x 8", short_payload)

    def big_shape(f):
        # 4 axes of 128 nodes, 16 channels: 2^32 values, above the default
        # limit 2^31; the payload is never reached.
        t = f.tables[2]
        t.axes = [cr.Axis("a%d" % d, "1", 0, 0.0, [float(i) for i in range(128)])
                  for d in range(4)]
        t.channels = ["c%d" % c for c in range(16)]
        t.value_count = 2 ** 32
        t.values = []
    mut("shape-above-limit.ctd", "CTD_E_LIMIT",
        "4 axes x 128 nodes x 16 channels = 2^32 values, above the default limit", big_shape)
    mut("meta-count-5000.ctd", "CTD_E_LIMIT", "meta_count 5000 above the default limit 4096",
        lambda f: setattr(f.tables[0], "meta_count", 5000))
    mut("meta-count-plus-1.ctd", "CTD_E_FORMAT",
        "meta_count one more than the entries present: the last overruns",
        lambda f: setattr(f.tables[0], "meta_count", 5))
    mut("meta-count-minus-1.ctd", "CTD_E_FORMAT",
        "meta_count one less than the entries present: bytes after the last record",
        lambda f: setattr(f.tables[0], "meta_count", 3))

    # ---- axes -----------------------------------------------------------------------
    def ax(t, d, **kw):
        def m(f):
            a = f.tables[t].axes[d]
            for k, v in kw.items():
                setattr(a, k, v)
        return m

    def nodes(t, d, i, v):
        def m(f):
            f.tables[t].axes[d].nodes[i] = v
        return m

    def zero_axis(f):
        f.tables[1].axes[2].nodes = []
        f.tables[1].values = f.tables[1].values[:0]
    mut("axis-zero-nodes.ctd", "CTD_E_FORMAT", "axis c of conv has node_count 0", zero_axis)

    def zero_axis_one(f):
        f.tables[2].axes[0].nodes = []
        f.tables[2].values = []
    mut("axis-zero-nodes-const.ctd", "CTD_E_FORMAT",
        "the only axis of const has node_count 0 (value_count 0)", zero_axis_one)

    def swap(f):
        a = f.tables[0].axes[0].nodes
        a[1], a[2] = a[2], a[1]
    mut("nodes-not-increasing.ctd", "CTD_E_NODES", "nodes 1 and 2 of g1 axis p swapped", swap)
    mut("nodes-equal.ctd", "CTD_E_NODES", "two equal nodes on conv axis u",
        nodes(1, 3, 2, 1.0))
    mut("nodes-nan.ctd", "CTD_E_NODES", "a NaN node on g1 axis p", nodes(0, 0, 2, math.nan))
    mut("nodes-nan-first.ctd", "CTD_E_NODES", "a NaN first node on conv axis p",
        nodes(1, 0, 0, math.nan))
    mut("nodes-neg-inf.ctd", "CTD_E_NODES", "-inf first node on conv axis p",
        nodes(1, 0, 0, -math.inf))
    mut("nodes-inf-linear.ctd", "CTD_E_NODES",
        "+inf last node on a linear axis (only warps 3 and 4 map +inf to a finite w)",
        nodes(1, 0, 2, math.inf))
    mut("nodes-inf-not-last.ctd", "CTD_E_NODES", "+inf as an inner node of g1 axis t",
        nodes(0, 1, 3, math.inf))
    mut("nodes-inf-single.ctd", "CTD_E_NODES",
        "+inf as the only node of an expinvpow axis (allowed only with n >= 2)",
        lambda f: setattr(f.tables[2].axes[0], "nodes", [math.inf]) or
        setattr(f.tables[2].axes[0], "clamp_lo", math.inf) or
        setattr(f.tables[2].axes[0], "clamp_hi", math.inf))
    mut("nodes-log-domain.ctd", "CTD_E_NODES",
        "node -1 on a log warp with a = 0 (outside x + a > 0)",
        lambda f: nodes(0, 0, 0, -1.0)(f) or setattr(f.tables[0].axes[0], "clamp_lo", -1.0))
    mut("nodes-pow-domain.ctd", "CTD_E_NODES", "node -1 on a pow warp (outside x >= 0)",
        lambda f: nodes(1, 3, 0, -1.0)(f))

    def w_flat(f):
        a = f.tables[0].axes[1]
        a.nodes = [0.0, 0.5, 1e17, 1e18, math.inf]
        a.clamp_hi = math.inf
    mut("nodes-warp-flat.ctd", "CTD_E_NODES",
        "nodes 1e17 < 1e18 on a rational warp: equal w(x) in binary64", w_flat)
    mut("warp-8.ctd", "CTD_E_FORMAT", "warp code 8 (unknown in 1.0)", ax(0, 0, warp=8))
    mut("warp-log1psq-a0.ctd", "CTD_E_FORMAT", "log1psq warp with a = 0",
        ax(1, 3, warp=cr.LOG1PSQ, warp_a=0.0))
    mut("nodes-neglog-domain.ctd", "CTD_E_NODES",
        "neglog warp with a = 9 on nodes up to 9 (needs x < a)", ax(1, 3, warp=cr.NEGLOG, warp_a=9.0))
    mut("warp-255.ctd", "CTD_E_FORMAT", "warp code 255", ax(1, 1, warp=255))
    mut("warp-linear-a.ctd", "CTD_E_FORMAT", "linear warp with a = 1", ax(1, 0, warp_a=1.0))
    mut("warp-rational-a0.ctd", "CTD_E_FORMAT", "rational warp with a = 0", ax(0, 1, warp_a=0.0))
    mut("warp-pow-nan.ctd", "CTD_E_FORMAT", "pow warp with a = NaN",
        ax(1, 3, warp_a=math.nan))
    mut("warp-log-inf.ctd", "CTD_E_FORMAT", "log warp with a = +inf",
        ax(0, 0, warp_a=math.inf))
    mut("clamp-lo-below.ctd", "CTD_E_FORMAT", "clamp_lo below the first node",
        ax(1, 3, clamp_lo=-0.5))
    mut("clamp-hi-above.ctd", "CTD_E_FORMAT", "clamp_hi above the last node",
        ax(1, 3, clamp_hi=9.5))
    mut("clamp-crossed.ctd", "CTD_E_FORMAT", "clamp_lo > clamp_hi",
        ax(1, 3, clamp_lo=5.0, clamp_hi=4.0))
    mut("clamp-nan.ctd", "CTD_E_FORMAT", "clamp_lo is NaN", ax(1, 3, clamp_lo=math.nan))
    mut("clamp-zero-zero.ctd", "CTD_E_FORMAT",
        "clamp range [0, 0] on conv axis p whose nodes start at 0.5",
        ax(1, 0, clamp_lo=0.0, clamp_hi=0.0))

    def raw_axis_field(name, code, what, t, d, field_off, data):
        # Patches the fixed part of an axis record (warp u8, flags u8, rel_axis
        # u16, node_count u32 ...) in place and fixes the CRCs.
        off = next(o for o, label in g.layout
                   if label == "table %r.axis[%d].fixed" % (tabs[t].id, d))
        g.add(name, code, what, fix_crcs(patch(G, off + field_off, data)))

    raw_axis_field("axis-flags-2.ctd", "CTD_E_FORMAT",
                   "axis flags 0x02 (cubic, format 1.1) in a file whose header says minor 0",
                   0, 0, 1, b"\x02")

    def minor1_axis_flags(name, what, t, d, flags):
        # The header says minor 1 (cubic axes allowed), so the file fails for
        # its axis flags alone; CRCs fixed.
        off = next(o for o, label in g.layout
                   if label == "table %r.axis[%d].fixed" % (tabs[t].id, d))
        g.add(name, "CTD_E_FORMAT", what,
              fix_crcs(patch(patch(G, 10, u16(1)), off + 1, bytes([flags]))))

    minor1_axis_flags("axis-flags-4-minor1.ctd",
                      "axis flags 0x04 (undefined bit 2) in a minor-1 file", 0, 0, 0x04)
    minor1_axis_flags("axis-flags-6-minor1.ctd",
                      "axis flags 0x06 (cubic plus undefined bit 2) in a minor-1 file",
                      1, 3, 0x06)
    minor1_axis_flags("axis-flags-80-minor1.ctd",
                      "axis flags 0x82 (cubic plus undefined bit 7) in a minor-1 file",
                      0, 1, 0x82)
    raw_axis_field("axis-flags-80.ctd", "CTD_E_FORMAT", "axis flags 0x81 (undefined bit 7)",
                   1, 1, 1, b"\x81")
    raw_axis_field("axis-rel-without-flag.ctd", "CTD_E_FORMAT",
                   "rel_axis 1 on an absolute axis", 0, 0, 2, u16(1))
    raw_axis_field("axis-node-count-huge.ctd", "CTD_E_FORMAT",
                   "node_count 2^32-1: the node array overruns the descriptor",
                   0, 1, 4, u32(2 ** 32 - 1))
    raw_axis_field("axis-node-count-plus-1.ctd", "CTD_E_FORMAT",
                   "node_count one more than stored: records shift", 1, 2, 4, u32(3))

    # ---- relative axes -----------------------------------------------------------------
    mut("rel-self.ctd", "CTD_E_FORMAT", "beta_rel relative to itself", ax(1, 1, rel_axis=1))
    mut("rel-out-of-range.ctd", "CTD_E_FORMAT", "beta_rel relative to axis 4 of a rank-4 table",
        ax(1, 1, rel_axis=4))
    mut("rel-huge.ctd", "CTD_E_FORMAT", "rel_axis 65535", ax(1, 1, rel_axis=65535))

    def rel_chain(f):
        a = f.tables[1].axes[2]
        a.rel_axis, a.knot_x, a.knot_y = 1, [0.0], [1.0]
    mut("rel-to-relative.ctd", "CTD_E_FORMAT",
        "axis c relative to beta_rel, itself relative", rel_chain)
    mut("rel-no-knots.ctd", "CTD_E_FORMAT", "relative axis with knot_count 0",
        ax(1, 1, knot_x=[], knot_y=[]))
    mut("rel-knot-y-zero.ctd", "CTD_E_NODES", "a knot_y of 0 (must be > 0)",
        ax(1, 1, knot_y=[0.2, 0.0]))
    mut("rel-knot-y-negative.ctd", "CTD_E_NODES", "a negative knot_y",
        ax(1, 1, knot_y=[-0.2, 0.1]))
    mut("rel-knot-x-decreasing.ctd", "CTD_E_NODES", "knot_x not increasing",
        ax(1, 1, knot_x=[2.0, 0.5]))
    mut("rel-knot-nan.ctd", "CTD_E_NODES", "a NaN knot_x", ax(1, 1, knot_x=[0.5, math.nan]))
    mut("rel-knot-inf.ctd", "CTD_E_NODES", "an infinite knot_y",
        ax(1, 1, knot_y=[0.2, math.inf]))

    # ---- names and metadata --------------------------------------------------------
    mut("duplicate-ids.ctd", "CTD_E_FORMAT", "tables 0 and 1 both have id g1",
        lambda f: setattr(f.tables[1], "id", "g1"))
    mut("duplicate-ids-last.ctd", "CTD_E_FORMAT", "tables 0 and 2 both have id g1",
        lambda f: setattr(f.tables[2], "id", "g1"))
    mut("encoding-3.ctd", "CTD_E_FORMAT", "channel encoding 3 (unknown in 1.0)",
        lambda f: setattr(f.tables[1], "encodings", [3, 2]))
    mut("encoding-255.ctd", "CTD_E_FORMAT", "channel encoding 255",
        lambda f: setattr(f.tables[2], "encodings", [255]))
    mut("duplicate-channels.ctd", "CTD_E_FORMAT", "conv has two channels named scale",
        lambda f: setattr(f.tables[1], "channels", ["scale", "scale"]))
    mut("name-space.ctd", "CTD_E_FORMAT", "table id 'g 1' contains a space",
        lambda f: setattr(f.tables[0], "id", "g 1"))
    mut("name-empty.ctd", "CTD_E_FORMAT", "empty table id",
        lambda f: setattr(f.tables[0], "id", ""))
    mut("name-256.ctd", "CTD_E_FORMAT", "table id of 256 bytes",
        lambda f: setattr(f.tables[0], "id", "g" * 256))
    mut("name-del.ctd", "CTD_E_FORMAT", "channel name with byte 0x7F",
        lambda f: setattr(f.tables[1], "channels", ["scale", "upr\x7fme"]))
    mut("name-utf8.ctd", "CTD_E_FORMAT", "axis name in UTF-8 (names are printable ASCII)",
        ax(0, 0, name="\u03b2"))
    mut("unit-empty.ctd", "CTD_E_FORMAT", "empty axis unit", ax(1, 2, unit=""))

    def meta(fn):
        def m(f):
            f.tables[0].meta = fn(list(f.tables[0].meta))
        return m
    mut("meta-unsorted.ctd", "CTD_E_FORMAT", "metadata keys 0 and 1 swapped",
        meta(lambda m: [m[1], m[0]] + m[2:]))
    mut("meta-duplicate.ctd", "CTD_E_FORMAT", "metadata key 'note' twice",
        meta(lambda m: m[:2] + [(m[1][0], "again")] + m[2:3]))
    mut("meta-utf8-invalid.ctd", "CTD_E_FORMAT", "metadata value with byte 0xFF",
        meta(lambda m: m[:1] + [(m[1][0], b"bad \xff")] + m[2:]))
    mut("meta-utf8-overlong.ctd", "CTD_E_FORMAT", "metadata value with overlong '/' (C0 AF)",
        meta(lambda m: m[:1] + [(m[1][0], b"\xc0\xaf")] + m[2:]))
    mut("meta-utf8-surrogate.ctd", "CTD_E_FORMAT", "metadata value with a UTF-16 surrogate",
        meta(lambda m: m[:1] + [(m[1][0], b"\xed\xa0\x80")] + m[2:]))
    mut("meta-utf8-above-max.ctd", "CTD_E_FORMAT", "metadata value with code point U+110000",
        meta(lambda m: m[:1] + [(m[1][0], b"\xf4\x90\x80\x80")] + m[2:]))
    mut("meta-utf8-truncated.ctd", "CTD_E_FORMAT", "metadata value ending inside a UTF-8 sequence",
        meta(lambda m: m[:1] + [(m[1][0], b"ok \xe2\x89")] + m[2:]))
    mut("meta-nul.ctd", "CTD_E_FORMAT", "metadata value containing NUL",
        meta(lambda m: m[:1] + [(m[1][0], b"a\x00b")] + m[2:]))
    mut("meta-key-nonascii.ctd", "CTD_E_FORMAT", "metadata key with a UTF-8 byte",
        meta(lambda m: m[:3] + [(b"w\xc3\xa9", m[3][1])]))
    mut("meta-key-empty.ctd", "CTD_E_FORMAT", "empty metadata key",
        meta(lambda m: [("", "x")] + m))

    # ---- payload values ---------------------------------------------------------------
    def val(t, i, v):
        def m(f):
            f.tables[t].values[i] = v
        return m
    mut("value-nan-f64.ctd", "CTD_E_VALUE", "a NaN in the f64 payload of g1", val(0, 7, math.nan))
    mut("value-inf-f64.ctd", "CTD_E_VALUE", "+inf in the f64 payload of const",
        val(2, 0, math.inf))
    mut("value-nan-f32.ctd", "CTD_E_VALUE", "a NaN in the f32 payload of conv",
        val(1, 143, math.nan))
    mut("value-neginf-f32.ctd", "CTD_E_VALUE", "-inf in the f32 payload of conv",
        val(1, 0, -math.inf))


def _align(x):
    return (x + 63) // 64 * 64


def main(argv):
    golden = argv[1] if len(argv) > 1 else os.path.join(ROOT, "tests/golden/v1.0-small.ctd")
    out = argv[2] if len(argv) > 2 else os.path.join(ROOT, "tests/hostile")
    with open(golden, "rb") as fh:
        g = Gen(fh.read())
    build(g)
    os.makedirs(out, exist_ok=True)
    for old in os.listdir(out):
        if old.endswith(".ctd"):
            os.unlink(os.path.join(out, old))
    with open(os.path.join(out, "MANIFEST.tsv"), "w") as man:
        man.write("# file\texpected\twhat it breaks  (generated by tests/tools/make_hostile.py "
                  "from %s)\n" % os.path.relpath(golden, ROOT))
        for name, code, what, data in g.files:
            with open(os.path.join(out, name), "wb") as fh:
                fh.write(data)
            man.write("%s\t%s\t%s\n" % (name, code, what))
    print("make_hostile: wrote %d files to %s" % (len(g.files), os.path.relpath(out, ROOT)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
