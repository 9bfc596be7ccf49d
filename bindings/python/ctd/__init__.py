"""ctd: Python bindings of libctd (ctypes + numpy).

    import ctd
    tabs = ctd.load("tables/ctd-default.ctd")        # dict id -> Table
    g = tabs["g1"].eval(p=1.0, t=np.linspace(0, 5, 11))   # (..., channels)
    m = ctd.Material(beta=0.1, p=1.2, sigma_s=0.02, b=1.5, c=2.5, eta=1.9, k=3.6)
    rho = ctd.brdf(tabs, m, wi, wo, [0.645, 0.526, 0.444])  # (..., 3)
    plan = ctd.BrdfPlan(tabs, m, [0.645, 0.526, 0.444])     # set up once,
    rho = plan(wi, wo)                                       # call many times
    wo, weight, pdf = plan.sample(wi, u)                     # importance sampling

Errors from the library raise ctd.CtdError (status, name, message, detail).
The library is found at $CTD_LIB, next to the package, in ../../build of the
source tree, or on the system path (see ctd._lib).
"""
from ._lib import CtdError, lib_path
from ._lib import ctd_version as _ctd_version
from ._tables import Table, generate, load, loads, save
from ._direct import (conv_direct, conv_fit, epd_norm, fresnel, g1, g1_lambda, lobe, lobe_q,
                      sigma_rel2)
from ._brdf import BrdfPlan, Material, brdf
from ._util import set_threads

__version__ = "0.6.0"
library_version = _ctd_version().decode()

__all__ = ["CtdError", "Table", "load", "loads", "save", "generate", "g1", "g1_lambda",
           "sigma_rel2", "conv_direct", "conv_fit", "lobe", "lobe_q", "epd_norm", "fresnel", "Material",
           "brdf", "BrdfPlan", "set_threads",
           "lib_path", "library_version"]
