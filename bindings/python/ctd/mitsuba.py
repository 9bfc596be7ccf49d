"""ctd.mitsuba: the two-scale BRDF as a Mitsuba 3 BSDF plugin.

    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")            # or scalar_rgb, *_spectral
    import ctd.mitsuba
    ctd.mitsuba.register()                   # BSDF "ctd" of the current variant
    bsdf = mi.load_dict({"type": "ctd", "beta": 0.15, "p": 1.5, "sigma_s": 0.03,
                         "b": 1.5, "c": 2.5, "eta": [1.98, 1.76, 1.66],
                         "k": [3.74, 3.29, 2.87]})

Evaluation, sampling and the density are libctd's (ctd_brdf_plan_eval_batch,
ctd_brdf_plan_sample_batch, ctd_brdf_plan_pdf_batch) on plans made once per
distinct material and cached; Mitsuba's arrays are handed to C as float64
numpy arrays, one conversion per direction array and call.  The BSDF is
one-sided like Mitsuba's conductors (zero when either direction is below
the surface; wrap it in "twosided" for both sides).

Parameters (lengths in micrometres, as ctd.Material):
    beta, p, sigma_s   floats, or Mitsuba textures (per-lane values; see below)
    b, c               small-scale correlation length and exponent (needed
                       when sigma_s > 0)
    eta, k             complex index: a float, or 3 values (one per RGB
                       wavelength) in RGB variants; floats in spectral ones
    albedo             diffuse albedo of a plastic's base: float or 3 values
    q_scale            Q = q_scale F (0 means 1, ctd's default)
    lobes              "all" (default), "specular", "diffraction",
                       "diffuse" or a sum such as "specular+diffuse"
    tables             path of a .ctd file (default: $CTD_TABLES, else the
                       source tree's tables/ctd-default.ctd); loaded once
                       per process and path
    wavelengths        RGB variants: the three wavelengths in um (default
                       0.645, 0.526, 0.444)

Per-lane parameters: libctd's plans hold one material at fixed wavelengths,
so lanes are grouped by their exact (beta, p, sigma_s) values (and, in
spectral variants, by wavelength) and each group is evaluated by its own
cached plan.  That is exact, and cheap when a call holds few distinct
values (a checkerboard, a nearest-filtered bitmap with few texels).
Smoothly varying textures make one plan per lane and are slow; a warning
says so.  Spectral variants quantise each lane's wavelengths to
SPECTRAL_STEP_NM and sample with the first (hero) wavelength's plan, the
other three being weighted by their own BRDF over that density.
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
SPECTRAL_STEP_NM = 1.0        # wavelength quantum of the spectral variants
MAX_PLANS = 4096              # plans kept (least recently used dropped)
MANY_GROUPS = 256             # distinct materials in one call worth a warning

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


def plan(path, material_args, wavelengths_um, lobes):
    """The cached ctd.BrdfPlan (with its sampling tables) of a material
    given as a tuple of ctd.Material keyword items, lobes a CTD_LOBE_* mask; None when libctd
    rejects the material (those lanes reflect nothing)."""
    key = (path, material_args, tuple(wavelengths_um), lobes)
    with _lock:
        pl = _plans.get(key, False)
        if pl is not False:
            _plans.move_to_end(key)
            return pl
    kw = dict(material_args)
    try:
        names = [x for x, bit in L.LOBES.items() if x != "all" and lobes & bit]
        pl = BrdfPlan(tables(path), Material(**kw), list(wavelengths_um), names)
        pl._sampling()
    except (L.CtdError, ValueError) as e:
        warnings.warn("ctd.mitsuba: material %r rejected (%s); it reflects nothing" % (kw, e))
        pl = None
    with _lock:
        _plans[key] = pl
        while len(_plans) > MAX_PLANS:
            _plans.popitem(last=False)
    return pl


def clear_caches():
    """Drops the cached plans and tables (they are remade on demand)."""
    with _lock:
        _plans.clear()
        _tables.clear()


# --- the numpy core: lanes grouped by plan ---------------------------------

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


def c_eval(pl, wi, wo, out):
    """rho (1/sr) into out (n, nw) for float64 (n, 3) wi, wo."""
    f, ptr, nw = _c("ctd_brdf_plan_eval_batch"), pl._sampling(), out.shape[1]
    pa, pb, po = wi.ctypes.data, wo.ctypes.data, out.ctypes.data

    def call(s, e):
        return f(ptr, e - s, pa + 24 * s, pb + 24 * s, po + 8 * nw * s, None)
    _check(_run(len(wi), call), "ctd_brdf_plan_eval_batch")


def c_pdf(pl, wi, wo, out):
    f, ptr = _c("ctd_brdf_plan_pdf_batch"), pl._sampling()
    pa, pb, po = wi.ctypes.data, wo.ctypes.data, out.ctypes.data

    def call(s, e):
        return f(ptr, e - s, pa + 24 * s, pb + 24 * s, po + 8 * s)
    _check(_run(len(wi), call), "ctd_brdf_plan_pdf_batch")


def c_sample(pl, wi, u, wo, weight, pdf, lobe):
    f, ptr, nw = _c("ctd_brdf_plan_sample_batch"), pl._sampling(), weight.shape[1]
    pa, pu, po, pw, pp, pl_ = (x.ctypes.data for x in (wi, u, wo, weight, pdf, lobe))

    def call(s, e):
        return f(ptr, e - s, pa + 24 * s, pu + 24 * s, po + 24 * s, pp + 8 * s,
                 pw + 8 * nw * s, pl_ + 4 * s)
    _check(_run(len(wi), call), "ctd_brdf_plan_sample_batch")


def _groups(keys):
    """Groups of equal rows of keys (n, K): a list of (row tuple, index
    array)."""
    if len(keys) == 0:
        return []
    first = keys[0]
    if (keys == first).all():
        return [(tuple(first.tolist()), None)]
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    order = np.argsort(inv, kind="stable")
    bounds = np.searchsorted(inv[order], np.arange(len(uniq) + 1))
    return [(tuple(uniq[g].tolist()), order[bounds[g]:bounds[g + 1]])
            for g in range(len(uniq))]


def _take(a, idx):
    return a if idx is None else np.ascontiguousarray(a[idx])


def _put(dst, idx, src):
    if idx is None:
        dst[...] = src
    else:
        dst[idx] = src


class Model:
    """The material of one BSDF instance, independent of Mitsuba: constant
    parameters, plus per-lane (beta, p, sigma_s) and wavelengths given to
    each call.  The numpy side of the plugin (and of its tests)."""

    def __init__(self, path, beta, p, sigma_s=0.0, b=None, c=None, eta=1.5, k=0.0,
                 albedo=0.0, q_scale=0.0, lobes="all"):
        self.path = os.path.abspath(path or default_tables_path())
        self.mask = _lobe_mask(lobes)
        self.lobes = lobes
        self.base = dict(beta=float(beta), p=float(p), sigma_s=float(sigma_s),
                         b=None if b is None else float(b), c=None if c is None else float(c),
                         q_scale=float(q_scale))
        self.spectral_args = {}
        for name, v in (("eta", eta), ("k", k), ("albedo", albedo)):
            a = np.atleast_1d(np.asarray(v, dtype=np.float64))
            self.spectral_args[name] = a
        Material(**self._kw(self.base, 3 if self._per_wl() else None))   # validates now

    def _per_wl(self):
        return any(a.size > 1 for a in self.spectral_args.values())

    def _kw(self, base, nw, wl_index=None):
        kw = dict(base)
        for name, a in self.spectral_args.items():
            if a.size == 1:
                kw[name] = float(a[0])
            elif wl_index is not None:
                kw[name] = float(a[wl_index])
            else:
                if nw is not None and a.size != nw:
                    raise ValueError("ctd.mitsuba: %s has %d values for %d wavelengths"
                                     % (name, a.size, nw))
                kw[name] = a
        return kw

    def _args(self, beta, p, sigma_s, nw, wl_index=None):
        base = dict(self.base, beta=beta, p=p, sigma_s=sigma_s)
        if sigma_s <= 0:
            base["b"] = base["c"] = None
        kw = self._kw(base, nw, wl_index)
        return tuple(sorted((key, tuple(v.tolist()) if isinstance(v, np.ndarray) else v)
                            for key, v in kw.items() if v is not None))

    def _plan(self, beta, p, sigma_s, wl):
        pl = plan(self.path, self._args(beta, p, sigma_s, len(wl)), wl, self.mask)
        return pl

    def _warn_groups(self, n):
        if n > MANY_GROUPS and not getattr(self, "_warned", False):
            self._warned = True
            warnings.warn("ctd.mitsuba: %d distinct materials in one call (per-lane textures "
                          "make one plan each and are slow)" % n)

    # params: None (uniform) or float64 (n, 3) columns beta, p, sigma_s.
    def _keys(self, params):
        if params is None:
            return [((self.base["beta"], self.base["p"], self.base["sigma_s"]), None)]
        gs = _groups(params)
        self._warn_groups(len(gs))
        return gs

    def eval(self, wi, wo, params=None, wl=RGB_WAVELENGTHS_UM):
        """rho (n, len(wl)) for float64 (n, 3) wi, wo (fixed wavelengths)."""
        out = np.zeros((len(wi), len(wl)))
        for (beta, p, s), idx in self._keys(params):
            pl = self._plan(beta, p, s, wl)
            if pl is None:
                continue
            if idx is None:                  # one material: straight into out
                c_eval(pl, wi, wo, out)
                break
            o = np.empty((len(idx), len(wl)))
            c_eval(pl, _take(wi, idx), _take(wo, idx), o)
            _put(out, idx, o)
        return out

    def pdf(self, wi, wo, params=None, wl=RGB_WAVELENGTHS_UM):
        out = np.zeros(len(wi))
        for (beta, p, s), idx in self._keys(params):
            pl = self._plan(beta, p, s, wl)
            if pl is None:
                continue
            if idx is None:
                c_pdf(pl, wi, wo, out)
                break
            o = np.empty(len(idx))
            c_pdf(pl, _take(wi, idx), _take(wo, idx), o)
            _put(out, idx, o)
        return out

    def sample(self, wi, u, params=None, wl=RGB_WAVELENGTHS_UM):
        """(wo (n, 3), weight (n, nw), pdf (n,), lobe (n,) uint32)."""
        n, nw = len(wi), len(wl)
        wo, w = np.zeros((n, 3)), np.zeros((n, nw))
        pdf, lobe = np.zeros(n), np.zeros(n, dtype=np.uint32)
        for (beta, p, s), idx in self._keys(params):
            pl = self._plan(beta, p, s, wl)
            if pl is None:
                continue
            if idx is None:
                c_sample(pl, wi, u, wo, w, pdf, lobe)
                break
            m = len(idx)
            o, ow, op, ol = np.empty((m, 3)), np.empty((m, nw)), np.empty(m), \
                np.empty(m, dtype=np.uint32)
            c_sample(pl, _take(wi, idx), _take(u, idx), o, ow, op, ol)
            _put(wo, idx, o)
            _put(w, idx, ow)
            _put(pdf, idx, op)
            _put(lobe, idx, ol)
        return wo, w, pdf, lobe

    # Spectral: wl_nm (n, W) per lane; one single-wavelength plan per
    # (material, wavelength bin).  The first column is the hero wavelength
    # whose plan samples and gives the pdf.
    def _spectral_keys(self, params, wl_nm, col):
        n = len(wl_nm)
        q = np.round(wl_nm[:, col] / SPECTRAL_STEP_NM) * SPECTRAL_STEP_NM
        if params is None:
            b = self.base
            params = np.broadcast_to(np.array([b["beta"], b["p"], b["sigma_s"]]), (n, 3))
        return _groups(np.column_stack([params, q]))

    def _splan(self, beta, p, s, wl_nm):
        lam = wl_nm * 1e-3
        args = self._args(beta, p, s, 1, wl_index=0)
        if self._per_wl():
            # Values given per RGB wavelength: interpolated linearly in
            # wavelength between them, constant beyond.
            order = np.argsort(RGB_WAVELENGTHS_UM)
            x = np.asarray(RGB_WAVELENGTHS_UM)[order]
            d = dict(args)
            for name, a in self.spectral_args.items():
                if a.size == 3:
                    d[name] = float(np.interp(lam, x, a[order]))
            args = tuple(sorted(d.items()))
        return plan(self.path, args, (lam,), self.mask)

    def eval_spectral(self, wi, wo, params, wl_nm):
        n, W = wl_nm.shape
        out = np.zeros((n, W))
        for j in range(W):
            for (beta, p, s, lam), idx in self._spectral_keys(params, wl_nm, j):
                pl = self._splan(beta, p, s, lam)
                if pl is None:
                    continue
                o = np.empty((n if idx is None else len(idx), 1))
                c_eval(pl, _take(wi, idx), _take(wo, idx), o)
                if idx is None:
                    out[:, j] = o[:, 0]
                else:
                    out[idx, j] = o[:, 0]
        return out

    def pdf_spectral(self, wi, wo, params, wl_nm):
        out = np.zeros(len(wi))
        for (beta, p, s, lam), idx in self._spectral_keys(params, wl_nm, 0):
            pl = self._splan(beta, p, s, lam)
            if pl is None:
                continue
            o = np.empty(len(wi) if idx is None else len(idx))
            c_pdf(pl, _take(wi, idx), _take(wo, idx), o)
            _put(out, idx, o)
        return out

    def sample_spectral(self, wi, u, params, wl_nm):
        n, W = wl_nm.shape
        wo, pdf = np.zeros((n, 3)), np.zeros(n)
        lobe = np.zeros(n, dtype=np.uint32)
        for (beta, p, s, lam), idx in self._spectral_keys(params, wl_nm, 0):
            pl = self._splan(beta, p, s, lam)
            if pl is None:
                continue
            m = n if idx is None else len(idx)
            o, ow, op, ol = np.empty((m, 3)), np.empty((m, 1)), np.empty(m), \
                np.empty(m, dtype=np.uint32)
            c_sample(pl, _take(wi, idx), _take(u, idx), o, ow, op, ol)
            _put(wo, idx, o)
            _put(pdf, idx, op)
            _put(lobe, idx, ol)
        ok = pdf > 0
        wo_safe = np.where(ok[:, None], wo, np.array([0.0, 0.0, 1.0]))
        rho = self.eval_spectral(wi, wo_safe, params, wl_nm)
        w = np.where(ok[:, None], rho * np.maximum(wo_safe[:, 2:3], 0.0)
                     / np.where(ok, pdf, 1.0)[:, None], 0.0)
        return wo, w, pdf, lobe


# --- the Mitsuba side --------------------------------------------------------

def _first(x):
    """A Python float from a float or a one-lane Dr.Jit array."""
    try:
        return float(x)
    except TypeError:
        return float(np.asarray(x).ravel()[0])


_SCALAR_PARAMS = ("b", "c", "q_scale")
_TEXTURE_PARAMS = ("beta", "p", "sigma_s")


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

    def width(*xs):
        return 1 if scalar else max(dr.width(x) for x in xs)

    def vec64(v, n):
        """(n, 3) float64 C array of a Mitsuba 3-vector (broadcast to n).
        Component by component: each .numpy() of an evaluated LLVM array is
        a view, and filling the columns is ~15x faster than transposing
        v.numpy() (which also packs the components in a kernel first)."""
        if scalar:
            return np.array([[v[0], v[1], v[2]]], dtype=np.float64)
        a = np.empty((n, 3))
        a[:, 0] = v.x.numpy()
        a[:, 1] = v.y.numpy()
        a[:, 2] = v.z.numpy()
        return a

    def flt64(x, n):
        if scalar:
            return np.array([float(x)], dtype=np.float64)
        a = np.asarray(x.numpy() if not isinstance(x, (int, float)) else x, dtype=np.float64)
        return np.broadcast_to(a, (n,)) if a.size != n else a

    def mask_np(m, n):
        if scalar:
            return np.array([bool(m)])
        if isinstance(m, bool):
            return np.full(n, m)
        a = np.asarray(m.numpy(), dtype=bool)
        return np.broadcast_to(a, (n,)) if a.size != n else a

    def spectrum(a):
        """Mitsuba Spectrum (Color3f or 4 wavelengths) from (n, W)."""
        if scalar:
            return mi.Spectrum(*[float(x) for x in a[0]])
        return mi.Spectrum(*[mi.Float(np.ascontiguousarray(a[:, j], dtype=np.float32))
                             for j in range(a.shape[1])])

    def to_float(a):
        return float(a[0]) if scalar else mi.Float(np.asarray(a, dtype=np.float32))

    class CtdBSDF(mi.BSDF):
        """The two-scale reflectance model of libctd (see ctd.mitsuba)."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            get = props.get
            kw = {}
            self._tex = {}
            for name, default in (("beta", None), ("p", 1.0), ("sigma_s", 0.0)):
                v = get(name, default) if props.has_property(name) or default is not None \
                    else None
                if v is None:
                    raise ValueError("ctd BSDF: parameter 'beta' is required")
                if isinstance(v, mi.Texture):
                    self._tex[name] = v
                    kw[name] = _first(v.mean())
                else:
                    kw[name] = float(v)
            for name in _SCALAR_PARAMS:
                if props.has_property(name):
                    kw[name] = float(get(name))
            for name, default in (("eta", 1.5), ("k", 0.0), ("albedo", 0.0)):
                v = get(name, default)
                if isinstance(v, mi.Texture):
                    raise ValueError("ctd BSDF: %s must be a float or 3 floats" % name)
                kw[name] = [float(x) for x in v] if hasattr(v, "__len__") else float(v)
            self._lobes = str(get("lobes", "all"))
            wl = get("wavelengths", None)
            self._wl = RGB_WAVELENGTHS_UM if wl is None else tuple(float(x) for x in wl)
            path = get("tables", "") or None
            if self._tex and "sigma_s" in self._tex and "b" not in kw:
                raise ValueError("ctd BSDF: b and c are required with a sigma_s texture")
            # The constant values stand for the textured ones in validation.
            self.model = Model(path, lobes=self._lobes, **kw)
            tables(self.model.path)        # read now: errors at load time, not mid-render
            mask = self.model.mask
            flags = mi.BSDFFlags.FrontSide
            if mask & 3:
                flags = flags | Glossy
            if mask & 4 and np.any(self.model.spectral_args["albedo"] > 0):
                flags = flags | Diffuse
            self.m_flags = flags
            self.m_components = [flags]
            self._kw = kw

        # Per-lane parameters (float64 (n, 3)) or None when uniform.
        def _params(self, si, active, valid, n):
            if not self._tex:
                return None
            cols = []
            for name in _TEXTURE_PARAMS:
                t = self._tex.get(name)
                if t is None:
                    cols.append(np.full(n, self.model.base[name]))
                else:
                    cols.append(flt64(t.eval_1(si, active), n))
            prm = np.column_stack(cols)
            if valid is not None and not valid.all():
                prm[~valid] = prm[valid][0] if valid.any() else \
                    [self.model.base[x] for x in _TEXTURE_PARAMS]
            return prm

        def _wl_nm(self, si, n):
            w = np.asarray(si.wavelengths.numpy() if not scalar else
                           [[float(x) for x in si.wavelengths]], dtype=np.float64)
            if not scalar:
                w = w.T
            return np.ascontiguousarray(np.broadcast_to(w, (n, w.shape[1])))

        def _enabled(self, ctx):
            return ctx.is_enabled(Glossy) or ctx.is_enabled(Diffuse)

        def _inputs(self, si, active, *others):
            """wi (n, 3) with unusable lanes replaced by +z, the valid mask and
            n, the width of the call (si.wi and others broadcast)."""
            n = width(si.wi, si.uv, *others)
            wi = vec64(si.wi, n)
            valid = mask_np(active, n) & (wi[:, 2] > 0)
            if not math.isfinite(float(np.sum(wi))):
                valid &= np.isfinite(wi).all(axis=1)
            if not valid.all():
                wi[~valid] = (0.0, 0.0, 1.0)
            return wi, valid, n

        def _rho(self, si, wi, wo, prm, n):
            if spectral:
                return self.model.eval_spectral(wi, wo, prm, self._wl_nm(si, n))
            return self.model.eval(wi, wo, prm, self._wl)

        def _pdf(self, si, wi, wo, prm, n):
            if spectral:
                return self.model.pdf_spectral(wi, wo, prm, self._wl_nm(si, n))
            return self.model.pdf(wi, wo, prm, self._wl)

        def _value_pdf(self, ctx, si, wo, active, want_value, want_pdf):
            wi, valid, n = self._inputs(si, active, wo)
            wo64 = vec64(wo, n)
            # wo at or below the horizon gives 0 in libctd; NaN, infinite or
            # zero ones are replaced (and their lanes zeroed).
            if not (math.isfinite(float(np.sum(wo64))) and np.abs(wo64).max(axis=1).all()):
                okw = np.isfinite(wo64).all(axis=1) & (np.abs(wo64).max(axis=1) > 0)
                valid &= okw
                wo64[~okw] = (0.0, 0.0, 1.0)
            prm = self._params(si, active, valid, n)
            if not self._enabled(ctx):
                valid[:] = False
            bad = None if valid.all() else ~valid
            value = pdf = None
            if want_value:
                value = self._rho(si, wi, wo64, prm, n)
                value *= np.maximum(wo64[:, 2:3], 0.0)
                if bad is not None:
                    value[bad] = 0.0
            if want_pdf:
                pdf = self._pdf(si, wi, wo64, prm, n)
                if bad is not None:
                    pdf[bad] = 0.0
            return value, pdf

        def eval(self, ctx, si, wo, active=True):
            value, _ = self._value_pdf(ctx, si, wo, active, True, False)
            return spectrum(value)

        def pdf(self, ctx, si, wo, active=True):
            _, pdf = self._value_pdf(ctx, si, wo, active, False, True)
            return to_float(pdf)

        def eval_pdf(self, ctx, si, wo, active=True):
            value, pdf = self._value_pdf(ctx, si, wo, active, True, True)
            return spectrum(value), to_float(pdf)

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi, valid, n = self._inputs(si, active, sample1, sample2)
            if not self._enabled(ctx):
                valid[:] = False
            u = np.empty((n, 3))
            u[:, 0] = flt64(sample1, n)
            if scalar:
                u[:, 1], u[:, 2] = float(sample2[0]), float(sample2[1])
            else:
                u[:, 1] = sample2.x.numpy()
                u[:, 2] = sample2.y.numpy()
            # float32 samples are < 1; clip anyway (and NaN to 0) for libctd's [0, 1).
            np.clip(np.nan_to_num(u, nan=0.0), 0.0, 1.0 - 2.0 ** -53, out=u)
            prm = self._params(si, active, valid, n)
            if spectral:
                wo, w, pdf, lobe = self.model.sample_spectral(wi, u, prm, self._wl_nm(si, n))
            else:
                wo, w, pdf, lobe = self.model.sample(wi, u, prm, self._wl)
            # libctd zeroes wo, weight and pdf of the draws that leave the
            # hemisphere; the lanes replaced in _inputs are zeroed here.
            if not valid.all():
                bad = ~valid
                pdf[bad] = 0.0
                w[bad] = 0.0
                wo[bad] = 0.0
            diffuse = lobe == 4
            bs = mi.BSDFSample3f() if scalar else dr.zeros(mi.BSDFSample3f, n)
            if scalar:
                bs.wo = mi.Vector3f(*[float(x) for x in wo[0]])
                bs.pdf = float(pdf[0])
                bs.eta = 1.0
                bs.sampled_type = int(+(Diffuse if diffuse[0] else Glossy))
                bs.sampled_component = 0
            else:
                bs.wo = mi.Vector3f(*[mi.Float(np.ascontiguousarray(wo[:, j], dtype=np.float32))
                                      for j in range(3)])
                bs.pdf = mi.Float(pdf.astype(np.float32))
                bs.eta = mi.Float(1.0)
                bs.sampled_type = mi.UInt32(np.where(diffuse, int(+Diffuse), int(+Glossy))
                                            .astype(np.uint32))
                bs.sampled_component = mi.UInt32(0)
            return bs, spectrum(w)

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
    with n = 1 on per-thread ctypes buffers (no numpy on this path)."""
    ev, pd, sa = (_c(x) for x in ("ctd_brdf_plan_eval_batch", "ctd_brdf_plan_pdf_batch",
                                  "ctd_brdf_plan_sample_batch"))
    buffers = _Buffers()
    glossy, diffuse = int(+Glossy), int(+Diffuse)

    class CtdBSDFScalar(Base):
        __doc__ = Base.__doc__

        def _ptr(self, si):
            m = self.model
            if self._tex:
                v = [float(self._tex[x].eval_1(si)) if x in self._tex else m.base[x]
                     for x in _TEXTURE_PARAMS]
                pl = m._plan(v[0], v[1], v[2], self._wl)
            else:
                pl = getattr(self, "_uniform", None)
                if pl is None:
                    b = m.base
                    pl = self._uniform = m._plan(b["beta"], b["p"], b["sigma_s"], self._wl)
            return None if pl is None else pl._sampling()

        def _prep(self, ctx, si, wo):
            wi = si.wi
            if not (wi[2] > 0.0) or not self._enabled(ctx):
                return None, None
            ptr = self._ptr(si)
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
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active:
                return mi.Color3f(0.0)
            return self._value(ptr, b, wo)

        def pdf(self, ctx, si, wo, active=True):
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active or not (wo[2] > 0.0):
                return 0.0
            _check(pd(ptr, 1, b.a[0], b.a[1], b.a[4]), "ctd_brdf_plan_pdf_batch")
            return b.pdf[0]

        def eval_pdf(self, ctx, si, wo, active=True):
            ptr, b = self._prep(ctx, si, wo)
            if ptr is None or not active or not (wo[2] > 0.0):
                return mi.Color3f(0.0), 0.0
            v = self._value(ptr, b, wo)
            _check(pd(ptr, 1, b.a[0], b.a[1], b.a[4]), "ctd_brdf_plan_pdf_batch")
            return v, b.pdf[0]

        def sample(self, ctx, si, sample1, sample2, active=True):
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
