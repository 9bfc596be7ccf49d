#!/usr/bin/python3
"""ctdread.py - a second reader and writer of the ctd table format 1.1.

Written from spec/ctd-format.md alone (Python struct + zlib, no libctd), in
the spirit of zstd's educational decoder: if this reader and libctd ever
disagree, the spec is ambiguous or one of them is wrong.

    decode(data) -> CtdFile          validates everything section 10 lists;
                                     raises CtdError(code, detail) where code is
                                     the libctd status name, e.g. "CTD_E_CRC"
    encode(CtdFile) -> bytes         the canonical layout of section 2 (no
                                     validation, so tests can build hostile files)
    evaluate(table, coords)          the lookup of section 7 (multilinear, or
                                     cubic Lagrange with the stencil limiter)

Run as a script: `ctdread.py FILE...` prints a summary of each file, or the
error code and detail, and exits 1 if any file was rejected.
"""

import math
import struct
import sys
import zlib

MAGIC = b"\x89CTD\r\n\x1a\n"
HEADER_SIZE = 64
DIRENT_SIZE = 48
ALIGN = 64
MAJOR, MINOR = 1, 2
MINOR_CUBIC = 1                      # axis flag bit 1 exists since 1.1
MINOR_RANK5 = 2                      # rank 5 exists since 1.2
F32, F64 = 1, 2
ESIZE = {F32: 4, F64: 8}
LINEAR, LOG, RECIPROCAL, RATIONAL, EXPINVPOW, POW, LOG1PSQ, NEGLOG = range(8)
ENC_IDENTITY, ENC_LOG1M, ENC_LOG = range(3)   # channel encodings (section 5.6)

# libctd's pinned status codes (src/ctd.h), so results can be compared.
CODES = {
    "CTD_OK": 0, "CTD_E_INVAL": -1, "CTD_E_NOMEM": -2, "CTD_E_IO": -3,
    "CTD_E_TRUNCATED": -4, "CTD_E_MAGIC": -5, "CTD_E_VERSION": -6, "CTD_E_CRC": -7,
    "CTD_E_FORMAT": -8, "CTD_E_LIMIT": -9, "CTD_E_NODES": -10, "CTD_E_NOTFOUND": -11,
    "CTD_E_DOMAIN": -12, "CTD_E_UNSUPPORTED": -13, "CTD_E_NOCONV": -14, "CTD_E_VALUE": -15,
}
CODE_NAMES = {v: k for k, v in CODES.items()}

# Default reader limits (the spec leaves them to the caller; these are libctd's
# documented defaults from ctd.h).
DEFAULT_LIMITS = {"max_file_bytes": 4 << 30, "max_tables": 64,
                  "max_values": 1 << 31, "max_meta": 4096}


class CtdError(Exception):
    def __init__(self, code, detail):
        super().__init__("%s: %s" % (code, detail))
        self.code = code
        self.detail = detail


class Axis:
    def __init__(self, name, unit, warp, warp_a, nodes, clamp_lo=None, clamp_hi=None,
                 rel_axis=None, knot_x=(), knot_y=(), cubic=False):
        self.name, self.unit, self.warp, self.warp_a = name, unit, warp, warp_a
        self.cubic = bool(cubic)          # flag bit 1 (format 1.1)
        self.nodes = list(nodes)
        self.clamp_lo = self.nodes[0] if clamp_lo is None else clamp_lo
        self.clamp_hi = self.nodes[-1] if clamp_hi is None else clamp_hi
        self.rel_axis = rel_axis          # None when absolute
        self.knot_x, self.knot_y = list(knot_x), list(knot_y)


class Table:
    def __init__(self, id, dtype, axes, channels, values, meta=(), encodings=None):
        self.id, self.dtype = id, dtype
        self.axes, self.channels = list(axes), list(channels)
        self.values = list(values)        # stored (encoded) values, row-major, channel fastest
        self.meta = list(meta)            # [(key, value)] in file order
        self.encodings = [ENC_IDENTITY] * len(self.channels) if encodings is None \
            else list(encodings)
        # Overrides for building hostile files; None means "derive".
        self.value_count = None
        self.rank = None
        self.channel_count = None
        self.meta_count = None

    def shape(self):
        return [len(a.nodes) for a in self.axes]


