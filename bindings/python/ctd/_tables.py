"""Tables and files: ctd.load / ctd.loads / ctd.save / ctd.generate and the
Table class wrapping a const ctd_table*.

Ownership: a Table from ctd.load keeps its file handle alive (the C file owns
the table); a Table from ctd.generate owns its ctd_table and frees it when
collected.  ctd.save copies every table into a fresh ctd_file, so the
caller's Tables are never handed to C ownership.  Everything a Table returns
(axes, values, metadata) is a Python/numpy copy.
"""
import ctypes
import math
import os
from collections.abc import Mapping

import numpy as np

from . import _lib as L
from ._util import all_finite, as_real, column, out_array, run_chunked


class _File:
    """Owns a ctd_file*; freed when the last Table referencing it dies."""

    def __init__(self):
        self.ptr = L.ctd_file_new()
        if not self.ptr:
            raise MemoryError("ctd_file_new")

    def __del__(self):
        ptr, self.ptr = getattr(self, "ptr", None), None
        if ptr:
            L.ctd_file_free(ptr)


class Table:
    """One table: id, channels, axes, meta, eval()."""

    def __init__(self, ptr, owner):
        # owner: a _File keeping ptr alive, or None when this object owns ptr.
        self._ptr = ptr
        self._owner = owner
        self._owns = owner is None
        self._rank = L.ctd_table_rank(ptr)
        self._nch = L.ctd_table_nchannels(ptr)
        self._axis_names = tuple(L.dec(self._axis(d).name) for d in range(self._rank))

    def __del__(self):
        if getattr(self, "_owns", False) and self._ptr:
            L.ctd_table_free(self._ptr)
            self._ptr = None

    def _axis(self, d):
        ax = L.Axis()
        L.check(L.ctd_table_axis(self._ptr, d, ctypes.byref(ax)), "ctd_table_axis")
        return ax

    # --- description ---------------------------------------------------
    @property
    def id(self):
        return L.dec(L.ctd_table_id(self._ptr))

    @property
    def dtype(self):
        return "f32" if L.ctd_table_dtype(self._ptr) == L.CTD_F32 else "f64"

    @property
    def rank(self):
        return self._rank

    @property
    def channels(self):
        """Channel names, in the order of the trailing axis of eval()."""
        return tuple(L.dec(L.ctd_table_channel(self._ptr, i)) for i in range(self._nch))

    @property
    def axis_names(self):
        return self._axis_names

    @property
    def shape(self):
        """Node counts per axis followed by the channel count."""
        return tuple(int(self._axis(d).n) for d in range(self._rank)) + (self._nch,)

    @property
    def axes(self):
        """dict axis name -> copy of its node positions (physical units;
        a relative axis gives the stored, relative nodes)."""
        out = {}
        for d in range(self._rank):
            ax = self._axis(d)
            out[L.dec(ax.name)] = np.ctypeslib.as_array(ax.nodes, shape=(ax.n,)).copy()
        return out

    @property
    def axis_info(self):
        """Full axis records: list of dicts (name, unit, warp, warp_a, interp
        ("linear" or "cubic"), nodes, clamp, and rel_axis / rel_x / rel_y for
        relative axes)."""
        out = []
        for d in range(self._rank):
            ax = self._axis(d)
            rec = {"name": L.dec(ax.name), "unit": L.dec(ax.unit),
                   "warp": L.WARP_NAMES.get(ax.warp, ax.warp), "warp_a": ax.warp_a,
                   "interp": "cubic" if ax.interp == 3 else "linear",
                   "nodes": np.ctypeslib.as_array(ax.nodes, shape=(ax.n,)).copy(),
                   "clamp": (ax.clamp_lo, ax.clamp_hi)}
            if ax.rel_n > 0:
                rec["rel_axis"] = self._axis_names[ax.rel_axis]
                rec["rel_x"] = np.ctypeslib.as_array(ax.rel_x, shape=(ax.rel_n,)).copy()
                rec["rel_y"] = np.ctypeslib.as_array(ax.rel_y, shape=(ax.rel_n,)).copy()
            out.append(rec)
        return out

    @property
    def meta(self):
        """dict of the metadata key/value strings (sorted by key)."""
        out = {}
        k, v = ctypes.c_char_p(), ctypes.c_char_p()
        for i in range(L.ctd_table_meta_count(self._ptr)):
            L.check(L.ctd_table_meta_at(self._ptr, i, ctypes.byref(k), ctypes.byref(v)),
                    "ctd_table_meta_at")
            out[L.dec(k.value)] = L.dec(v.value)
        return out

    @property
    def values(self):
        """Copy of the node values, shape axes + (channels,)."""
        n = L.ctd_table_value_count(self._ptr)
        out = np.empty(n, dtype=np.float64)
        # a copy as double, whether the table holds float (f32) or double
        L.check(L.ctd_table_values_copy(self._ptr, 0, n, out.ctypes.data), "ctd_table_values_copy")
        return out.reshape(self.shape)

    def __repr__(self):
        return "<ctd.Table %r axes=%s channels=%s>" % (
            self.id, dict(zip(self._axis_names, self.shape)), list(self.channels))

    # --- lookup --------------------------------------------------------------
    def eval(self, return_clamped=False, threads=None, out=None, **coords):
        """The table's lookup (multilinear, cubic along the axes that are:
        spec/ctd-format.md 7).  Keyword arguments are the axis names (all of
        them), each an array broadcast against the others; returns float64
        of shape broadcast + (nchannels,).  return_clamped=True also returns
        a uint32 array (broadcast shape) with bit d set where coordinate d
        was clamped to the table's range.  out: optional preallocated
        C-contiguous float64 array of the result's shape, filled and
        returned.  Inputs that are already float64 C-contiguous arrays of the
        broadcast shape are read in place (no copy).  Runs
        ctd_table_eval_columns on up to `threads` threads (None: the CPUs
        available)."""
        names = self._axis_names
        extra = sorted(set(coords) - set(names))
        missing = [n for n in names if n not in coords]
        if extra or missing:
            raise TypeError("table %r takes the axes %s (missing %s, unknown %s)"
                            % (self.id, list(names), missing, extra))
        has_cols = L.ctd_table_eval_columns is not None
        # With columns, each thread checks its own slices for NaN and inf
        # before its C call (the check is a pass over every input).
        arrays = [as_real(coords[n], n, copy=False, check=not has_cols) for n in names]
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
        n = math.prod(shape)
        rank, nch, ptr = self._rank, self._nch, self._ptr
        res = out_array(out, shape + (nch,))
        clamped = np.empty(n, dtype=np.uint32) if return_clamped else None
        po = res.ctypes.data
        pc = clamped.ctypes.data if clamped is not None else None
        bad = []
        if has_cols:
            cols = [column(a, shape) for a in arrays]   # alive until the call returns
            pcols = [c.ctypes.data for c in cols]
            arr_t = ctypes.c_void_p * rank
            f = L.ctd_table_eval_columns

            def call(a, b):
                for name, c in zip(names, cols):
                    if not all_finite(c[a:b]):
                        bad.append(name)
                        return -1
                cp = arr_t(*[q + 8 * a for q in pcols])
                return f(ptr, b - a, cp, po + 8 * a * nch,
                         None if pc is None else pc + 4 * a)
            where = "ctd_table_eval_columns"
        else:
            pts = np.empty((n, rank), dtype=np.float64)
            for d, a in enumerate(arrays):
                pts[:, d] = np.broadcast_to(a, shape).reshape(-1)
            pp = pts.ctypes.data
            f = L.ctd_table_eval_batch

            def call(a, b):
                return f(ptr, b - a, pp + 8 * a * rank, po + 8 * a * nch,
                         None if pc is None else pc + 4 * a)
            where = "ctd_table_eval_batch"
        if n:
            status = run_chunked(n, threads, call)
            if bad:
                raise ValueError("%s: contains NaN or infinity" % bad[0])
            L.check(status, where)
        if return_clamped:
            return res, clamped.reshape(shape)
        return res


