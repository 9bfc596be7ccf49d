"""ctd.mitsuba: the two-scale BRDF as a Mitsuba 3 BSDF plugin.

    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")            # or scalar_rgb, *_spectral
    import ctd.mitsuba
    ctd.mitsuba.register()                   # BSDF "ctd" of the current variant
    bsdf = mi.load_dict({"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03,
                         "b": 1.5, "c": 2.5, "eta": [1.98, 1.76, 1.66],
                         "k": [3.74, 3.29, 2.87]})

Evaluation, sampling and the density are libctd's per-lane routines
(ctd_brdf_plan_eval_pdf_lanes, ctd_brdf_plan_sample_lanes): Mitsuba's
float32 component arrays are read in place (numpy views of the evaluated
Dr.Jit arrays), each lane with its own material fields (textures) and
wavelengths (spectral variants), inactive lanes skipped.  The BSDF is
one-sided like Mitsuba's conductors (zero when either direction is below
the surface; wrap it in "twosided" for both sides).

Parameters (lengths in micrometres, as ctd.Material):
    beta, p, sigma_s, b, c   floats, or Mitsuba textures (read with eval_1)
    eta, k, albedo     a float, 3 values (one per RGB wavelength), or a
                       texture (an RGB texture gives one value per channel
                       in RGB variants, one per wavelength in spectral ones)
    q_scale            Q = q_scale F (0 means 1, ctd's default)
    lobes              "all" (default), "specular", "diffraction",
                       "diffuse" or a sum such as "specular+diffuse"
    tables             path of a .ctd file (default: $CTD_TABLES, else the
                       source tree's tables/ctd-default.ctd); loaded once
                       per process and path
    wavelengths        RGB variants: the three wavelengths in um (default
                       0.645, 0.526, 0.444)

Sampling and the density come from a plan's proposal (its sampling tables).
An untextured BSDF uses its own material's plan, exactly.  Textured lanes
are evaluated with their own values; their proposal is the plan of the
material with the textured values rounded to a grid (PROPOSAL_STEP apart in
the logarithm), one plan per grid cell that occurs, so that any texture
makes a bounded number of plans.  The rounding is a function of the lane's
values alone, so sample and pdf agree and the estimate stays unbiased; it
changes only the variance.
"""
import collections
import ctypes
import math
import os
import threading
import warnings

import numpy as np

from . import _lib as L
from ._brdf import BrdfPlan, Material, _lobe_mask
from ._tables import load
from ._util import default_threads

RGB_WAVELENGTHS_UM = (0.645, 0.526, 0.444)
# The spectral variants' plans: four wavelengths standing for the lanes'
# own (the proposal's diffraction lobe width is that of these).
SPECTRAL_PLAN_UM = (0.45, 0.52, 0.59, 0.66)
# Textured fields: the proposal grid, in ln(value) (ln(c - 1) for c): fine for
# the fields that shape the lobes, coarser for those that only weigh them.
PROPOSAL_STEP = {"beta": 0.08, "p": 0.08, "sigma_s": 0.15, "b": 0.15, "c": 0.15,
                 "eta": 0.15, "k": 0.3, "albedo": 0.3}
MAX_PLANS = 4096              # plans kept (least recently used dropped)
FIELDS = ("beta", "p", "sigma_s", "b", "c", "eta", "k", "albedo")
SPECTRAL_FIELDS = ("eta", "k", "albedo")

_lock = threading.Lock()
_tables = {}                  # absolute path -> dict from ctd.load
_plans = collections.OrderedDict()  # key -> BrdfPlan (sampling tables made)
_classes = {}                 # Mitsuba variant -> BSDF class


def default_tables_path():
    """$CTD_TABLES, else tables/ctd-default.ctd of the source tree this
    package sits in."""
    env = os.environ.get("CTD_TABLES")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "..", "tables", "ctd-default.ctd"))


def tables(path=None):
    """The tables of the file at path (default_tables_path() when None),
    read once per process and path."""
    path = os.path.abspath(path or default_tables_path())
    with _lock:
        t = _tables.get(path)
    if t is None:
        if not os.path.exists(path):
            raise FileNotFoundError("ctd.mitsuba: no table file at %s (set the BSDF's 'tables' "
                                    "parameter or $CTD_TABLES)" % path)
        t = load(path)
        with _lock:
            t = _tables.setdefault(path, t)
    return t


def plan(path, material_args, wavelengths_um, lobes, quiet=False, lanes=False):
    """The cached ctd.BrdfPlan (with its sampling tables) of a material
    given as a tuple of ctd.Material keyword items, lobes a CTD_LOBE_* mask,
    made with CTD_PLAN_LANES when lanes; None when libctd rejects the
    material (a warning says why unless quiet)."""
    key = (path, material_args, tuple(wavelengths_um), lobes, bool(lanes))
    with _lock:
        pl = _plans.get(key, False)
        if pl is not False:
            _plans.move_to_end(key)
            return pl
    kw = dict(material_args)
    try:
        names = [x for x, bit in L.LOBES.items() if x != "all" and lobes & bit]
        pl = BrdfPlan(tables(path), Material(**kw), list(wavelengths_um), names, lanes=lanes,
                      sampling=True)
    except (L.CtdError, ValueError) as e:
        if not quiet:
            warnings.warn("ctd.mitsuba: material %r rejected (%s); it reflects nothing" % (kw, e))
        pl = None
    with _lock:
        # a plan another thread made meanwhile wins: every caller gets one object
        pl = _plans.setdefault(key, pl)
        while len(_plans) > MAX_PLANS:
            _plans.popitem(last=False)
    return pl