class CtdFile:
    def __init__(self, tables, minor=None):
        self.tables = list(tables)
        self.minor = lowest_minor(self.tables) if minor is None else minor


# ---- warps (section 5.4) -------------------------------------------------

def warp(code, a, x):
    if code == LINEAR:
        return x
    if code == LOG:
        return math.log(x + a)
    if code == RECIPROCAL:
        return -1.0 / (x + a)
    if code == RATIONAL:
        return 1.0 if x == math.inf else x / (x + a)
    if code == EXPINVPOW:
        if x == 0.0:
            return 0.0
        return 1.0 if x == math.inf else math.exp(-x ** (-1.0 / a))
    if code == POW:
        return x ** a
    if code == LOG1PSQ:
        return math.log1p((x / a) * (x / a))
    if code == NEGLOG:
        return -math.log(a - x)
    raise ValueError(code)


def warp_param_ok(code, a):
    if not math.isfinite(a):
        return False
    if code == LINEAR:
        return a == 0.0
    if code in (LOG, RECIPROCAL):
        return True
    if code in (RATIONAL, EXPINVPOW, POW, LOG1PSQ):
        return a > 0.0
    if code == NEGLOG:
        return True
    return False


def in_domain(code, a, x):
    if code == LINEAR:
        return math.isfinite(x)
    if code in (LOG, RECIPROCAL):
        return math.isfinite(x) and x + a > 0.0
    if code in (RATIONAL, EXPINVPOW):
        return x >= 0.0            # +inf handled by the caller
    if code in (POW, LOG1PSQ):
        return math.isfinite(x) and x >= 0.0
    if code == NEGLOG:
        return math.isfinite(x) and x < a
    return False


# ---- helpers ------------------------------------------------------------------

def crc32(b):
    return zlib.crc32(b) & 0xFFFFFFFF


def name_ok(b):
    return 1 <= len(b) <= 255 and all(0x21 <= c <= 0x7E for c in b)


def text_ok(b):
    if b"\x00" in b:
        return False
    try:
        b.decode("utf-8", errors="strict")  # rejects overlong, surrogates, > U+10FFFF
    except UnicodeDecodeError:
        return False
    return True


class _Desc:
    """Cursor over one descriptor; any overrun is a malformed structure."""

    def __init__(self, data, off, size, where):
        self.d, self.base, self.end, self.pos, self.where = data, off, off + size, off, where

    def take(self, n, what):
        if self.end - self.pos < n:
            raise CtdError("CTD_E_FORMAT", "%s: %s at 0x%x overruns the descriptor"
                           % (self.where, what, self.pos))
        b = self.d[self.pos:self.pos + n]
        self.pos += n
        return b

    def u8(self, what):
        return self.take(1, what)[0]

    def u16(self, what):
        return struct.unpack("<H", self.take(2, what))[0]

    def u32(self, what):
        return struct.unpack("<I", self.take(4, what))[0]

    def u64(self, what):
        return struct.unpack("<Q", self.take(8, what))[0]

    def f64s(self, n, what):
        return list(struct.unpack("<%dd" % n, self.take(8 * n, what)))

    def string(self, what, text=False):
        at = self.pos
        n = self.u16(what + " length")
        b = self.take(n, what)
        if not (text_ok(b) if text else name_ok(b)):
            raise CtdError("CTD_E_FORMAT", "%s: malformed %s at 0x%x" % (self.where, what, at))
        return b.decode("utf-8")


def _check_nodes(where, ax):
    n = len(ax.nodes)
    for i, x in enumerate(ax.nodes):
        inf_ok = (i == n - 1 and n >= 2 and x == math.inf and ax.warp in (RATIONAL, EXPINVPOW))
        if not (math.isfinite(x) or inf_ok) or not in_domain(ax.warp, ax.warp_a, x):
            raise CtdError("CTD_E_NODES", "%s: node %d (%r) not finite or outside the warp's "
                           "domain" % (where, i, x))
    for i in range(1, n):
        x0, x1 = ax.nodes[i - 1], ax.nodes[i]
        try:
            w0, w1 = warp(ax.warp, ax.warp_a, x0), warp(ax.warp, ax.warp_a, x1)
        except (OverflowError, ValueError, ZeroDivisionError):
            raise CtdError("CTD_E_NODES", "%s: node %d has no finite warp" % (where, i))
        if not (x1 > x0) or not (w1 > w0) or not math.isfinite(w1 - w0):
            raise CtdError("CTD_E_NODES", "%s: nodes %d and %d not strictly increasing"
                           % (where, i - 1, i))