def _read(fill, where):
    f = _File()
    rc = fill(f.ptr)
    if rc != 0:
        raise L.CtdError(rc, where, L.dec(L.ctd_file_detail(f.ptr)))
    out = {}
    for i in range(L.ctd_file_count(f.ptr)):
        t = Table(L.ctd_file_at(f.ptr, i), f)
        out[t.id] = t
    return out


def load(path):
    """Reads and validates a .ctd file: dict id -> Table.  Raises CtdError
    (with ctd_file_detail) on any problem with the file."""
    p = L.enc(os.fsdecode(os.fspath(path)))
    return _read(lambda fp: L.ctd_file_read(fp, p), "ctd_file_read(%s)" % os.fspath(path))


def loads(data):
    """Like load() for the bytes of a file."""
    data = bytes(data)
    return _read(lambda fp: L.ctd_file_read_mem(fp, data, len(data)), "ctd_file_read_mem")


def _copy(t):
    """A new ctd_table* with t's description, values and metadata."""
    rank, nch = t._rank, t._nch
    axes = (L.Axis * rank)()
    for d in range(rank):
        L.check(L.ctd_table_axis(t._ptr, d, ctypes.byref(axes[d])), "ctd_table_axis")
    chans = (ctypes.c_char_p * nch)(*[L.ctd_table_channel(t._ptr, i) for i in range(nch)])
    new = ctypes.c_void_p()
    L.check(L.ctd_table_create(ctypes.byref(new), L.ctd_table_id(t._ptr),
                               L.ctd_table_dtype(t._ptr), rank, axes, nch, chans),
            "ctd_table_create")
    try:
        n = L.ctd_table_value_count(t._ptr)
        if n != L.ctd_table_value_count(new):
            raise L.CtdError(-8, "copy of table %r" % t.id)
        for ch in range(nch):  # the stored values are encoded: keep each channel's encoding
            L.check(L.ctd_table_set_encoding(new, ch, L.ctd_table_encoding(t._ptr, ch)),
                    "ctd_table_set_encoding")
        # the new table, being filled, holds double; t may hold float (f32)
        L.check(L.ctd_table_values_copy(t._ptr, 0, n, L.ctd_table_values(new)),
                "ctd_table_values_copy")
        for key, value in t.meta.items():
            L.check(L.ctd_table_meta_set(new, L.enc(key), L.enc(value)), "ctd_table_meta_set")
    except BaseException:
        L.ctd_table_free(new)
        raise
    return new


