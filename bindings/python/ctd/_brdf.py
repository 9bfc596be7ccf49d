"""The two-scale BRDF over arrays of directions (ctd_brdf_eval_batch).

ctd.brdf(tables, material, wi, wo, wavelength_um) evaluates rho(wi, wo) for
wi, wo of shape (..., 3) (broadcast against each other; unit vectors in the
local frame, normal +z; they are normalised in C) and returns
(..., n_wavelengths).  The loop over points runs in C (ctd_brdf_plan_eval_batch) on one
ctd_brdf_plan (material constants, one-dimensional table slices) per call;
ctd.BrdfPlan keeps one plan for many calls, and also draws directions in
proportion to the BRDF (BrdfPlan.sample, .pdf, .albedo; docs/sampling.md).

Textures and spectral renderers: Material fields given as arrays broadcast
with the directions (one value per point), and wavelength_um of shape
(..., nw) gives each point its own nw wavelengths; such calls, and float32
directions (read in place, without a float64 copy), go through
ctd_brdf_plan_eval_lanes.  return_status=True returns a per-point status
(0, or the ctd status of a bad direction or material, whose point reads 0)
instead of raising.
"""
import ctypes
import math
import threading
from collections.abc import Mapping

import numpy as np

from . import _lib as L
from ._tables import Table
from ._util import as_real, column, run_chunked


def _problem(m, nw):
    """ctd_material_problem's sentence for the C material m, or "" (also
    with a library built before it existed)."""
    try:
        return L.dec(L.fn("ctd_material_problem")(ctypes.byref(m), nw)) or ""
    except AttributeError:
        return ""


_TEXTURE = ("beta", "p", "sigma_s", "b", "c", "eta", "k", "albedo")


def _base_value(a):
    """The plan's value of a textured field: its median (the plan's slices
    serve the points that have it)."""
    f = a[np.isfinite(a)]
    return float(np.median(f)) if f.size else 1.0