def decode(data, limits=None, layout=None):
    """Validates and decodes a whole file.  layout, if a list, receives
    (offset, label) pairs of every structure and field-group boundary."""
    lim = dict(DEFAULT_LIMITS)
    lim.update(limits or {})
    b = bytes(data)
    n = len(b)
    mark = (lambda off, label: layout.append((off, label))) if layout is not None \
        else (lambda off, label: None)
    if n > lim["max_file_bytes"]:
        raise CtdError("CTD_E_LIMIT", "file of %d bytes above the limit" % n)
    if b[:8] != MAGIC[:min(n, 8)] or n == 0:
        if n == 0:
            raise CtdError("CTD_E_TRUNCATED", "empty file")
        raise CtdError("CTD_E_MAGIC", "bad magic at 0x0")
    if n < HEADER_SIZE:
        raise CtdError("CTD_E_TRUNCATED", "file of %d bytes is shorter than the header" % n)
    major, minor, header_size, file_size, count, flags, doff, desize, dcrc = \
        struct.unpack_from("<HHIQIIQII", b, 8)
    if major != MAJOR:
        raise CtdError("CTD_E_VERSION", "major version %d at 0x8" % major)
    if struct.unpack_from("<I", b, 60)[0] != crc32(b[:60]):
        raise CtdError("CTD_E_CRC", "header_crc at 0x3c")
    mark(0, "header")
    mark(8, "header.version")
    mark(16, "header.file_size")
    mark(24, "header.table_count")
    mark(32, "header.directory_offset")
    mark(48, "header.reserved")
    mark(60, "header.header_crc")
    if header_size != HEADER_SIZE:
        raise CtdError("CTD_E_FORMAT", "header_size %d at 0xc" % header_size)
    if file_size > n:
        raise CtdError("CTD_E_TRUNCATED", "file_size %d but %d bytes present" % (file_size, n))
    if file_size < n:
        raise CtdError("CTD_E_FORMAT", "%d bytes follow file_size" % (n - file_size))
    if flags != 0:
        raise CtdError("CTD_E_FORMAT", "flags 0x%x at 0x1c" % flags)
    if any(b[48:60]):
        raise CtdError("CTD_E_FORMAT", "reserved header bytes 48..59 not zero")
    if count == 0:
        raise CtdError("CTD_E_FORMAT", "table_count is 0")
    if count > lim["max_tables"]:
        raise CtdError("CTD_E_LIMIT", "table_count %d above the limit" % count)
    if desize != DIRENT_SIZE:
        raise CtdError("CTD_E_FORMAT", "directory_entry_size %d" % desize)
    dir_end = doff + count * DIRENT_SIZE
    if doff != HEADER_SIZE or dir_end > n:
        raise CtdError("CTD_E_FORMAT", "directory at 0x%x with %d entries does not fit"
                       % (doff, count))
    if crc32(b[doff:dir_end]) != dcrc:
        raise CtdError("CTD_E_CRC", "directory_crc at 0x2c")
    tables = []
    for ti in range(count):
        e = doff + ti * DIRENT_SIZE
        mark(e, "directory[%d]" % ti)
        mark(e + 32, "directory[%d].crcs" % ti)
        o1, s1, o2, s2, c1, c2, res = struct.unpack_from("<QQQQIIQ", b, e)
        if res != 0:
            raise CtdError("CTD_E_FORMAT", "directory entry %d reserved field not zero" % ti)
        for off, size, what in ((o1, s1, "descriptor"), (o2, s2, "payload")):
            if off < dir_end or off > n or size > n - off:
                raise CtdError("CTD_E_FORMAT", "table %d %s [0x%x, +%d) outside the file"
                               % (ti, what, off, size))
            if off % ALIGN:
                raise CtdError("CTD_E_FORMAT", "table %d %s offset 0x%x not 64-aligned"
                               % (ti, what, off))
        if o2 < o1 + s1 and o1 < o2 + s2:
            raise CtdError("CTD_E_FORMAT", "table %d descriptor and payload overlap" % ti)
        if crc32(b[o1:o1 + s1]) != c1:
            raise CtdError("CTD_E_CRC", "table %d descriptor_crc" % ti)
        if crc32(b[o2:o2 + s2]) != c2:
            raise CtdError("CTD_E_CRC", "table %d payload_crc" % ti)
        t = _decode_table(b, ti, o1, s1, o2, s2, lim, mark, minor)
        if any(u.id == t.id for u in tables):
            raise CtdError("CTD_E_FORMAT", "two tables share the id %r" % t.id)
        tables.append(t)
    # Section 10: every byte no structure covers (padding) is zero.
    spans = [(0, dir_end)]
    for ti in range(count):
        o1, s1, o2, s2 = struct.unpack_from("<QQQQ", b, doff + ti * DIRENT_SIZE)
        spans += [(o1, o1 + s1), (o2, o2 + s2)]
    pos = 0
    for start, end in sorted(spans) + [(n, n)]:
        if start > pos and any(b[pos:start]):
            at = pos + next(i for i, c in enumerate(b[pos:start]) if c)
            raise CtdError("CTD_E_FORMAT", "padding byte at 0x%x not zero" % at)
        pos = max(pos, end)
    return CtdFile(tables, minor)


