"""The direct evaluators (PHYSICS.md sections 1-4), vectorised over numpy
arrays.  libctd has no batch form for them, so they loop in Python over the
broadcast arguments; each element is one C call (about 1.5 us of Python
per element on top of the C work)."""
import ctypes
import math

import numpy as np

from . import _lib as L
from ._util import as_real


def _loop(name, fname, nout, args, extra=(), lead=(), kinds=None):
    """One C call per broadcast element: fname(*lead, *xs, *extra, &out...)
    with the outputs' ctypes kinds (default c_double; c_uint gives uint32)."""
    arrs = [as_real(a, n) for n, a in args]
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    size = math.prod(shape)
    # Python floats, broadcast, one list per argument: the loop below then
    # costs one ctypes call per element and nothing else.
    flat = [np.broadcast_to(a, shape).reshape(-1).tolist() for a in arrs]
    kinds = kinds or [ctypes.c_double] * nout
    outs = [np.empty(size, dtype=np.uint32 if k is ctypes.c_uint else np.float64) for k in kinds]
    f = L.fn(fname)
    cells = [k() for k in kinds]
    refs = [ctypes.byref(c) for c in cells]
    tail = tuple(extra) + tuple(refs)
    if nout == 1:
        o0, c0 = outs[0], cells[0]
        for i, xs in enumerate(zip(*flat)):
            rc = f(*lead, *xs, *tail)
            if rc != 0:
                raise L.CtdError(rc, "%s(%s)" % (name, ", ".join(
                    "%s=%r" % (n, x) for (n, _), x in zip(args, xs))))
            o0[i] = c0.value
    else:
        for i, xs in enumerate(zip(*flat)):
            rc = f(*lead, *xs, *tail)
            if rc != 0:
                raise L.CtdError(rc, "%s(%s)" % (name, ", ".join(
                    "%s=%r" % (n, x) for (n, _), x in zip(args, xs))))
            for o, c in zip(outs, cells):
                o[i] = c.value
    outs = [o.reshape(shape) for o in outs]
    return outs[0] if nout == 1 else tuple(outs)


def epd_norm(p):
    """N(p) = p / (pi Gamma(1/p))."""
    arr = as_real(p, "p")
    out = np.empty(arr.size)
    v = ctypes.c_double()
    for i, x in enumerate(arr.reshape(-1)):
        L.check(L.ctd_epd_norm(float(x), ctypes.byref(v)), "epd_norm(p=%r)" % float(x))
        out[i] = v.value
    return out.reshape(arr.shape)


def g1(t, p):
    """Smith G1 of the EPD at t = beta tan(theta), shape p."""
    return _loop("g1", "ctd_g1_direct", 1, [("t", t), ("p", p)])


def g1_lambda(t, p):
    """Smith Lambda of the EPD at t = beta tan(theta), shape p."""
    return _loop("g1_lambda", "ctd_g1_lambda", 1, [("t", t), ("p", p)])


def sigma_rel2(s, b, c, tol=0.0):
    """T = sigma_rel^2 / sigma_s^2 at sin(theta) = s, b = b/lambda, c."""
    return _loop("sigma_rel2", "ctd_sigma_rel2", 1, [("s", s), ("b", b), ("c", c), ("tol", tol)])


def conv_direct(theta_h, p, beta, c, u):
    """The exact convolution C(theta_h) = (S*D)(theta_h) (D without N/beta^2)."""
    return _loop("conv_direct", "ctd_conv_direct", 1,
                 [("theta_h", theta_h), ("p", p), ("beta", beta), ("c", c), ("u", u)])


def conv_fit(p, beta, c, u, method="exact"):
    """(scale, uprime, resid) of the fit C ~ scale (1 + 4 uprime^2 sin^2)^(-(c+1)/2).

    method: "exact" (unweighted least squares of the exact C), "energy" (the
    energy-preserving fit of the default tables) or "hp17" (HP17's recipe)."""
    if method not in ("exact", "hp17", "energy"):
        raise ValueError("method must be 'exact', 'energy' or 'hp17'")
    return _loop("conv_fit", "ctd_conv_fit", 3,
                 [("p", p), ("beta", beta), ("c", c), ("u", u)], extra=(L.enc(method),))


def lobe_q(p, beta, c, u, theta_h):
    """The lobe table's mesh coordinate q in [0, 1] of theta_h in [0, pi/2]
    (docs/lobe.md): where table "lobe" holds ln(N(p)/beta^2 C(theta_h)), so
    that table.eval([p, beta, c, u, q]) gives it."""
    return _loop("lobe_q", "ctd_lobe_q", 1,
                 [("p", p), ("beta", beta), ("c", c), ("u", u), ("theta_h", theta_h)])


def lobe(table, p, beta, c, u, theta_h, return_clamped=False):
    """The diffraction lobe N(p)/beta^2 C(theta_h) (the convolution with the
    normalised NDF, docs/lobe.md) from a lobe table (a Table of id "lobe"),
    by ctd_lobe_lookup: the mesh coordinate and the table's cubic rule in one
    call per element, at (p, beta, c, u) clamped to the table's ranges.
    return_clamped=True also returns a uint32 array with bits 0-4 set where
    p, beta, c, u or theta_h was clamped."""
    if getattr(table, "id", None) != "lobe":
        raise TypeError("lobe: needs table 'lobe' (ctd.load(...)['lobe']), not %r" % (table,))
    v, clamped = _loop("lobe", "ctd_lobe_lookup", 2,
                       [("p", p), ("beta", beta), ("c", c), ("u", u), ("theta_h", theta_h)],
                       lead=(table._ptr,), kinds=[ctypes.c_double, ctypes.c_uint])
    return (v, clamped) if return_clamped else v


def fresnel(cos_theta, eta, k=0.0):
    """Unpolarised Fresnel reflectance for the index eta + i k."""
    return _loop("fresnel", "ctd_fresnel", 1, [("cos_theta", cos_theta), ("eta", eta), ("k", k)])