class Material:
    """A two-scale material (lengths in micrometres).

    beta, p       EPD roughness (> 0) and shape (> 0; 1 = Beckmann)
    sigma_s, b, c small-scale rms height (0: no diffraction), correlation
                  length and K-correlation exponent (> 1)
    eta, k        complex index eta + i k (conductor); scalars, or one value
                  per wavelength of the brdf() call
    albedo        diffuse albedo of a plastic's base (scalar or per wavelength)
    q_scale       Q = q_scale F; 0 means 1 (see ctd.h)

    Textures: beta, p, sigma_s, b, c may be arrays (any shape that broadcasts
    with the directions' leading shape: one value per point); eta, k and
    albedo too, given with a trailing axis of length 1 (shape (..., 1)), since
    a 1-D array of theirs holds one value per wavelength.  Textured values are
    checked per point by the evaluation (a point outside the domain reads 0,
    with its status), not here.
    """

    def __init__(self, beta, p, sigma_s=0.0, b=None, c=None, eta=1.5, k=0.0, albedo=0.0,
                 q_scale=0.0):
        self.texture = {}
        if as_real(sigma_s, "sigma_s", check=False).max(initial=0.0) > 0 and (
                b is None or c is None):
            raise ValueError("Material: b and c are required when sigma_s > 0")
        for name, v in (("beta", beta), ("p", p), ("sigma_s", sigma_s),
                        ("b", 0.0 if b is None else b), ("c", 0.0 if c is None else c)):
            a = as_real(v, name, check=False)
            if a.ndim == 0:
                setattr(self, name, float(a))
            else:
                self.texture[name] = a
                setattr(self, name, _base_value(a))
        for name, v in (("eta", eta), ("k", k), ("albedo", albedo)):
            a = as_real(v, name, check=False)
            if a.ndim >= 2 and a.shape[-1] == 1:
                self.texture[name] = a[..., 0]
                setattr(self, name, _base_value(a))
            else:
                setattr(self, name, self._spec(v, name))
        self.q_scale = float(q_scale)
        for name in ("beta", "p", "sigma_s", "b", "c", "q_scale"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError("Material: %s is not finite" % name)
        m, _ = self._struct(None)
        rc = L.lib.ctd_material_check(ctypes.byref(m), ctypes.c_size_t(0))
        if rc != 0:
            raise L.CtdError(rc, "Material(%s)" % self._desc(), _problem(m, 0))

    @staticmethod
    def _spec(v, name):
        a = as_real(v, name)
        if a.ndim > 1:
            raise ValueError("Material: %s must be a scalar or 1-D" % name)
        return float(a) if a.ndim == 0 else a

    def _desc(self):
        return ", ".join("%s=%s" % (k, "texture %s" % (self.texture[k].shape,)
                                    if k in self.texture else repr(getattr(self, k)))
                         for k in _TEXTURE)

    def __repr__(self):
        return "ctd.Material(%s)" % self._desc()

    def _struct(self, nw):
        """(MaterialC, arrays to keep alive) for a call with nw wavelengths
        (nw None: scalars only, for validation)."""
        m = L.MaterialC()
        m.size = ctypes.sizeof(L.MaterialC)
        m.beta, m.p, m.sigma_s, m.b, m.c = self.beta, self.p, self.sigma_s, self.b, self.c
        m.q_scale = self.q_scale
        keep = []
        for name, ptr in (("eta", "eta_wl"), ("k", "k_wl"), ("albedo", "albedo_wl")):
            v = getattr(self, name)
            if isinstance(v, float):
                setattr(m, name, v)
            elif nw is None:
                setattr(m, name, float(v[0]) if v.size else 0.0)
            else:
                if v.shape != (nw,):
                    raise ValueError("Material.%s has %d values for %d wavelengths"
                                     % (name, v.size, nw))
                a = np.ascontiguousarray(v, dtype=np.float64).copy()
                keep.append(a)
                setattr(m, name, 1.0 if name == "eta" else 0.0)
                setattr(m, ptr, a.ctypes.data_as(L.c_double_p))
        return m, keep


def _lobe_mask(lobes):
    if isinstance(lobes, str):
        parts = [x.strip() for x in lobes.replace("|", "+").split("+")]
    else:
        parts = list(lobes)
    mask = 0
    for x in parts:
        if x not in L.LOBES:
            raise ValueError("unknown lobe %r (use %s)" % (x, sorted(L.LOBES)))
        mask |= L.LOBES[x]
    if mask == 0:
        raise ValueError("no lobe selected")
    return mask


def _tables_struct(tables, fallback_direct, keep=None, direct=None):
    """BrdfTables for tables (see brdf); keep, when given, collects the
    Table objects so that their C tables outlive a plan."""
    t = L.BrdfTables()
    t.size = ctypes.sizeof(L.BrdfTables)
    t.flags = L.CTD_FALLBACK_DIRECT if fallback_direct else 0
    if direct is None:
        direct = tables is None
    if direct or fallback_direct:
        t.direct = L.ctd_direct_evaluators()
    if tables is None:
        return t
    if isinstance(tables, Table):
        tables = {tables.id: tables}
    elif not isinstance(tables, Mapping):
        tables = {x.id: x for x in tables}
    for key in ("g1", "renorm", "conv", "lobe"):
        x = tables.get(key)
        if x is None:
            continue
        if not isinstance(x, Table):
            raise TypeError("tables[%r] is not a ctd.Table" % key)
        setattr(t, key, x._ptr)
        if keep is not None:
            keep.append(x)
    return t


def _wavelengths(wavelength_um):
    wl = np.atleast_1d(as_real(wavelength_um, "wavelength_um"))
    if wl.ndim != 1 or wl.size == 0:
        raise ValueError("wavelength_um must be a scalar or a non-empty 1-D array")
    if not (wl > 0).all():
        raise ValueError("wavelength_um must be > 0")
    # Same rule as the scene file: a value like 645 is nanometres given
    # where micrometres are expected, not a 0.645 mm wavelength.
    if not ((wl >= 0.01) & (wl <= 100.0)).all():
        bad = float(wl[~((wl >= 0.01) & (wl <= 100.0))][0])
        raise ValueError("wavelength_um: %g um is not a wavelength in [0.01, 100] um "
                         "(micrometres: 645 nm is 0.645)" % bad)
    return wl


class BrdfPlan:
    """The BRDF of one material at fixed wavelengths and lobes with fixed
    tables, prepared once (ctd_brdf_plan_create: the material's constants
    and one-dimensional slices of the tables), then evaluated over arrays of
    directions by calling it: plan(wi, wo) is ctd.brdf(tables, material, wi,
    wo, wavelength_um, lobes) without the per-call set-up, which dominates
    for small arrays (fitting loops).  The plan copies the material and the
    wavelengths and keeps the Tables it uses alive; it is immutable and may
    be called from several threads.

    lanes=True makes the plan with CTD_PLAN_LANES: conv and renorm summed
    over their c stencil once (about 2.4 MB more, and with the default
    tables about 14 ms to make instead of 1 ms), so that points with their
    own beta, p, sigma_s, albedo or wavelengths (texture=, wavelength_um=
    per point) take about 0.6 times as long to evaluate (docs/python.md);
    the values are the same to rounding.  Worth it for large textured or
    spectral arrays, not for one material.  sampling=True makes the
    sampling tables at once, in the same C plan (a sampler that evaluates
    too: one plan instead of two)."""

    def __init__(self, tables, material, wavelength_um, lobes="all", fallback_direct=False,
                 direct=None, lanes=False, sampling=False):
        if not isinstance(material, Material):
            raise TypeError("material must be a ctd.Material")
        mask = _lobe_mask(lobes) | (L.CTD_PLAN_LANES if lanes else 0)
        smask = L.CTD_PLAN_SAMPLING if sampling else 0
        self.lanes = bool(lanes)
        wl = _wavelengths(wavelength_um)
        self._tables = []
        m, keep = material._struct(wl.size)
        t = _tables_struct(tables, fallback_direct, self._tables, direct)
        ptr = ctypes.c_void_p()
        rc = L.fn("ctd_brdf_plan_create")(ctypes.byref(ptr), ctypes.byref(t), ctypes.byref(m),
                                          wl.size, wl.ctypes.data, mask | smask)
        if rc != 0:                               # nothing formatted on success
            detail = _problem(m, wl.size)
            if rc == L.CTD_E_NOTFOUND and not detail:
                detail = ("a lobe needs a table that was not given; pass it, or direct=True "
                          "to compute that term by the direct evaluators (exact, much slower)")
            raise L.CtdError(rc, "ctd_brdf_plan_create(%r)" % material, detail)
        del keep                                  # copied by the plan
        self._ptr = ptr.value
        self._free = L.fn("ctd_brdf_plan_free")
        self._eval = L.fn("ctd_brdf_plan_eval_batch")
        try:
            self._lanes = L.fn("ctd_brdf_plan_eval_lanes")
        except AttributeError:                    # a library older than lanes
            self._lanes = None
        self.n_wavelengths = int(wl.size)
        self.wavelength_um = wl.copy()
        # The sampling plan (CTD_PLAN_SAMPLING: albedo tables, inverse CDFs)
        # is made on the first sample / pdf / albedo call, so that plans only
        # evaluated (ctd.brdf) do not pay for it.
        self._make = (t, material, mask, fallback_direct)
        self._sptr = self._ptr if sampling else None
        self._slock = threading.Lock()

    def __del__(self):
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._free(ptr)
        sptr, self._sptr = getattr(self, "_sptr", None), None
        if sptr and sptr != ptr:
            self._free(sptr)

    def _sampling(self):
        """The C plan with sampling tables, made once (thread safe)."""
        if self._sptr is None:
            with self._slock:
                if self._sptr is None:
                    t, material, mask, _ = self._make
                    m, keep = material._struct(self.n_wavelengths)
                    ptr = ctypes.c_void_p()
                    rc = L.fn("ctd_brdf_plan_create")(
                        ctypes.byref(ptr), ctypes.byref(t), ctypes.byref(m),
                        self.n_wavelengths, self.wavelength_um.ctypes.data,
                        mask | L.CTD_PLAN_SAMPLING)
                    del keep
                    L.check(rc, "ctd_brdf_plan_create(%r, sampling)" % material)
                    self._sptr = ptr.value
        return self._sptr

    @staticmethod
    def _dirs(names, arrays):
        """float64 (n, 3) rows of arrays broadcast against each other, and the
        common leading shape."""
        arrs = [as_real(a, nm, copy=False) for nm, a in zip(names, arrays)]
        for nm, a in zip(names, arrs):
            if a.ndim < 1 or a.shape[-1] != 3:
                raise ValueError("%s must have shape (..., 3)" % nm)
        shape = np.broadcast_shapes(*[a.shape[:-1] for a in arrs])
        n = math.prod(shape)
        return [column(a, shape + (3,)).reshape(n, 3) for a in arrs], shape, n

    @staticmethod
    def _nonzero(a, name):
        if not (np.abs(a).max(axis=1) > 0).all():
            raise ValueError("%s must be non-zero vectors" % name)

    def sample(self, wi, u, threads=None, return_lobe=False):
        """Draws wo given wi for uniform numbers u in [0, 1) (both (..., 3),
        broadcast): returns (wo, weight, pdf) of shapes (..., 3),
        (..., n_wavelengths), (...): the direction, rho cos(theta_o) / pdf
        per wavelength, and the density of wo in solid angle (1/sr).  A draw
        that leaves the hemisphere, or a wi at or below the horizon, gives
        zeros.  return_lobe=True also returns the lobe drawn per point
        (1 specular, 2 diffraction, 4 diffuse, 0 none)."""
        (a, b), shape, n = self._dirs(("wi", "u"), (wi, u))
        if n and not ((b >= 0.0).all() and (b < 1.0).all()):
            raise ValueError("u must be in [0, 1)")
        nw = self.n_wavelengths
        wo = np.empty((n, 3))
        w = np.empty((n, nw))
        pdf = np.empty(n)
        lobe = np.empty(n, dtype=np.uint32)
        f, ptr = L.fn("ctd_brdf_plan_sample_batch"), self._sampling()
        pa, pb, po, pw, pp, pl = (x.ctypes.data for x in (a, b, wo, w, pdf, lobe))

        def call(s, e):
            return f(ptr, e - s, pa + 24 * s, pb + 24 * s, po + 24 * s, pp + 8 * s,
                     pw + 8 * s * nw, pl + 4 * s)
        rc = run_chunked(n, threads, call) if n else 0
        if rc not in (0, L.CTD_E_DOMAIN):
            self._nonzero(a, "wi")
            L.check(rc, "ctd_brdf_plan_sample_batch")
        out = (wo.reshape(shape + (3,)), w.reshape(shape + (nw,)), pdf.reshape(shape))
        return out + (lobe.reshape(shape),) if return_lobe else out

    def pdf(self, wi, wo, threads=None):
        """The density (1/sr) with which sample() draws wo given wi (both
        (..., 3), broadcast), shape (...); 0 at or below the horizon."""
        (a, b), shape, n = self._dirs(("wi", "wo"), (wi, wo))
        pdf = np.empty(n)
        f, ptr = L.fn("ctd_brdf_plan_pdf_batch"), self._sampling()
        pa, pb, pp = a.ctypes.data, b.ctypes.data, pdf.ctypes.data

        def call(s, e):
            return f(ptr, e - s, pa + 24 * s, pb + 24 * s, pp + 8 * s)
        rc = run_chunked(n, threads, call) if n else 0
        if rc not in (0, L.CTD_E_DOMAIN):
            self._nonzero(a, "wi")
            self._nonzero(b, "wo")
            L.check(rc, "ctd_brdf_plan_pdf_batch")
        return pdf.reshape(shape)

    def albedo(self, cos_theta_i, lobes="all"):
        """Directional albedo (integral of rho cos(theta_o) over the
        hemisphere) of this plan's lobes among `lobes` at cos_theta_i (any
        shape, in [-1, 1]; 0 at or below the horizon), shape
        cos_theta_i.shape + (n_wavelengths,), from the plan's tables
        (within 4e-3 of a brute-force quadrature, docs/sampling.md)."""
        c = as_real(cos_theta_i, "cos_theta_i")
        if c.size and not ((c >= -1.0).all() and (c <= 1.0).all()):
            raise ValueError("cos_theta_i must be in [-1, 1]")
        mask = _lobe_mask(lobes)
        shape, nw = c.shape, self.n_wavelengths
        flat = np.ascontiguousarray(c.reshape(-1))
        out = np.empty((flat.size, nw))
        if flat.size:
            rc = L.fn("ctd_brdf_plan_albedo_batch")(self._sampling(), flat.size,
                                                    flat.ctypes.data, mask, out.ctypes.data)
            if rc not in (0, L.CTD_E_DOMAIN):
                L.check(rc, "ctd_brdf_plan_albedo_batch")
        return out.reshape(shape + (nw,))

    def __call__(self, wi, wo, return_clamped=False, threads=None, texture=None,
                 wavelength_um=None, return_status=False):
        """rho(wi, wo) in 1/sr, shape broadcast(wi, wo)[:-1] + (n_wavelengths,);
        see ctd.brdf for the arguments.  texture: {field: array} of per-point
        material fields (beta, p, sigma_s, b, c, eta, k, albedo) over the
        plan's material; wavelength_um: per-point wavelengths, shape
        (..., n_wavelengths)."""
        f32 = (getattr(wi, "dtype", None) == np.float32 and
               getattr(wo, "dtype", None) == np.float32)
        if (texture or wavelength_um is not None or return_status or f32) and self._lanes:
            return self._call_lanes(wi, wo, texture or {}, wavelength_um, return_clamped,
                                    return_status, threads)
        if texture or wavelength_um is not None or return_status:
            raise L.CtdError(L.CTD_E_UNSUPPORTED, "BrdfPlan", "this libctd has no lanes")
        wi = as_real(wi, "wi", copy=False)
        wo = as_real(wo, "wo", copy=False)
        if wi.ndim < 1 or wi.shape[-1] != 3 or wo.ndim < 1 or wo.shape[-1] != 3:
            raise ValueError("wi and wo must have shape (..., 3)")
        shape = np.broadcast_shapes(wi.shape[:-1], wo.shape[:-1])
        n = math.prod(shape)
        # Read in place when already float64 C-contiguous of the full shape (C
        # only reads them during the call); broadcast inputs are expanded.
        a = column(wi, shape + (3,)).reshape(n, 3)
        b = column(wo, shape + (3,)).reshape(n, 3)
        nw = self.n_wavelengths
        out = np.empty((n, nw), dtype=np.float64)
        cl = np.empty(n, dtype=np.uint32) if return_clamped else None
        f, ptr = self._eval, self._ptr
        pa, pb, po = a.ctypes.data, b.ctypes.data, out.ctypes.data
        pc = cl.ctypes.data if cl is not None else None

        def call(s, e):
            return f(ptr, e - s, pa + 24 * s, pb + 24 * s, po + 8 * s * nw,
                     None if pc is None else pc + 4 * s)
        rc = run_chunked(n, threads, call) if n else 0
        if rc != 0:
            if not ((np.abs(a).max(axis=1) > 0).all() and (np.abs(b).max(axis=1) > 0).all()):
                raise ValueError("wi and wo must be non-zero vectors")
            L.check(rc, "ctd_brdf_plan_eval_batch")
        out = out.reshape(shape + (nw,))
        if return_clamped:
            return out, cl.reshape(shape)
        return out

    def _call_lanes(self, wi, wo, texture, wavelength_um, return_clamped, return_status,
                    threads):
        """ctd_brdf_plan_eval_lanes: directions read in place as strided
        component arrays (float32 or float64), per-point fields and
        wavelengths broadcast with them."""
        nw = self.n_wavelengths
        dirs = []
        for name, v in (("wi", wi), ("wo", wo)):
            a = np.asarray(v)
            if a.dtype.kind not in "iuf":
                raise TypeError("%s: expected real numbers, got dtype %s" % (name, a.dtype))
            if a.ndim < 1 or a.shape[-1] != 3:
                raise ValueError("wi and wo must have shape (..., 3)")
            dirs.append(a)
        dt = np.float32 if all(a.dtype == np.float32 for a in dirs) else np.float64
        tex = {}
        for name, v in texture.items():
            if name not in _TEXTURE:
                raise ValueError("unknown texture field %r (use %s)" % (name, _TEXTURE))
            tex[name] = as_real(v, name, copy=False, check=False)
        wl = None
        if wavelength_um is not None:
            wl = as_real(wavelength_um, "wavelength_um", copy=False, check=False)
            if wl.ndim < 1 or wl.shape[-1] != nw:
                raise ValueError("wavelength_um must have shape (..., %d)" % nw)
        shape = np.broadcast_shapes(dirs[0].shape[:-1], dirs[1].shape[:-1],
                                    *(t.shape for t in tex.values()),
                                    *(() if wl is None else (wl.shape[:-1],)))
        n = math.prod(shape)
        # views when already of the full shape, C-contiguous and of the type
        a, b = (np.ascontiguousarray(np.broadcast_to(x.astype(dt, copy=False), shape + (3,)))
                for x in dirs)
        tex = {k: np.ascontiguousarray(np.broadcast_to(v, shape)).reshape(-1)
               for k, v in tex.items()}
        if wl is not None:
            wl = np.ascontiguousarray(np.broadcast_to(wl, shape + (nw,))).reshape(n, nw)
        out = np.empty((n, nw), dtype=np.float64)
        st = np.empty(n, dtype=np.intc)
        cl = np.empty(n, dtype=np.uintc) if return_clamped else None
        f, ptr, sz = self._lanes, self._ptr, np.dtype(dt).itemsize
        pa, pb = a.ctypes.data, b.ctypes.data
        ptex = {k: v.ctypes.data for k, v in tex.items()}
        pwl = None if wl is None else wl.ctypes.data
        po, pst = out.ctypes.data, st.ctypes.data
        pc = None if cl is None else cl.ctypes.data

        def call(s, e):
            ln = L.BrdfLanes()
            ln.size = ctypes.sizeof(L.BrdfLanes)
            ln.n = e - s
            ln.dtype = L.CTD_F32 if dt == np.float32 else L.CTD_F64
            for d in range(3):
                ln.wi[d] = pa + sz * (3 * s + d)
                ln.wo[d] = pb + sz * (3 * s + d)
            ln.dir_stride = 3
            for k, p in ptex.items():
                setattr(ln, k, p + 8 * s)
            if pwl is not None:
                ln.wavelength = pwl + 8 * nw * s
            return f(ptr, ctypes.byref(ln), po + 8 * nw * s, pst + st.itemsize * s,
                     None if pc is None else pc + cl.itemsize * s)
        rc = run_chunked(n, threads, call) if n else 0
        if rc != 0 and not return_status:
            i = int(np.flatnonzero(st)[0])
            raise ValueError("point %d: %s" % (i, "wi and wo must be finite non-zero vectors"
                                               if st[i] == L.CTD_E_INVAL else
                                               "material field or wavelength outside its "
                                               "domain (%s)" % L.strerror(int(st[i]))))
        res = [out.reshape(shape + (nw,))]
        if return_clamped:
            res.append(cl.reshape(shape))
        if return_status:
            res.append(st.reshape(shape))
        return res[0] if len(res) == 1 else tuple(res)


# From this many points with their own material fields or wavelengths, a
# call's plan is made with CTD_PLAN_LANES (lanes=None): with the default file
# the flag's extra plan time is repaid from about 6000 textured points with
# the lobe table and 3000 without it (bench/lanes_python.py, docs/python.md).
LANES_AUTO_POINTS = 6000


def _auto_lanes(lanes, n_points, per_point):
    """lanes=None: CTD_PLAN_LANES for per-point calls of at least
    LANES_AUTO_POINTS points; True or False as given."""
    if lanes is None:
        return bool(per_point) and n_points >= LANES_AUTO_POINTS
    return bool(lanes)


def brdf(tables, material, wi, wo, wavelength_um, lobes="all", return_clamped=False,
         fallback_direct=False, threads=None, direct=None, return_status=False, lanes=None):
    """rho(wi, wo) in 1/sr, shape broadcast(wi, wo)[:-1] + (n_wavelengths,).

    tables: the dict from ctd.load (only "g1", "renorm", "conv" are used), an
    iterable of Tables, or None for direct evaluation of every term (exact,
    slow).  direct: compute the terms whose table is missing by the direct
    evaluators; by default True when tables is None and False otherwise, so
    that a table missing from a dict is an error rather than a silent
    10^4-fold slowdown.  lobes: "all", "specular", "diffraction", "diffuse" or a
    combination like "specular+diffraction".  return_clamped=True also
    returns per point the bits {g1: 1, renorm: 2, conv: 4} of tables whose
    lookups were clamped.  fallback_direct: answer out-of-range lookups with
    the direct evaluator (CTD_FALLBACK_DIRECT).  Calls over the same
    material and wavelengths are cheaper through one ctd.BrdfPlan.

    Per point: Material fields given as arrays (a texture, see Material) and
    wavelength_um of shape (..., nw) broadcast with the directions;
    return_status=True also returns per point 0 or the status of a bad
    direction or material (that point reads 0) instead of raising.  lanes:
    make the call's plan with CTD_PLAN_LANES (see BrdfPlan; the same values to
    rounding); None (the default) does so for calls with per-point fields or
    wavelengths over at least LANES_AUTO_POINTS (6000) points, where it pays
    for itself.  threads defaults to ctd.set_threads() / $CTD_THREADS, else
    the CPUs (at most 8)."""
    wl = np.asarray(wavelength_um)
    per_point = wl.ndim >= 2
    base_wl = np.median(wl.reshape(-1, wl.shape[-1]), axis=0) if per_point else wl
    textured = bool(material.texture) or per_point
    try:
        n = math.prod(np.broadcast_shapes(np.shape(wi)[:-1], np.shape(wo)[:-1], *[
            np.shape(a) for a in (material.texture or {}).values()]))
    except ValueError:
        n = 0   # shapes that do not broadcast: the call below says so
    plan = BrdfPlan(tables, material, base_wl, lobes, fallback_direct, direct,
                    _auto_lanes(lanes, n, textured))
    return plan(wi, wo, return_clamped=return_clamped, threads=threads,
                texture=material.texture or None,
                wavelength_um=wl if per_point else None, return_status=return_status)