def _decode_table(b, ti, o1, s1, o2, s2, lim, mark, minor):
    where = "table %d" % ti
    if s1 < 16:
        raise CtdError("CTD_E_FORMAT", "%s: descriptor of %d bytes" % (where, s1))
    r = _Desc(b, o1, s1, where)
    mark(o1, "%s.head" % where)
    dtype, rank, nch, nmeta, nvalues = struct.unpack("<BBHIQ", r.take(16, "head"))
    if dtype not in ESIZE:
        raise CtdError("CTD_E_FORMAT", "%s: dtype %d" % (where, dtype))
    if not 1 <= rank <= 5:
        raise CtdError("CTD_E_FORMAT", "%s: rank %d" % (where, rank))
    if rank == 5 and minor < MINOR_RANK5:
        raise CtdError("CTD_E_FORMAT", "%s: rank 5 in a file of minor %d" % (where, minor))
    if not 1 <= nch <= 16:
        raise CtdError("CTD_E_FORMAT", "%s: channel_count %d" % (where, nch))
    if nmeta > lim["max_meta"]:
        raise CtdError("CTD_E_LIMIT", "%s: %d metadata entries above the limit" % (where, nmeta))
    mark(r.pos, "%s.id" % where)
    tid = r.string("id")
    where = "table %r" % tid
    channels, encodings = [], []
    for c in range(nch):
        mark(r.pos, "%s.channel[%d]" % (where, c))
        ch = r.string("channel %d" % c)
        if ch in channels:
            raise CtdError("CTD_E_FORMAT", "%s: duplicate channel %r" % (where, ch))
        channels.append(ch)
        mark(r.pos, "%s.channel[%d].encoding" % (where, c))
        enc = r.u8("channel %d encoding" % c)
        if enc > ENC_LOG:
            raise CtdError("CTD_E_FORMAT", "%s: channel %d encoding %d unknown" % (where, c, enc))
        encodings.append(enc)
    axes = []
    for d in range(rank):
        aw = "%s axis %d" % (where, d)
        mark(r.pos, "%s.axis[%d].name" % (where, d))
        name = r.string("axis %d name" % d)
        unit = r.string("axis %d unit" % d)
        mark(r.pos, "%s.axis[%d].fixed" % (where, d))
        wcode = r.u8("warp")
        flags = r.u8("flags")
        rel = r.u16("rel_axis")
        nn = r.u32("node_count")
        wa, lo, hi = r.f64s(3, "warp_a/clamp")
        if flags & ~3:
            raise CtdError("CTD_E_FORMAT", "%s: flags 0x%x" % (aw, flags))
        if flags & 2 and minor < MINOR_CUBIC:
            raise CtdError("CTD_E_FORMAT", "%s: cubic flag in a file of minor %d" % (aw, minor))
        if not flags & 1 and rel != 0:
            raise CtdError("CTD_E_FORMAT", "%s: rel_axis %d without the relative flag" % (aw, rel))
        if nn == 0:
            raise CtdError("CTD_E_FORMAT", "%s: node_count 0" % aw)
        mark(r.pos, "%s.axis[%d].nodes" % (where, d))
        nodes = r.f64s(nn, "nodes")
        kx = ky = ()
        if flags & 1:
            mark(r.pos, "%s.axis[%d].knots" % (where, d))
            nk = r.u32("knot_count")
            if nk == 0:
                raise CtdError("CTD_E_FORMAT", "%s: knot_count 0" % aw)
            kx = r.f64s(nk, "knot_x")
            ky = r.f64s(nk, "knot_y")
        axes.append(Axis(name, unit, wcode, wa, nodes, lo, hi,
                         rel if flags & 1 else None, kx, ky, cubic=flags & 2))
        a = axes[-1]
        if wcode > NEGLOG or not warp_param_ok(wcode, wa):
            raise CtdError("CTD_E_FORMAT", "%s: warp %d with parameter %r" % (aw, wcode, wa))
    # Semantic checks after the records are parsed (the spec does not order
    # them against each other; each hostile file breaks exactly one rule).
    for d, a in enumerate(axes):
        aw = "%s axis %d" % (where, d)
        _check_nodes(aw, a)
        if not (a.nodes[0] <= a.clamp_lo <= a.clamp_hi <= a.nodes[-1]):
            raise CtdError("CTD_E_FORMAT", "%s: clamp range outside the nodes" % aw)
        if a.rel_axis is not None:
            if a.rel_axis == d or a.rel_axis >= rank or axes[a.rel_axis].rel_axis is not None:
                raise CtdError("CTD_E_FORMAT", "%s: bad rel_axis %d" % (aw, a.rel_axis))
            for j in range(len(a.knot_x)):
                if not (math.isfinite(a.knot_x[j]) and math.isfinite(a.knot_y[j])
                        and a.knot_y[j] > 0 and (j == 0 or a.knot_x[j] > a.knot_x[j - 1])):
                    raise CtdError("CTD_E_NODES", "%s: knot %d" % (aw, j))
    prod = nch
    for a in axes:
        prod *= len(a.nodes)
    if prod >= 1 << 64:
        raise CtdError("CTD_E_LIMIT", "%s: shape product overflows 64 bits" % where)
    if prod != nvalues:
        raise CtdError("CTD_E_FORMAT", "%s: value_count %d differs from the shape product %d"
                       % (where, nvalues, prod))
    if nvalues > lim["max_values"]:
        raise CtdError("CTD_E_LIMIT", "%s: %d values above the limit" % (where, nvalues))
    if nvalues * ESIZE[dtype] != s2:
        raise CtdError("CTD_E_FORMAT", "%s: payload_size %d for %d values" % (where, s2, nvalues))
    meta = []
    for m in range(nmeta):
        mark(r.pos, "%s.meta[%d]" % (where, m))
        k = r.string("metadata key %d" % m)
        v = r.string("metadata value %d" % m, text=True)
        if meta and not (meta[-1][0].encode() < k.encode()):
            raise CtdError("CTD_E_FORMAT", "%s: metadata key %r not after %r"
                           % (where, k, meta[-1][0]))
        meta.append((k, v))
    if r.pos != r.end:
        raise CtdError("CTD_E_FORMAT", "%s: %d bytes after the last record" % (where, r.end - r.pos))
    mark(o2, "%s.payload" % where)
    fmt = "<%d%s" % (nvalues, "f" if dtype == F32 else "d")
    values = list(struct.unpack_from(fmt, b, o2))
    for k, v in enumerate(values):
        if not math.isfinite(v):
            raise CtdError("CTD_E_VALUE", "%s: value %d is %r" % (where, k, v))
    return Table(tid, dtype, axes, channels, values, meta, encodings)


