"""Loading libctd.so and declaring its C interface (ctypes).

The library is looked for, in order, at $CTD_LIB, next to this package
(an installed copy, see setup.py), in the source tree's build/ directory
(bindings/python/../../build/libctd.so) and on the system search path.
Struct layouts mirror src/ctd.h; every struct that carries a `size` field is
passed with size = ctypes.sizeof(struct).
"""
import ctypes
import ctypes.util
import os

_HERE = os.path.dirname(os.path.abspath(__file__))

# enum ctd_status
STATUS = {
    0: "CTD_OK", -1: "CTD_E_INVAL", -2: "CTD_E_NOMEM", -3: "CTD_E_IO",
    -4: "CTD_E_TRUNCATED", -5: "CTD_E_MAGIC", -6: "CTD_E_VERSION", -7: "CTD_E_CRC",
    -8: "CTD_E_FORMAT", -9: "CTD_E_LIMIT", -10: "CTD_E_NODES", -11: "CTD_E_NOTFOUND",
    -12: "CTD_E_DOMAIN", -13: "CTD_E_UNSUPPORTED", -14: "CTD_E_NOCONV", -15: "CTD_E_VALUE",
}
CTD_F32, CTD_F64 = 1, 2
WARPS = {"linear": 0, "log": 1, "reciprocal": 2, "rational": 3, "expinvpow": 4, "pow": 5,
         "log1psq": 6, "neglog": 7}
WARP_NAMES = {v: k for k, v in WARPS.items()}
CTD_CLAMP_INVALID = 0x80000000
CTD_FALLBACK_DIRECT = 1
CTD_E_NOTFOUND, CTD_E_UNSUPPORTED = -11, -13
LOBES = {"specular": 1, "diffraction": 2, "diffuse": 4, "all": 7}
CTD_PLAN_SAMPLING = 0x100
CTD_PLAN_LANES = 0x200
CTD_E_INVAL, CTD_E_DOMAIN = -1, -12
BRDF_CLAMP = {"g1": 1, "renorm": 2, "conv": 4}


class CtdError(Exception):
    """A libctd call failed.  status: the negative ctd_status code; name:
    its enum name; message: ctd_strerror(status); detail: the file's
    ctd_file_detail() for reads, ctd_material_problem() for a rejected
    material, else ""."""

    def __init__(self, status, where="", detail=""):
        self.status = int(status)
        self.name = STATUS.get(self.status, "unknown")
        self.message = strerror(self.status)
        self.detail = detail or ""
        self.where = where
        text = "%s: %s (%s)" % (where, self.message, self.name) if where else \
            "%s (%s)" % (self.message, self.name)
        if self.detail:
            text += ": " + self.detail
        super().__init__(text)


def _candidates():
    env = os.environ.get("CTD_LIB")
    if env:
        yield env
    yield os.path.join(_HERE, "libctd.so")
    # bindings/python/ctd -> repository root is three levels up
    yield os.path.normpath(os.path.join(_HERE, "..", "..", "..", "build", "libctd.so"))
    found = ctypes.util.find_library("ctd")
    if found:
        yield found


def _load():
    tried = []
    for path in _candidates():
        if os.sep in path and not os.path.exists(path):
            tried.append(path + " (missing)")
            continue
        try:
            return ctypes.CDLL(path), path
        except OSError as e:
            tried.append("%s (%s)" % (path, e))
    raise ImportError("ctd: cannot find libctd.so; set CTD_LIB. Tried: " + "; ".join(tried))


lib, lib_path = _load()

c_double_p = ctypes.POINTER(ctypes.c_double)
c_unsigned_p = ctypes.POINTER(ctypes.c_uint)


class Axis(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("name", ctypes.c_char_p), ("unit", ctypes.c_char_p),
                ("warp", ctypes.c_int), ("warp_a", ctypes.c_double),
                ("n", ctypes.c_size_t), ("nodes", c_double_p),
                ("clamp_lo", ctypes.c_double), ("clamp_hi", ctypes.c_double),
                ("rel_axis", ctypes.c_int), ("rel_n", ctypes.c_size_t),
                ("rel_x", c_double_p), ("rel_y", c_double_p),
                ("interp", ctypes.c_int)]


class AxisOverride(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("lo", ctypes.c_double), ("hi", ctypes.c_double),
                ("n", ctypes.c_size_t), ("warp", ctypes.c_int), ("warp_a", ctypes.c_double),
                ("interp", ctypes.c_int)]


PROGRESS_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_double)


class GenOpts(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("range", ctypes.c_char_p),
                ("method", ctypes.c_char_p), ("dtype", ctypes.c_int),
                ("threads", ctypes.c_int), ("tol", ctypes.c_double),
                ("n_overrides", ctypes.c_size_t),
                ("overrides", ctypes.POINTER(AxisOverride)),
                ("command", ctypes.c_char_p), ("progress", PROGRESS_FN),
                ("progress_user", ctypes.c_void_p), ("override_size", ctypes.c_size_t),
                ("detail", ctypes.c_void_p), ("detail_size", ctypes.c_size_t),
                ("flags", ctypes.c_uint), ("cert_points", ctypes.c_size_t)]