def clear_caches():
    """Drops the cached plans and tables (they are remade on demand)."""
    with _lock:
        _plans.clear()
        _tables.clear()


# --- the numpy core: per-lane calls --------------------------------------------

_F = {}


def _c(name):
    f = _F.get(name)
    if f is None:
        f = _F[name] = L.fn(name)
    return f


_pool = None
MIN_CHUNK = 4096              # points per thread, at least


def _run(n, call):
    """call(start, stop) -> status over [0, n), split over a persistent pool
    of default_threads() threads (ctypes releases the GIL during C calls);
    the first non-zero status."""
    global _pool
    k = min(default_threads(), n // MIN_CHUNK)
    if k <= 1:
        return call(0, n)
    if _pool is None:
        import concurrent.futures
        with _lock:
            if _pool is None:
                _pool = concurrent.futures.ThreadPoolExecutor(default_threads(),
                                                              "ctd.mitsuba")
    b = [n * i // k for i in range(k + 1)]
    futs = [_pool.submit(call, b[i], b[i + 1]) for i in range(1, k)]
    rc = [call(b[0], b[1])] + [f.result() for f in futs]
    return next((r for r in rc if r != 0), 0)


def _check(rc, what):
    # CTD_E_DOMAIN: a direction at or below the horizon, zeroed by C.
    if rc not in (0, L.CTD_E_DOMAIN):
        L.check(rc, what)


# ctd_material as a numpy record: per-lane materials whose spectral arrays
# (eta_wl, k_wl, albedo_wl) point at rows of (n, nw) arrays.
MATERIAL_DTYPE = np.dtype([("size", np.uint64)] + [(f, np.float64) for f in FIELDS] +
                          [("eta_wl", np.uint64), ("k_wl", np.uint64),
                           ("albedo_wl", np.uint64), ("q_scale", np.float64)])
assert MATERIAL_DTYPE.itemsize == ctypes.sizeof(L.MaterialC)


class Lanes:
    """The inputs of one call for n lanes: wi, wo (3 component arrays each,
    float32 or float64, wo may be None), active (uint8 or None), params
    {field: float64 (n,)}, spectra {eta|k|albedo: float64 (n, nw)}, wl
    float64 (n, nw) um or None; base is the plan's material as keyword
    arguments (the fields of a lane that no array gives)."""

    def __init__(self, wi, wo=None, active=None, params=None, spectra=None, wl=None):
        self.wi, self.wo = wi, wo
        self.n = len(wi[0])
        self.f32 = wi[0].dtype == np.float32
        self.active = active
        self.params = params or {}
        self.spectra = spectra or {}
        self.wl = wl
        self.mats = None
        self.u = None

    def take(self, idx):
        """The lanes idx (an index array), as Lanes of their own (every one
        active, per-lane materials to be set again)."""
        t = Lanes([x[idx] for x in self.wi], None if self.wo is None else
                  [x[idx] for x in self.wo], None,
                  {k: np.ascontiguousarray(v[idx]) for k, v in self.params.items()},
                  {k: np.ascontiguousarray(v[idx]) for k, v in self.spectra.items()},
                  None if self.wl is None else np.ascontiguousarray(self.wl[idx]))
        if self.u is not None:
            t.u = [x[idx] for x in self.u]
        return t

    def plain(self):
        """The same directions (and u) with no material fields or
        wavelengths of their own: every lane the plan's material, for the
        density and the draws of a proposal, which do not depend on them."""
        t = Lanes(self.wi, self.wo, self.active)
        t.u = self.u
        return t

    def set_materials(self, base, nw):
        """Per-lane materials for the spectra (rows of self.spectra), the
        other fields those of base (a ctd.Material keyword dict)."""
        if not self.spectra:
            return
        n = self.n
        m = np.zeros(n, dtype=MATERIAL_DTYPE)
        m["size"] = ctypes.sizeof(L.MaterialC)
        for f in FIELDS:
            v = base.get(f)
            if f in SPECTRAL_FIELDS and v is not None and np.ndim(v) > 0:
                v = np.asarray(v, dtype=np.float64)
                if f not in self.spectra:
                    # the plan's per-wavelength values, one row for every lane
                    self.spectra[f] = np.ascontiguousarray(np.broadcast_to(v, (n, nw)))
                v = 0.0
            m[f] = 0.0 if v is None else v
        m["q_scale"] = base.get("q_scale", 0.0)
        for f, a in self.spectra.items():
            a = self.spectra[f] = np.ascontiguousarray(a, dtype=np.float64)
            m[f + "_wl"] = a.ctypes.data + 8 * nw * np.arange(n, dtype=np.uint64)
        self.mats = m

    def struct(self, s, e, nw):
        """The ctd_brdf_lanes of lanes [s, e)."""
        ln = L.BrdfLanes()
        ln.size = ctypes.sizeof(L.BrdfLanes)
        ln.n = e - s
        ln.dtype = L.CTD_F32 if self.f32 else L.CTD_F64
        sz = 4 if self.f32 else 8
        for d in range(3):
            ln.wi[d] = self.wi[d].ctypes.data + sz * s
            if self.wo is not None:
                ln.wo[d] = self.wo[d].ctypes.data + sz * s
        ln.dir_stride = 1
        for f, a in self.params.items():
            setattr(ln, f, a.ctypes.data + 8 * s)
        ln.param_stride = 1
        if self.mats is not None:
            ln.materials = self.mats.ctypes.data + MATERIAL_DTYPE.itemsize * s
            ln.n_materials = e - s
        if self.wl is not None:
            ln.wavelength = self.wl.ctypes.data + 8 * nw * s
            ln.wl_stride = nw
        return ln


def _ptr(a, s, size):
    return None if a is None else a.ctypes.data + size * s


def _proposal_value(f, v, cell=False):
    """The proposal's value of field f for lane values v (float64 array):
    on a grid PROPOSAL_STEP[f] apart in ln v (ln(c - 1) for c), 0 kept at 0;
    NaN where v is outside the field's domain.  cell=True also returns the
    grid cell (a float array of integers, -inf for a value 0; one cell for
    albedos of 1 and above)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if f == "c":
            x = v - 1.0
        else:
            x = v
        h = PROPOSAL_STEP[f]
        k = np.round(np.log(x) / h)
        q = np.exp(k * h)
        if f in ("sigma_s", "k", "albedo"):
            q = np.where(x == 0.0, 0.0, q)
        if f == "albedo":
            q = np.minimum(q, 1.0)
            k = np.minimum(k, 0.0)
        if f == "c":
            q = q + 1.0
        q = np.where(np.isfinite(q) & (x >= 0.0), q, np.nan)
        return (q, k) if cell else q


def _group_key(cells, ok):
    """One integer per lane, equal for lanes of equal cells (a list of
    per-field cell arrays, _proposal_value's) and -1 where not ok: the cells
    combined in mixed radix (int16 when they fit, so that a stable argsort
    is a radix sort)."""
    key, span_all = np.zeros(len(ok), dtype=np.int64), 1
    for k in cells:
        kk = k[ok]
        fin = kk[np.isfinite(kk)]
        lo, hi = (fin.min(), fin.max()) if fin.size else (0.0, 0.0)
        with np.errstate(invalid="ignore"):
            code = np.where(ok & np.isfinite(k), k - lo + 1.0, 0.0).astype(np.int64)
        span = int(hi - lo) + 2                  # code 0: a value 0 (ln 0 = -inf)
        if span_all * span >= 2 ** 62:           # renumber the keys so far densely
            key = np.unique(key, return_inverse=True)[1].reshape(-1)
            span_all = int(key.max()) + 1
        key = key * span + code
        span_all *= span
    key = np.where(ok, key, -1)
    return key.astype(np.int16) if span_all < 2 ** 15 else key


class Model:
    """The material of one BSDF instance, independent of Mitsuba: constant
    parameters, plus per-lane fields and wavelengths given to each call.
    The numpy side of the plugin (and of its tests)."""

    def __init__(self, path, beta, p=1.0, sigma_s=0.0, b=None, c=None, eta=1.5, k=0.0,
                 albedo=0.0, q_scale=0.0, lobes="all", wavelengths=RGB_WAVELENGTHS_UM):
        self.path = os.path.abspath(path or default_tables_path())
        self.mask = _lobe_mask(lobes)
        self.lobes = lobes
        self.wl = tuple(float(x) for x in wavelengths)
        self.base = dict(beta=float(beta), p=float(p), sigma_s=float(sigma_s),
                         b=None if b is None else float(b), c=None if c is None else float(c),
                         q_scale=float(q_scale))
        self.spectral_args = {}
        for name, v in (("eta", eta), ("k", k), ("albedo", albedo)):
            a = np.atleast_1d(np.asarray(v, dtype=np.float64))
            if a.size not in (1, 3):
                raise ValueError("ctd.mitsuba: %s must be a float or 3 values" % name)
            self.spectral_args[name] = a
        Material(**self.kw(None))   # validates now
        self._warned = False

    def kw(self, nw):
        """The base material as ctd.Material keywords: 3-valued fields as
        arrays for the RGB plan (nw == 3), else their mean (spectral plans,
        whose lanes get their own values as per-lane spectra)."""
        kw = dict(self.base)
        for name, a in self.spectral_args.items():
            kw[name] = float(a[0]) if a.size == 1 else (a if nw == 3 else float(a.mean()))
        if kw["sigma_s"] <= 0:
            kw["b"] = kw["c"] = None
        return kw

    def per_wl(self):
        return any(a.size > 1 for a in self.spectral_args.values())

    def _key(self, kw):
        return tuple(sorted((k, tuple(v.tolist()) if isinstance(v, np.ndarray) else v)
                            for k, v in kw.items() if v is not None))

    def base_plan(self, wl):
        return plan(self.path, self._key(self.kw(len(wl))), wl, self.mask)

    def lanes_plan(self, wl):
        """The base material's plan made with CTD_PLAN_LANES: the values of
        textured lanes (each with its own fields) in one call."""
        return plan(self.path, self._key(self.kw(len(wl))), wl, self.mask, lanes=True)

    @staticmethod
    def textured(lanes):
        return any(f in lanes.params or f in lanes.spectra for f in FIELDS)

    def proposals(self, lanes, wl):
        """The plans whose proposals the lanes sample: ([(plan, None)], active)
        when one plan serves every lane that has one (active: uint8 or None,
        the lanes it serves), else ([(plan, lane indices)], None)."""
        fields = [f for f in FIELDS if f in lanes.params or f in lanes.spectra]
        if not fields:
            return [(self.base_plan(wl), None)], lanes.active
        n = lanes.n
        cols, cells = [], []
        for f in fields:
            v = lanes.params[f] if f in lanes.params else lanes.spectra[f].mean(axis=1)
            qf, kf = _proposal_value(f, v, cell=True)
            cols.append(qf)
            cells.append(kf)
        q = np.column_stack(cols)
        ok = np.isfinite(q).all(axis=1)
        if lanes.active is not None:
            ok &= lanes.active.view(bool)
        if not ok.any():
            return [], None
        # lanes grouped by their proposal's grid cells
        key = _group_key(cells, ok)
        order = np.argsort(key, kind="stable")
        ks = key[order]
        starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
        ends = np.r_[starts[1:], n]
        base = self.kw(len(wl))
        out = []
        for s0, e0 in zip(starts, ends):
            if ks[s0] < 0:
                continue
            i = order[s0]
            kw = dict(base)
            for j, f in enumerate(fields):
                kw[f] = float(q[i, j])
            if kw["sigma_s"] <= 0:
                kw["b"] = kw["c"] = None
            pl = plan(self.path, self._key(kw), wl, self.mask, quiet=True)
            if pl is not None:
                out.append((pl, order[s0:e0]))
        if len(out) == 1 and len(out[0][1]) == n:
            return [(out[0][0], None)], None
        if len(out) == 1:
            mask = np.zeros(n, dtype=np.uint8)
            mask[out[0][1]] = 1
            return [(out[0][0], None)], mask
        return out, None

    def _grouped(self, lanes, wl):
        """(groups, active, lanes_, order): the proposals' plans with their
        lanes (proposals), lanes_ the lanes or, with several plans, the
        lanes permuted so that each plan's are consecutive (order the
        permutation, else None), and active the lanes of lanes_ that a plan
        serves (uint8, or None: all)."""
        groups, act = self.proposals(lanes, wl)
        order = None
        if len(groups) > 1:
            order = np.concatenate([idx for _, idx in groups])
            lanes = lanes.take(order)
            lanes.set_materials(self.kw(len(wl)), len(wl))
            act = None
        return groups, act, lanes, order

    @staticmethod
    def _each(groups, lanes, act, call):
        """Runs call(plan_ptr, lanes, act, s, e) -> status over the lanes of
        each group's plan (consecutive, or all lanes with the mask act);
        the first status."""
        rc_all, s0 = 0, 0
        for pl, idx in groups:
            ptr, m = pl._sampling(), lanes.n if idx is None else len(idx)
            rc = _run(m, lambda s, e, s0=s0, ptr=ptr: call(ptr, lanes, act, s0 + s, s0 + e))
            rc_all = rc_all or rc
            s0 += m
        return rc_all

    def _values(self, lanes, act, wl, rho):
        """rho (lanes.n, nw) of the lanes, each with its own fields, from the
        base material's CTD_PLAN_LANES plan in one call over the active lanes
        (act, or all): (status per lane, CTD_E_DOMAIN when a lane's
        material is bad, else the first status)."""
        nw, f = len(wl), _c("ctd_brdf_plan_eval_pdf_lanes")
        st = np.zeros(lanes.n, dtype=np.intc)
        pl = self.lanes_plan(wl)        # held while C reads it (the cache may drop it)
        ptr = pl._sampling()

        def call(s, e):
            return f(ptr, ctypes.byref(lanes.struct(s, e, nw)), _ptr(act, s, 1),
                     rho.ctypes.data + 8 * nw * s, None, st.ctypes.data + 4 * s)
        rc = _run(lanes.n, call)
        del pl
        return st, L.CTD_E_DOMAIN if rc and (st == L.CTD_E_DOMAIN).any() else rc

    def _warn(self, rc):
        if rc == L.CTD_E_DOMAIN and not self._warned:
            self._warned = True
            warnings.warn("ctd.mitsuba: lanes with a material field outside its domain "
                          "(a texel with beta <= 0, say) reflect nothing")

    def eval_pdf(self, lanes, wl, want_pdf=True):
        """(rho (n, nw) in 1/sr, pdf (n,) or None) of the lanes with the
        plan wavelengths wl (the lanes' own when lanes.wl is given).
        Untextured lanes: both from the base plan in one call.  Textured
        lanes: rho from the base material's CTD_PLAN_LANES plan (each lane
        with its own fields), the pdf from each lane's proposal plan
        (0 where rho's status is not CTD_OK, as for untextured lanes)."""
        n, nw = lanes.n, len(wl)
        lanes.set_materials(self.kw(nw), nw)
        f = _c("ctd_brdf_plan_eval_pdf_lanes")
        groups, act, ln_, order = self._grouped(lanes, wl)
        m = ln_.n
        rho, pdf = np.zeros((m, nw)), np.zeros(m) if want_pdf else None
        if not self.textured(lanes):
            def call(ptr, ln_, act, s, e):
                return f(ptr, ctypes.byref(ln_.struct(s, e, nw)), _ptr(act, s, 1),
                         rho.ctypes.data + 8 * nw * s, _ptr(pdf, s, 8), None)
            rc = self._each(groups, ln_, act, call)
        elif groups:
            st, rc = self._values(ln_, act, wl, rho)
            if want_pdf:
                _proposal_pdfs(groups, ln_, act, pdf)
                pdf[st != 0] = 0.0
        else:
            rc = 0
        self._warn(rc)
        bufs = rho, pdf
        return bufs if order is None else _unpermute(bufs, order, n, (np.zeros((n, nw)),
                                                                      np.zeros(n) if want_pdf
                                                                      else None))

    def sample(self, lanes, u, wl):
        """(wo (3 arrays of the lanes' dtype), weight (n, nw), pdf (n,),
        lobe (n,) uint32) for u, 3 component arrays of the lanes' dtype.
        Textured lanes draw wo from their proposal plan (wo, pdf, lobe); their
        weight is rho cos theta_o / pdf with rho from the base material's
        CTD_PLAN_LANES plan at the drawn (float32) wo."""
        n, nw = lanes.n, len(wl)
        lanes.set_materials(self.kw(nw), nw)
        lanes.u = u
        dt = np.float32 if lanes.f32 else np.float64
        sz = np.dtype(dt).itemsize
        f = _c("ctd_brdf_plan_sample_lanes")

        def alloc(m):
            return (np.zeros(m, dtype=dt), np.zeros(m, dtype=dt), np.zeros(m, dtype=dt),
                    np.zeros((m, nw)), np.zeros(m), np.zeros(m, dtype=np.uint32))
        groups, act, ln_, order = self._grouped(lanes, wl)
        tex = self.textured(lanes)
        bufs = alloc(ln_.n)

        def call(ptr, ln_, act, s, e):
            st = ln_.struct(s, e, nw)
            pu = (ctypes.c_void_p * 3)(*[x.ctypes.data + sz * s for x in ln_.u])
            po = (ctypes.c_void_p * 3)(*[x.ctypes.data + sz * s for x in bufs[:3]])
            # textured lanes: no weight from the proposal plan (rho is the
            # base plan's, below), so libctd skips rho there
            pw = None if tex else bufs[3].ctypes.data + 8 * nw * s
            return f(ptr, ctypes.byref(st), _ptr(act, s, 1), pu, po, bufs[4].ctypes.data + 8 * s,
                     pw, bufs[5].ctypes.data + 4 * s, None)
        rc = self._each(groups, ln_.plain() if tex else ln_, act, call)
        if tex and groups:
            wo, w, pdf, lobe = list(bufs[:3]), bufs[3], bufs[4], bufs[5]
            drawn = pdf > 0.0
            vl = Lanes(ln_.wi, wo, None, ln_.params, ln_.spectra, ln_.wl)
            vl.mats = ln_.mats
            st, rc = self._values(vl, drawn.view(np.uint8), wl, w)
            bad = st != 0
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                w *= (wo[2].astype(np.float64) / np.where(drawn, pdf, 1.0))[:, None]
            w[~np.isfinite(w) | ~drawn[:, None] | bad[:, None]] = 0.0
            for x in (wo[0], wo[1], wo[2], pdf, lobe):
                x[bad] = 0
        self._warn(rc)
        if order is not None:
            bufs = _unpermute(bufs, order, n, alloc(n))
        return list(bufs[:3]), bufs[3], bufs[4], bufs[5]


def _proposal_pdfs(groups, lanes, act, pdf):
    """pdf[i] = the density of lane i's proposal (groups and act as
    Model._grouped gives them) at its directions, for the lanes served:
    ctd_brdf_plan_pdf_batch on float64 rows (the density alone, without
    the plan's rho that ctd_brdf_plan_eval_pdf_lanes would compute)."""
    f = _c("ctd_brdf_plan_pdf_batch")
    sel = None if act is None else np.flatnonzero(act)
    k = lanes.n if sel is None else len(sel)
    a, b = np.empty((k, 3)), np.empty((k, 3))
    for d in range(3):
        a[:, d] = lanes.wi[d] if sel is None else lanes.wi[d][sel]
        b[:, d] = lanes.wo[d] if sel is None else lanes.wo[d][sel]
    out = pdf if sel is None else np.zeros(k)
    pa, pb, po, s0 = a.ctypes.data, b.ctypes.data, out.ctypes.data, 0
    for pl, idx in groups:
        ptr, m = pl._sampling(), k if idx is None else len(idx)
        # bad or below-horizon directions read 0 (their rho's status zeroes
        # the lane's pdf anyway)
        _run(m, lambda s, e, s0=s0, ptr=ptr: f(ptr, e - s, pa + 24 * (s0 + s), pb + 24 * (s0 + s),
                                               po + 8 * (s0 + s)) and 0)
        s0 += m
    if sel is not None:
        pdf[sel] = out


def _unpermute(bufs, order, n, full):
    """Arrays of the permuted lanes (row i for lane order[i]) put back in
    lane order, into full (zeros for the lanes no plan served)."""
    for a, b in zip(full, bufs):
        if a is not None:
            a[order] = b
    return full


# --- the Mitsuba side --------------------------------------------------------

def _first(x):
    """A Python float from a float or a one-lane Dr.Jit array."""
    try:
        return float(x)
    except TypeError:
        return float(np.asarray(x).ravel()[0])


# field -> (the bound its values exceed, a value standing for a texture)
_STAND_IN = {"beta": (0.0, 0.1), "p": (0.0, 1.0), "sigma_s": (-1.0, 0.0), "b": (0.0, 1.0),
             "c": (1.0, 2.0), "eta": (0.0, 1.5), "k": (-1.0, 0.0), "albedo": (-1.0, 0.0)}


def _bsdf_class(mi, dr):
    variant = mi.variant()
    cls = _classes.get(variant)
    if cls is not None:
        return cls
    scalar = variant.startswith("scalar")
    spectral = "spectral" in variant
    if "polarized" in variant or "mono" in variant:
        raise ValueError("ctd.mitsuba: variant %s is not supported (RGB or spectral, "
                         "scalar or llvm)" % variant)
    Glossy = mi.BSDFFlags.GlossyReflection
    Diffuse = mi.BSDFFlags.DiffuseReflection
    glossy_u32, diffuse_u32 = int(+Glossy), int(+Diffuse)
    W = 4 if spectral else 3

    def width(*xs):
        return 1 if scalar else max(dr.width(x) for x in xs)

    def comp(x, n):
        """A Dr.Jit Float (or a Python float) as an (n,) numpy array: float32
        views of evaluated LLVM arrays, read by C in place; float64 in the
        scalar variants."""
        if scalar:
            return np.full(n, float(x))
        if isinstance(x, (int, float)):
            return np.full(n, x, dtype=np.float32)
        a = x.numpy()
        if a.size != n:
            a = np.full(n, a.reshape(-1)[0], dtype=np.float32)
        return a

    def vec(v, n):
        if scalar:
            return [np.full(n, float(v[d])) for d in range(3)]
        return [comp(v.x, n), comp(v.y, n), comp(v.z, n)]

    def mask_np(m, n):
        if scalar:
            return np.array([bool(m)])
        if isinstance(m, bool):
            return np.full(n, m)
        a = m.numpy()
        return np.full(n, bool(a.reshape(-1)[0])) if a.size != n else a

    def spectrum(rows):
        """Mitsuba Spectrum from rows (W, n) (any float dtype)."""
        if scalar:
            return mi.Spectrum(*[float(x) for x in rows[:, 0]])
        return mi.Spectrum(*[mi.Float(np.ascontiguousarray(r, dtype=np.float32))
                             for r in rows])

    def to_float(a):
        return float(a[0]) if scalar else mi.Float(np.asarray(a, dtype=np.float32))

    def tex_values(t, si, active, n, spectral_field):
        """A texture's values per lane: float64 (n,) from eval_1, or for eta,
        k and albedo (n, W) from eval (one per channel or wavelength), or
        (n,) when every lane's channels are equal."""
        if not spectral_field:
            return comp(t.eval_1(si, active), n).astype(np.float64)
        v = t.eval(si, active)
        if scalar:
            a = np.array([[float(x) for x in v]], dtype=np.float64)
        else:
            a = np.column_stack([comp(v[j], n) for j in range(W)]).astype(np.float64)
        if (a == a[:, :1]).all():
            return np.ascontiguousarray(a[:, 0])
        return a

    class CtdBSDF(mi.BSDF):
        """The two-scale reflectance model of libctd (see ctd.mitsuba)."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            get = props.get
            kw = {}
            self._tex = {}
            for name in FIELDS:
                if not props.has_property(name):
                    if name == "beta":
                        raise ValueError("ctd BSDF: parameter 'beta' is required")
                    continue
                v = get(name)
                if isinstance(v, mi.Texture):
                    self._tex[name] = v
                    # the texture's mean stands for it where one value is
                    # needed (validation; the lanes carry their own), or a
                    # value of the field's domain when the mean is outside it
                    # (scalar variants report 0 for one-channel bitmaps)
                    m = _first(v.mean())
                    lo, stand_in = _STAND_IN[name]
                    kw[name] = m if math.isfinite(m) and m > lo else stand_in
                elif name in SPECTRAL_FIELDS and hasattr(v, "__len__"):
                    kw[name] = [float(x) for x in v]
                else:
                    kw[name] = float(v)
            if props.has_property("q_scale"):
                kw["q_scale"] = float(get("q_scale"))
            self._lobes = str(get("lobes", "all"))
            wl = get("wavelengths", None)
            self._wl = RGB_WAVELENGTHS_UM if wl is None else tuple(float(x) for x in wl)
            if spectral:
                self._wl = SPECTRAL_PLAN_UM
            path = get("tables", "") or None
            if "sigma_s" in self._tex and "b" not in kw:
                raise ValueError("ctd BSDF: b and c are required with a sigma_s texture")
            # The textures' means stand for them in validation.
            self.model = Model(path, lobes=self._lobes, **kw)
            tables(self.model.path)        # read now: errors at load time, not mid-render
            mask = self.model.mask
            flags = mi.BSDFFlags.FrontSide
            if mask & 3:
                flags = flags | Glossy
            if mask & 4 and (np.any(self.model.spectral_args["albedo"] > 0) or
                             "albedo" in self._tex):
                flags = flags | Diffuse
            self.m_flags = flags
            self.m_components = [flags]
            self._kw = kw

        def _enabled(self, ctx):
            return ctx.is_enabled(Glossy) or ctx.is_enabled(Diffuse)

        def _lanes(self, ctx, si, active, wo, *others):
            """The call's Lanes: directions, active lanes (None: all),
            textured fields, per-lane wavelengths and spectra."""
            n = width(si.wi, si.uv, *(x for x in (wo,) + others if x is not None))
            wi = vec(si.wi, n)
            wo_ = None if wo is None else vec(wo, n)
            act = None
            if not self._enabled(ctx):
                act = np.zeros(n, dtype=np.uint8)
            elif not (active is True):
                m = mask_np(active, n)
                if not m.all():
                    act = np.ascontiguousarray(m).view(np.uint8)
            params, spectra, wl = {}, {}, None
            for name, t in self._tex.items():
                v = tex_values(t, si, active, n, name in SPECTRAL_FIELDS)
                (params if v.ndim == 1 else spectra)[name] = v
            if spectral:
                if scalar:
                    wl = np.array([[float(x) for x in si.wavelengths]], dtype=np.float64)
                else:
                    wl = np.column_stack([comp(si.wavelengths[j], n) for j in range(W)])
                wl = np.ascontiguousarray(wl, dtype=np.float64) * 1e-3
                # values given per RGB wavelength: linear in wavelength between
                # them, constant beyond
                order = np.argsort(RGB_WAVELENGTHS_UM)
                x = np.asarray(RGB_WAVELENGTHS_UM)[order]
                for name, a in self.model.spectral_args.items():
                    if a.size == 3 and name not in params and name not in spectra:
                        spectra[name] = np.interp(wl, x, a[order])
            return Lanes(wi, wo_, act, params, spectra, wl), n

        def _value_pdf(self, ctx, si, wo, active, want_pdf):
            lanes, n = self._lanes(ctx, si, active, wo)
            rho, pdf = self.model.eval_pdf(lanes, self._wl, want_pdf)
            # rho is 0 at or below the horizon: value = rho cos theta_o
            value = np.multiply(rho.T, lanes.wo[2], dtype=np.float32)
            return value, pdf

        def eval(self, ctx, si, wo, active=True):
            value, _ = self._value_pdf(ctx, si, wo, active, False)
            return spectrum(value)

        def pdf(self, ctx, si, wo, active=True):
            lanes, n = self._lanes(ctx, si, active, wo)
            _, pdf = self.model.eval_pdf(lanes, self._wl, True)
            return to_float(pdf)

        def eval_pdf(self, ctx, si, wo, active=True):
            value, pdf = self._value_pdf(ctx, si, wo, active, True)
            return spectrum(value), to_float(pdf)

        def sample(self, ctx, si, sample1, sample2, active=True):
            lanes, n = self._lanes(ctx, si, active, None, sample1, sample2)
            if scalar:
                u = [np.full(1, float(sample1)), np.full(1, float(sample2[0])),
                     np.full(1, float(sample2[1]))]
            else:
                u = [comp(sample1, n), comp(sample2.x, n), comp(sample2.y, n)]
            wo, w, pdf, lobe = self.model.sample(lanes, u, self._wl)
            bs = mi.BSDFSample3f() if scalar else dr.zeros(mi.BSDFSample3f, n)
            if scalar:
                bs.wo = mi.Vector3f(*[float(x[0]) for x in wo])
                bs.pdf = float(pdf[0])
                bs.eta = 1.0
                bs.sampled_type = diffuse_u32 if lobe[0] == 4 else glossy_u32
                bs.sampled_component = 0
            else:
                bs.wo = mi.Vector3f(*[mi.Float(x) for x in wo])
                bs.pdf = mi.Float(pdf.astype(np.float32))
                bs.eta = mi.Float(1.0)
                bs.sampled_type = mi.UInt32(np.where(lobe == 4, np.uint32(diffuse_u32),
                                                     np.uint32(glossy_u32)))
                bs.sampled_component = mi.UInt32(0)
            return bs, spectrum(w.T)

        def traverse(self, callback):
            pass

        def to_string(self):
            return "CtdBSDF[%s, lobes=%s, tables=%s]" % (
                ", ".join("%s=%r" % kv for kv in sorted(self._kw.items())), self._lobes,
                self.model.path)

    if scalar and not spectral:
        CtdBSDF = _scalar_rgb_class(mi, CtdBSDF, Glossy, Diffuse)
    _classes[variant] = CtdBSDF
    return CtdBSDF


class _Buffers(threading.local):
    """Per-thread C buffers of the scalar path (Mitsuba's scalar variants
    call the plugin from several render threads; ctypes releases the GIL)."""

    def __init__(self):
        self.wi = (ctypes.c_double * 3)()
        self.wo = (ctypes.c_double * 3)()
        self.u = (ctypes.c_double * 3)()
        self.rho = (ctypes.c_double * 8)()
        self.pdf = (ctypes.c_double * 1)()
        self.lobe = (ctypes.c_uint * 1)()
        self.a = [ctypes.addressof(x) for x in (self.wi, self.wo, self.u, self.rho,
                                                  self.pdf, self.lobe)]


def _scalar_rgb_class(mi, Base, Glossy, Diffuse):
    """scalar_rgb: one point per call, straight to libctd's batch routines
    with n = 1 on per-thread ctypes buffers (no numpy on this path); textured
    BSDFs take the generic (lanes) path with n = 1."""
    ev, pd, sa = (_c(x) for x in ("ctd_brdf_plan_eval_batch", "ctd_brdf_plan_pdf_batch",
                                  "ctd_brdf_plan_sample_batch"))
    buffers = _Buffers()
    glossy, diffuse = int(+Glossy), int(+Diffuse)

    class CtdBSDFScalar(Base):
        __doc__ = Base.__doc__

        def _ptr(self):
            pl = getattr(self, "_uniform", None)
            if pl is None:
                pl = self._uniform = self.model.base_plan(self._wl)
            return None if pl is None else pl._sampling()

        def _prep(self, ctx, si, wo):
            wi = si.wi
            if not (wi[2] > 0.0) or not self._enabled(ctx):
                return None, None
            ptr = self._ptr()
            if ptr is None:
                return None, None
            b = buffers
            b.wi[0], b.wi[1], b.wi[2] = wi[0], wi[1], wi[2]
            if wo is not None:
                b.wo[0], b.wo[1], b.wo[2] = wo[0], wo[1], wo[2]
            return ptr, b

        def _value(self, ptr, b, wo):
            if not (wo[2] > 0.0):
                return mi.Color3f(0.0)
            _check(ev(ptr, 1, b.a[0], b.a[1], b.a[3], None), "ctd_brdf_plan_eval_batch")
            c = float(wo[2])
            r = b.rho
            return mi.Color3f(r[0] * c, r[1] * c, r[2] * c)

        def eval(self, ctx, si, wo, active=True):
            if self._tex:                # per-lane fields: the generic path, n = 1
                return Base.eval(self, ctx, si, wo, active)
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active:
                return mi.Color3f(0.0)
            return self._value(ptr, b, wo)

        def pdf(self, ctx, si, wo, active=True):
            if self._tex:                # per-lane fields: the generic path, n = 1
                return Base.pdf(self, ctx, si, wo, active)
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active or not (wo[2] > 0.0):
                return 0.0
            _check(pd(ptr, 1, b.a[0], b.a[1], b.a[4]), "ctd_brdf_plan_pdf_batch")
            return b.pdf[0]

        def eval_pdf(self, ctx, si, wo, active=True):
            if self._tex:                # per-lane fields: the generic path, n = 1
                return Base.eval_pdf(self, ctx, si, wo, active)
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active or not (wo[2] > 0.0):
                return mi.Color3f(0.0), 0.0
            v = self._value(ptr, b, wo)
            _check(pd(ptr, 1, b.a[0], b.a[1], b.a[4]), "ctd_brdf_plan_pdf_batch")
            return v, b.pdf[0]

        def sample(self, ctx, si, sample1, sample2, active=True):
            if self._tex:                # per-lane fields: the generic path, n = 1
                return Base.sample(self, ctx, si, sample1, sample2, active)
            bs = mi.BSDFSample3f()
            ptr, b = self._prep(ctx, si, None)
            if ptr is None or not active:
                return bs, mi.Color3f(0.0)
            top = 1.0 - 2.0 ** -53
            b.u[0] = min(max(float(sample1), 0.0), top)
            b.u[1] = min(max(float(sample2[0]), 0.0), top)
            b.u[2] = min(max(float(sample2[1]), 0.0), top)
            _check(sa(ptr, 1, b.a[0], b.a[2], b.a[1], b.a[4], b.a[3], b.a[5]),
                   "ctd_brdf_plan_sample_batch")
            if not (b.pdf[0] > 0.0):
                return bs, mi.Color3f(0.0)
            bs.wo = mi.Vector3f(b.wo[0], b.wo[1], b.wo[2])
            bs.pdf = b.pdf[0]
            bs.eta = 1.0
            bs.sampled_type = diffuse if b.lobe[0] == 4 else glossy
            bs.sampled_component = 0
            r = b.rho
            return bs, mi.Color3f(r[0], r[1], r[2])

    return CtdBSDFScalar


def register(name="ctd"):
    """Registers the BSDF plugin `name` for Mitsuba's current variant (call
    mi.set_variant first; call again after switching variants).  Returns
    the plugin's class."""
    import drjit as dr
    import mitsuba as mi
    if mi.variant() is None:
        raise RuntimeError("ctd.mitsuba.register: call mitsuba.set_variant(...) first")
    cls = _bsdf_class(mi, dr)
    if not mi.variant().startswith("scalar"):
        # The plugin runs numpy and C on evaluated arrays: Mitsuba must run
        # its loops and virtual calls in evaluated (wavefront) mode.
        dr.set_flag(dr.JitFlag.SymbolicLoops, False)
        dr.set_flag(dr.JitFlag.SymbolicCalls, False)
    mi.register_bsdf(name, lambda props: cls(props))
    return cls