# ---- writer (section 9) ----------------------------------------------------------

def _str(s):
    b = s.encode("utf-8") if isinstance(s, str) else bytes(s)
    return struct.pack("<H", len(b)) + b


def encode_descriptor(t):
    rank = len(t.axes) if t.rank is None else t.rank
    nch = len(t.channels) if t.channel_count is None else t.channel_count
    nmeta = len(t.meta) if t.meta_count is None else t.meta_count
    nvalues = len(t.values) if t.value_count is None else t.value_count
    out = [struct.pack("<BBHIQ", t.dtype, rank, nch, nmeta, nvalues), _str(t.id)]
    for c, ch in enumerate(t.channels):
        out += [_str(ch), struct.pack("<B", t.encodings[c] if c < len(t.encodings) else 0)]
    for a in t.axes:
        rel = a.rel_axis is not None
        out += [_str(a.name), _str(a.unit),
                struct.pack("<BBHIddd", a.warp, (1 if rel else 0) | (2 if a.cubic else 0),
                            a.rel_axis if rel else 0,
                            len(a.nodes), a.warp_a, a.clamp_lo, a.clamp_hi),
                struct.pack("<%dd" % len(a.nodes), *a.nodes)]
        if rel:
            out += [struct.pack("<I", len(a.knot_x)),
                    struct.pack("<%dd" % len(a.knot_x), *a.knot_x),
                    struct.pack("<%dd" % len(a.knot_y), *a.knot_y)]
    for k, v in t.meta:
        out += [_str(k), _str(v)]
    return b"".join(out)