class MaterialC(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("beta", ctypes.c_double), ("p", ctypes.c_double),
                ("sigma_s", ctypes.c_double), ("b", ctypes.c_double), ("c", ctypes.c_double),
                ("eta", ctypes.c_double), ("k", ctypes.c_double), ("albedo", ctypes.c_double),
                ("eta_wl", c_double_p), ("k_wl", c_double_p), ("albedo_wl", c_double_p),
                ("q_scale", ctypes.c_double)]


class BrdfLanes(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("n", ctypes.c_size_t), ("dtype", ctypes.c_int),
                ("wi", ctypes.c_void_p * 3), ("wo", ctypes.c_void_p * 3),
                ("dir_stride", ctypes.c_size_t), ("materials", ctypes.c_void_p),
                ("n_materials", ctypes.c_size_t), ("material", ctypes.c_void_p),
                ("beta", ctypes.c_void_p), ("p", ctypes.c_void_p), ("sigma_s", ctypes.c_void_p),
                ("b", ctypes.c_void_p), ("c", ctypes.c_void_p), ("eta", ctypes.c_void_p),
                ("k", ctypes.c_void_p), ("albedo", ctypes.c_void_p),
                ("param_stride", ctypes.c_size_t), ("wavelength", ctypes.c_void_p),
                ("wl_stride", ctypes.c_size_t)]


class BrdfTables(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("g1", ctypes.c_void_p),
                ("renorm", ctypes.c_void_p), ("conv", ctypes.c_void_p),
                ("flags", ctypes.c_uint), ("direct", ctypes.c_void_p),
                ("lobe", ctypes.c_void_p)]