def save(tables, path):
    """Writes tables (a Table, a mapping id -> Table or an iterable of
    Tables) to path atomically (ctd_file_write)."""
    if isinstance(tables, Table):
        tables = [tables]
    elif isinstance(tables, Mapping):
        for key, t in tables.items():
            if isinstance(t, Table) and key != t.id:
                raise ValueError("save: key %r holds table %r (a file names each table by "
                                 "its id; use {%r: ...})" % (key, t.id, t.id))
        tables = list(tables.values())
    else:
        tables = list(tables)
    for t in tables:
        if not isinstance(t, Table):
            raise TypeError("save: expected ctd.Table, got %r" % type(t).__name__)
    f = _File()
    for t in tables:
        L.check(L.ctd_file_add(f.ptr, _copy(t)), "ctd_file_add")  # takes ownership
    p = os.fspath(path)
    why = ctypes.create_string_buffer(512)
    L.check(L.ctd_file_write(f.ptr, L.enc(os.fsdecode(p)), why, len(why)),
            "ctd_file_write(%s)" % p, L.dec(why.value))


_INTERP = {"linear": 1, "cubic": 3}  # ctd_axis_override.interp (0: the preset's)


def _names(fn, id):
    """The library's NULL-terminated list fn(id) (ctd_gen_axes, ctd_gen_methods)
    as a tuple, or None for a table the generators do not know."""
    p = fn(L.enc(id)) if isinstance(id, str) else None
    if not p:
        return None
    out, i = [], 0
    while p[i] is not None:
        out.append(L.dec(p[i]))
        i += 1
    return tuple(out)


def _override(name, spec):
    o = L.AxisOverride(L.enc(name), math.nan, math.nan, 0, -1, 0.0)
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"lo", "hi", "n", "warp", "warp_a", "interp"}
        if unknown:
            raise TypeError("override %r: unknown keys %s" % (name, sorted(unknown)))
        lo, hi, n = spec.get("lo"), spec.get("hi"), spec.get("n")
        warp = spec.get("warp")
        if warp is not None:
            if isinstance(warp, str):
                if warp not in L.WARPS:
                    raise ValueError("override %r: unknown warp %r" % (name, warp))
                warp = L.WARPS[warp]
            o.warp = int(warp)
            o.warp_a = float(spec.get("warp_a", 0.0))
        interp = spec.get("interp")
        if interp is not None:
            if interp not in _INTERP:
                raise ValueError("override %r: interp must be 'linear' or 'cubic', not %r"
                                 % (name, interp))
            o.interp = _INTERP[interp]
    elif isinstance(spec, (tuple, list)) and len(spec) == 3:
        lo, hi, n = spec
    elif isinstance(spec, int) and not isinstance(spec, bool):
        lo, hi, n = None, None, spec
    else:
        raise TypeError("override %r: expected dict, (lo, hi, n) or n" % name)
    for key, v in (("lo", lo), ("hi", hi)):
        if v is not None:
            v = float(v)
            if math.isnan(v):
                raise ValueError("override %r: %s is NaN" % (name, key))
            setattr(o, key, v)
    if n is not None:
        if int(n) < 1:
            raise ValueError("override %r: n must be >= 1" % name)
        o.n = int(n)
    return o