def encode_payload(t):
    return struct.pack("<%d%s" % (len(t.values), "f" if t.dtype == F32 else "d"), *t.values)


def _align(x):
    return (x + ALIGN - 1) // ALIGN * ALIGN


def lowest_minor(tables):
    """The minor a writer must declare (section 11)."""
    if any(len(t.axes) > 4 for t in tables):
        return MINOR_RANK5
    return MINOR_CUBIC if any(a.cubic for t in tables for a in t.axes) else 0


def encode(f):
    descs = [encode_descriptor(t) for t in f.tables]
    pays = [encode_payload(t) for t in f.tables]
    pos = _align(HEADER_SIZE + DIRENT_SIZE * len(f.tables))
    place = []
    for d, p in zip(descs, pays):
        do = pos
        po = _align(do + len(d))
        pos = _align(po + len(p))
        place.append((do, po))
    total = place[-1][1] + len(pays[-1])
    buf = bytearray(total)
    dirb = bytearray()
    for (do, po), d, p in zip(place, descs, pays):
        buf[do:do + len(d)] = d
        buf[po:po + len(p)] = p
        dirb += struct.pack("<QQQQIIQ", do, len(d), po, len(p), crc32(d), crc32(p), 0)
    buf[HEADER_SIZE:HEADER_SIZE + len(dirb)] = dirb
    head = MAGIC + struct.pack("<HHIQIIQII", MAJOR, f.minor, HEADER_SIZE, total, len(f.tables),
                               0, HEADER_SIZE, DIRENT_SIZE, crc32(bytes(dirb))) + bytes(12)
    buf[:60] = head
    buf[60:64] = struct.pack("<I", crc32(head))
    return bytes(buf)


# ---- evaluation (section 7) --------------------------------------------------------

def _rel_factor(a, y):
    kx, ky = a.knot_x, a.knot_y
    if not y > kx[0]:
        return ky[0]
    if y >= kx[-1]:
        return ky[-1]
    j = max(i for i in range(len(kx)) if kx[i] <= y)
    return ky[j] + (ky[j + 1] - ky[j]) * (y - kx[j]) / (kx[j + 1] - kx[j])


def decode_value(enc, v):
    if enc == ENC_LOG1M:
        return -math.expm1(-v)
    if enc == ENC_LOG:
        return math.exp(v)
    return v


def _stencil(a, x):
    """Nodes and weights of one axis at the clamped x (sections 7.1, 7.2)."""
    n = len(a.nodes)
    if n == 1:
        return [(0, 1.0)]
    i = 0
    while i < n - 2 and a.nodes[i + 1] <= x:
        i += 1
    wn = [warp(a.warp, a.warp_a, v) for v in a.nodes]
    w = min(max(warp(a.warp, a.warp_a, x), wn[0]), wn[-1])
    if a.cubic and n >= 4:
        j0 = min(max(i - 1, 0), n - 4)
        out = []
        for j in range(j0, j0 + 4):
            num = den = 1.0
            for k in range(j0, j0 + 4):
                if k != j:
                    num *= w - wn[k]
                    den *= wn[j] - wn[k]
            out.append((j, num / den))
        return out
    s = min(max((w - wn[i]) / (wn[i + 1] - wn[i]), 0.0), 1.0)
    return [(i, 1.0 - s), (i + 1, s)]


