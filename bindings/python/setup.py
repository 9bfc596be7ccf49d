"""Builds libctd.so into the package when installed from the source tree.

`pip install ./bindings/python` runs this in place (pip builds in-tree), so
the C sources are at ../../src.  The library is compiled here with the
system C compiler (libm + pthread only) and shipped as ctd/libctd.so.  If
$CTD_LIB names an existing library it is copied instead; with neither, the
package installs without a library and ctd._lib looks at $CTD_LIB and the
system search path at import time.
"""
import glob
import os
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.normpath(os.path.join(HERE, "..", "..", "src"))


def build_lib(dest):
    env_lib = os.environ.get("CTD_LIB")
    if env_lib and os.path.exists(env_lib):
        shutil.copyfile(env_lib, dest)
        return True
    sources = sorted(glob.glob(os.path.join(SRC, "*.c")))
    if not sources or not os.path.exists(os.path.join(SRC, "ctd.h")):
        return False
    cc = os.environ.get("CC", "cc")
    cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-D_POSIX_C_SOURCE=200809L",
           "-I" + SRC, "-o", dest] + sources + ["-lm", "-lpthread"]
    subprocess.check_call(cmd)
    return True


class BuildWithLib(build_py):
    def run(self):
        super().run()
        out = os.path.join(self.build_lib, "ctd")
        os.makedirs(out, exist_ok=True)
        if not build_lib(os.path.join(out, "libctd.so")):
            self.warn("libctd sources not found and CTD_LIB unset: installing without "
                      "libctd.so (set CTD_LIB at run time)")


class BinaryDistribution(Distribution):
    def has_ext_modules(self):
        return True      # the wheel carries a native library


setup(cmdclass={"build_py": BuildWithLib}, distclass=BinaryDistribution)