def _fn(name, restype, argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = argtypes
    return f


_VP, _INT, _SZ, _D, _S = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t, ctypes.c_double, ctypes.c_char_p
_PD = c_double_p

ctd_strerror = _fn("ctd_strerror", _S, [_INT])
ctd_version = _fn("ctd_version", _S, [])
ctd_direct_evaluators = _fn("ctd_direct_evaluators", ctypes.c_void_p, [])
ctd_file_new = _fn("ctd_file_new", _VP, [])
ctd_file_free = _fn("ctd_file_free", None, [_VP])
ctd_file_read = _fn("ctd_file_read", _INT, [_VP, _S])
ctd_file_read_mem = _fn("ctd_file_read_mem", _INT, [_VP, ctypes.c_char_p, _SZ])
ctd_file_detail = _fn("ctd_file_detail", _S, [_VP])
ctd_file_count = _fn("ctd_file_count", _SZ, [_VP])
ctd_file_at = _fn("ctd_file_at", _VP, [_VP, _SZ])
ctd_file_get = _fn("ctd_file_get", _VP, [_VP, _S])
ctd_file_add = _fn("ctd_file_add", _INT, [_VP, _VP])
ctd_file_write = _fn("ctd_file_write", _INT, [_VP, _S, ctypes.c_char_p, ctypes.c_size_t])
ctd_table_create = _fn("ctd_table_create", _INT,
                       [ctypes.POINTER(_VP), _S, _INT, _INT, ctypes.POINTER(Axis), _INT,
                        ctypes.POINTER(_S)])
ctd_table_free = _fn("ctd_table_free", None, [_VP])
ctd_table_values = _fn("ctd_table_values", _VP, [_VP])
ctd_table_values_const = _fn("ctd_table_values_const", _VP, [_VP])
ctd_table_value_count = _fn("ctd_table_value_count", _SZ, [_VP])
ctd_table_values_copy = _fn("ctd_table_values_copy", _INT, [_VP, _SZ, _SZ, _VP])
ctd_table_encoding = _fn("ctd_table_encoding", _INT, [_VP, _INT])
ctd_table_set_encoding = _fn("ctd_table_set_encoding", _INT, [_VP, _INT, _INT])
ctd_table_id = _fn("ctd_table_id", _S, [_VP])
ctd_table_dtype = _fn("ctd_table_dtype", _INT, [_VP])
ctd_table_rank = _fn("ctd_table_rank", _INT, [_VP])
ctd_table_nchannels = _fn("ctd_table_nchannels", _INT, [_VP])
ctd_table_channel = _fn("ctd_table_channel", _S, [_VP, _INT])
ctd_table_axis = _fn("ctd_table_axis", _INT, [_VP, _INT, ctypes.POINTER(Axis)])
ctd_table_meta_set = _fn("ctd_table_meta_set", _INT, [_VP, _S, _S])
ctd_table_meta_count = _fn("ctd_table_meta_count", _SZ, [_VP])
ctd_table_meta_at = _fn("ctd_table_meta_at", _INT,
                        [_VP, _SZ, ctypes.POINTER(_S), ctypes.POINTER(_S)])
ctd_table_eval_batch = _fn("ctd_table_eval_batch", _INT, [_VP, _SZ, _VP, _VP, _VP])
# Missing from libraries older than the column entry point: Table.eval then
# packs the coordinates into rows for ctd_table_eval_batch.
try:
    ctd_table_eval_columns = _fn("ctd_table_eval_columns", _INT,
                                 [_VP, _SZ, ctypes.POINTER(_VP), _VP, _VP])
except AttributeError:
    ctd_table_eval_columns = None
ctd_epd_norm = _fn("ctd_epd_norm", _INT, [_D, _PD])
ctd_gen_opts_init = _fn("ctd_gen_opts_init", None, [ctypes.POINTER(GenOpts)])
ctd_generate = _fn("ctd_generate", _INT, [_S, ctypes.POINTER(GenOpts), ctypes.POINTER(_VP)])
# The generators' axis names and methods (NULL-terminated static lists).
ctd_gen_axes = _fn("ctd_gen_axes", ctypes.POINTER(ctypes.c_char_p), [_S])
ctd_gen_methods = _fn("ctd_gen_methods", ctypes.POINTER(ctypes.c_char_p), [_S])

# Evaluators implemented by other modules; looked up lazily so that the
# table/format half of the bindings works even with a partial library.
_LAZY = {
    "ctd_g1_direct": (_INT, [_D, _D, _PD]),
    "ctd_g1_lambda": (_INT, [_D, _D, _PD]),
    "ctd_sigma_rel2": (_INT, [_D, _D, _D, _D, _PD]),
    "ctd_conv_direct": (_INT, [_D, _D, _D, _D, _D, _PD]),
    "ctd_conv_fit": (_INT, [_D, _D, _D, _D, _S, _PD, _PD, _PD]),
    "ctd_lobe_q": (_INT, [_D, _D, _D, _D, _D, _PD]),
    "ctd_lobe_lookup": (_INT, [_VP, _D, _D, _D, _D, _D, _PD, ctypes.POINTER(ctypes.c_uint)]),
    "ctd_fresnel": (_INT, [_D, _D, _D, _PD]),
    "ctd_material_problem": (_S, [_VP, _SZ]),
    "ctd_brdf_eval_batch": (_INT, [ctypes.POINTER(BrdfTables), ctypes.POINTER(MaterialC), _SZ,
                                   _VP, _VP, _SZ, _VP, ctypes.c_uint, _VP, _VP]),
    "ctd_brdf_plan_create": (_INT, [ctypes.POINTER(_VP), ctypes.POINTER(BrdfTables),
                                    ctypes.POINTER(MaterialC), _SZ, _VP, ctypes.c_uint]),
    "ctd_brdf_plan_free": (None, [_VP]),
    "ctd_brdf_plan_eval_batch": (_INT, [_VP, _SZ, _VP, _VP, _VP, _VP]),
    "ctd_brdf_plan_sample_batch": (_INT, [_VP, _SZ, _VP, _VP, _VP, _VP, _VP, _VP]),
    "ctd_brdf_plan_pdf_batch": (_INT, [_VP, _SZ, _VP, _VP, _VP]),
    "ctd_brdf_plan_albedo_batch": (_INT, [_VP, _SZ, _VP, ctypes.c_uint, _VP]),
    "ctd_brdf_plan_eval_lanes": (_INT, [_VP, _VP, _VP, _VP, _VP]),
    "ctd_brdf_plan_eval_pdf_lanes": (_INT, [_VP, _VP, _VP, _VP, _VP, _VP]),
    "ctd_brdf_plan_sample_lanes": (_INT, [_VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP]),
}
_lazy_cache = {}


def fn(name):
    """The C function `name` with its prototype set (AttributeError if the
    library was built without it)."""
    f = _lazy_cache.get(name)
    if f is None:
        restype, argtypes = _LAZY[name]
        f = _fn(name, restype, argtypes)
        _lazy_cache[name] = f
    return f


def strerror(status):
    s = ctd_strerror(int(status))
    return s.decode("utf-8", "replace") if s else "unknown status"


def check(status, where="", detail=""):
    if status != 0:
        raise CtdError(status, where, detail)


def enc(s):
    """str -> bytes for a C string (None stays None)."""
    if s is None:
        return None
    if isinstance(s, bytes):
        return s
    if not isinstance(s, str):
        raise TypeError("expected a string, got %r" % type(s).__name__)
    if "\0" in s:
        raise ValueError("string contains NUL")
    return s.encode("utf-8")


def dec(b):
    return None if b is None else b.decode("utf-8", "replace")