def evaluate(t, coords):
    """Returns (channel values, clamp bit mask) at absolute coordinates: the
    stored values interpolated, then decoded by each channel's encoding."""
    if any(a.cubic for a in t.axes):
        return _evaluate_cubic(t, coords)
    xs, flags = _clamped(t, coords)
    cells = []
    for a, x in zip(t.axes, xs):
        n = len(a.nodes)
        if n == 1:
            cells.append((0, 0.0))
            continue
        i = 0
        while i < n - 2 and a.nodes[i + 1] <= x:
            i += 1
        w0, w1 = warp(a.warp, a.warp_a, a.nodes[i]), warp(a.warp, a.warp_a, a.nodes[i + 1])
        s = (warp(a.warp, a.warp_a, x) - w0) / (w1 - w0)
        cells.append((i, min(max(s, 0.0), 1.0)))
    shape, nch = t.shape(), len(t.channels)
    out = [0.0] * nch
    for corner in range(1 << len(t.axes)):
        wgt, idx = 1.0, 0
        for d, (i, s) in enumerate(cells):
            bit = corner >> d & 1
            if bit and shape[d] == 1:
                wgt = 0.0
                break
            wgt *= s if bit else 1.0 - s
            idx = idx * shape[d] + i + bit
        if wgt:
            for c in range(nch):
                out[c] += wgt * t.values[idx * nch + c]
    return [decode_value(t.encodings[c], out[c]) for c in range(nch)], flags


def _clamped(t, coords):
    flags, xs = 0, []
    for d, a in enumerate(t.axes):
        x = coords[d]
        if a.rel_axis is not None:
            x = x / _rel_factor(a, coords[a.rel_axis])
        if x < a.clamp_lo:
            x, flags = a.clamp_lo, flags | 1 << d
        elif x > a.clamp_hi or math.isnan(x):
            x, flags = a.clamp_hi, flags | 1 << d
        xs.append(x)
    return xs, flags


def _evaluate_cubic(t, coords):
    """Section 7.3: tensor product of the per-axis stencils, limited to the
    stencil's [min, max] per channel, then decoded."""
    xs, flags = _clamped(t, coords)
    st = [_stencil(a, x) for a, x in zip(t.axes, xs)]
    shape, nch = t.shape(), len(t.channels)
    out = []
    for c in range(nch):
        total, vals = 0.0, []
        stack = [(0, 1.0, 0)]            # (axis, weight so far, flat index so far)
        while stack:
            d, wgt, idx = stack.pop()
            if d == len(st):
                v = t.values[idx * nch + c]
                vals.append(v)
                total += wgt * v
                continue
            for j, l in st[d]:
                stack.append((d + 1, wgt * l, idx * shape[d] + j))
        total = min(max(total, min(vals)), max(vals))
        out.append(decode_value(t.encodings[c], total))
    return out, flags


def summary(f):
    lines = []
    for t in f.tables:
        enc = ["", "(log1m)", "(log)"]
        lines.append("table %s: %s, %d values, channels %s" % (
            t.id, "f32" if t.dtype == F32 else "f64", len(t.values),
            ",".join(c + enc[e] for c, e in zip(t.channels, t.encodings))))
        for a in t.axes:
            rel = (" cubic" if a.cubic else "") + (" relative to axis %d (%d knots)" % (a.rel_axis, len(a.knot_x)) \
                if a.rel_axis is not None else "")
            lines.append("  axis %s [%s] warp %d a=%r: %d nodes %r..%r, clamp [%r, %r]%s" % (
                a.name, a.unit, a.warp, a.warp_a, len(a.nodes), a.nodes[0], a.nodes[-1],
                a.clamp_lo, a.clamp_hi, rel))
        for k, v in t.meta:
            lines.append("  %s = %s" % (k, v))
    return "\n".join(lines)


def main(argv):
    bad = 0
    for path in argv[1:]:
        with open(path, "rb") as fh:
            data = fh.read()
        try:
            f = decode(data)
        except CtdError as e:
            print("%s: %s (%s)" % (path, e.code, e.detail))
            bad = 1
            continue
        print("%s: ok, %d tables\n%s" % (path, len(f.tables), summary(f)))
    return bad


if __name__ == "__main__":
    sys.exit(main(sys.argv))