def generate(id, range="compact", overrides=None, threads=0, method=None, dtype="f64",
             tol=0.0, command=None, progress=None, cert_points=0):
    """Generates table id ("g1", "renorm", "conv", "lobe") in-process with
    ctd_generate and returns it as a Table.  overrides: dict axis name ->
    {"lo", "hi", "n", "warp", "warp_a", "interp"} (any subset; interp "linear" or
    "cubic"), (lo, hi, n) or n.
    progress: optional callable(stage, fraction) called from this thread.
    cert_points: the number of random points of the table's certificate
    (its recorded error; ctdgen --cert-points): 0 the table's preset, else 16
    to 1000000 (fewer: faster, the error measured more coarsely)."""
    axes = _names(L.ctd_gen_axes, id)       # None: ctd_generate says CTD_E_NOTFOUND
    methods = _names(L.ctd_gen_methods, id)
    if range not in (None, "hp17", "default", "compact"):
        raise ValueError("generate: range must be 'hp17', 'default' or 'compact', not %r"
                         % (range,))
    if methods and method is not None and method not in methods:
        listed = methods[0] if len(methods) == 1 else \
            "%s or %s" % (", ".join(methods[:-1]), methods[-1])
        raise ValueError("generate: table %r has method%s %s, not %r"
                         % (id, "s" if len(methods) > 1 else "", listed, method))
    if dtype not in ("f32", "f64"):
        raise ValueError("generate: dtype must be 'f32' or 'f64', not %r" % (dtype,))
    if int(threads) < 0:
        raise ValueError("generate: threads must be >= 0 (0: every CPU), not %r" % (threads,))
    tol = float(tol)
    if not (0.0 <= tol <= 1.0):
        raise ValueError("generate: tol must be a number in [0, 1] (0: the preset's "
                         "target), not %r" % (tol,))
    for name in (overrides or {}):
        if axes and name not in axes:
            raise ValueError("generate: table %r has no axis %r (its axes: %s)"
                             % (id, name, ", ".join(axes)))
    opts = L.GenOpts()
    L.ctd_gen_opts_init(ctypes.byref(opts))
    opts.size = ctypes.sizeof(L.GenOpts)
    keep = []
    opts.range = L.enc(range)
    opts.method = L.enc(method)
    opts.dtype = L.CTD_F32 if dtype == "f32" else L.CTD_F64
    opts.threads = int(threads)
    opts.tol = tol
    opts.command = L.enc(command)
    if isinstance(cert_points, bool) or int(cert_points) != cert_points or cert_points < 0:
        raise ValueError("generate: cert_points must be 0 (the table's preset) or an integer "
                         "from 16 to 1000000, not %r" % (cert_points,))
    opts.cert_points = int(cert_points)
    ovs = [_override(k, v) for k, v in (overrides or {}).items()]
    if ovs:
        arr = (L.AxisOverride * len(ovs))(*ovs)
        keep.append(arr)
        opts.n_overrides = len(ovs)
        opts.overrides = ctypes.cast(arr, ctypes.POINTER(L.AxisOverride))
    errors = []
    if progress is not None:
        def cb(user, stage, fraction):
            try:
                progress(L.dec(stage), fraction)
            except BaseException as e:  # cannot unwind through C
                errors.append(e)
        cfn = L.PROGRESS_FN(cb)
        keep.append(cfn)
        opts.progress = cfn
    out = ctypes.c_void_p()
    why = ctypes.create_string_buffer(512)
    opts.detail, opts.detail_size = ctypes.addressof(why), len(why)
    rc = L.ctd_generate(L.enc(id), ctypes.byref(opts), ctypes.byref(out))
    if errors:
        if rc == 0 and out.value:
            L.ctd_table_free(out)
        raise errors[0]
    L.check(rc, "ctd_generate(%s)" % id, L.dec(why.value))
    return Table(out.value, None)
