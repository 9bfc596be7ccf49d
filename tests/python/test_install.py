"""`make install` into a staging directory, then build and run a small C
program against what was installed, found only through the installed ctd.pc.

The program links the installed libctd.a statically (the test checks that the
binary runs without the staged libctd.so on the loader path) and, separately,
the installed libctd.so.  What it checks is computed independently here:
ctd_version() against CTD_VERSION_STRING, N(1) = 1/pi, and a multilinear
lookup of a table whose values are a linear function of the coordinates
(reproduced exactly by the interpolation).
"""

import os
import re
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PREFIX = "/usr/local"

PROGRAM = r"""
#include <ctd.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

int main(void)
{
    double n1, v, nodes0[3] = {0.0, 1.0, 4.0}, nodes1[2] = {-1.0, 1.0};
    double x[2] = {2.5, 0.25};
    const char *ch[1] = {"v"};
    ctd_axis ax[2];
    ctd_table *t = NULL;
    unsigned clamped = 99;
    size_t i, j;
    if (strcmp(ctd_version(), CTD_VERSION_STRING) != 0) {
        printf("version mismatch %s\n", ctd_version());
        return 1;
    }
    if (ctd_epd_norm(1.0, &n1) != CTD_OK || fabs(n1 - 1.0 / 3.141592653589793) > 1e-12) {
        printf("N(1) wrong\n");
        return 1;
    }
    memset(ax, 0, sizeof ax);
    ax[0].name = "a"; ax[0].unit = "1"; ax[0].n = 3; ax[0].nodes = nodes0;
    ax[1].name = "b"; ax[1].unit = "1"; ax[1].n = 2; ax[1].nodes = nodes1;
    ax[0].clamp_lo = ax[0].clamp_hi = ax[1].clamp_lo = ax[1].clamp_hi = NAN;
    if (ctd_table_create(&t, "demo", CTD_F64, 2, ax, 1, ch) != CTD_OK) {
        printf("create failed\n");
        return 1;
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 2; j++)
            ctd_table_values(t)[i * 2 + j] = 3.0 * nodes0[i] - 2.0 * nodes1[j] + 1.0;
    if (ctd_table_eval(t, x, &v, &clamped) != CTD_OK || clamped != 0 ||
        fabs(v - (3.0 * 2.5 - 2.0 * 0.25 + 1.0)) > 1e-12) {
        printf("lookup wrong %.17g\n", v);
        return 1;
    }
    ctd_table_free(t);
    printf("ok %s\n", ctd_version());
    return 0;
}
"""


def _need(tool):
    if shutil.which(tool) is None:
        pytest.skip(f"`{tool}` is not installed, cannot test `make install`")


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    _need("make")
    _need("cc")
    _need("pkg-config")
    dest = tmp_path_factory.mktemp("destdir")
    r = subprocess.run(
        ["make", "-C", ROOT, "install", f"DESTDIR={dest}", f"PREFIX={PREFIX}"],
        capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"make install failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return str(dest)


def _pc_env(dest):
    env = dict(os.environ)
    env["PKG_CONFIG_PATH"] = os.path.join(dest, PREFIX.lstrip("/"), "lib", "pkgconfig")
    env["PKG_CONFIG_LIBDIR"] = env["PKG_CONFIG_PATH"]  # only the staged ctd.pc
    env["PKG_CONFIG_SYSROOT_DIR"] = dest
    env.pop("LD_LIBRARY_PATH", None)
    return env


def _pkg(dest, *args):
    r = subprocess.run(["pkg-config", *args, "ctd"], capture_output=True, text=True,
                       env=_pc_env(dest), timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


def test_installed_files(staged):
    base = os.path.join(staged, PREFIX.lstrip("/"))
    for rel in ("include/ctd.h", "lib/libctd.a", "lib/libctd.so.0", "lib/libctd.so",
                "lib/pkgconfig/ctd.pc", "bin/ctdgen"):
        assert os.path.exists(os.path.join(base, rel)), rel
    assert os.path.islink(os.path.join(base, "lib/libctd.so"))
    with open(os.path.join(base, "lib/pkgconfig/ctd.pc")) as f:
        pc = f.read()
    # The .pc names the final prefix, not the staging directory.
    assert staged not in pc
    assert re.search(r"^prefix=/usr/local$", pc, re.M), pc
    with open(os.path.join(ROOT, "src", "ctd.h")) as f:
        version = re.search(r'#define CTD_VERSION_STRING "([^"]+)"', f.read()).group(1)
    assert _pkg(staged, "--modversion") == [version]
    # The installed header is the source header.
    with open(os.path.join(base, "include/ctd.h"), "rb") as a, \
            open(os.path.join(ROOT, "src", "ctd.h"), "rb") as b:
        assert a.read() == b.read()


def test_installed_ctdgen_runs(staged):
    exe = os.path.join(staged, PREFIX.lstrip("/"), "bin", "ctdgen")
    r = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() != ""


def _build_and_run(staged, tmp_path, link_args, env_extra=None):
    src = tmp_path / "demo.c"
    src.write_text(PROGRAM)
    exe = tmp_path / "demo"
    cflags = _pkg(staged, "--cflags")
    assert any(f.startswith("-I" + staged) for f in cflags), cflags
    r = subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", *cflags, str(src), "-o", str(exe),
                        *link_args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"compile failed: {r.stderr}"
    env = dict(os.environ)
    env.pop("LD_LIBRARY_PATH", None)
    env.update(env_extra or {})
    r = subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith("ok "), r.stdout
    return exe


def test_static_link_against_installed_archive(staged, tmp_path):
    libs = _pkg(staged, "--libs", "--static")
    assert "-lctd" in libs, libs
    assert "-lm" in libs and "-lpthread" in libs, libs  # Libs.private carried through
    # Force the archive for -lctd only; libm/libpthread stay dynamic.
    link = []
    for a in libs:
        link += ["-Wl,-Bstatic", "-lctd", "-Wl,-Bdynamic"] if a == "-lctd" else [a]
    exe = _build_and_run(staged, tmp_path, link)
    # No dependency on libctd.so: it is not on the loader path, and ldd agrees.
    if shutil.which("ldd"):
        r = subprocess.run(["ldd", str(exe)], capture_output=True, text=True, timeout=60)
        assert "libctd" not in r.stdout, r.stdout


def test_shared_link_against_installed_library(staged, tmp_path):
    libs = _pkg(staged, "--libs")
    libdir = os.path.join(staged, PREFIX.lstrip("/"), "lib")
    exe = _build_and_run(staged, tmp_path, libs + ["-lm"], {"LD_LIBRARY_PATH": libdir})
    if shutil.which("ldd"):
        env = dict(os.environ, LD_LIBRARY_PATH=libdir)
        r = subprocess.run(["ldd", str(exe)], capture_output=True, text=True, env=env,
                           timeout=60)
        assert "libctd.so.0 => " + libdir in r.stdout, r.stdout


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
