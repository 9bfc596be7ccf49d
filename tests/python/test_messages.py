"""Bad requests get a message that names what is wrong and why, a non-zero
status, and no output file; requests that were silently reinterpreted
(repeated options, misspelt names, nanometres for micrometres) are errors."""
import math
import os
import subprocess

import numpy as np
import pytest

import ctd

HERE = os.path.dirname(os.path.abspath(__file__))
CTDGEN = os.environ.get("CTDGEN", os.path.join(HERE, "..", "..", "build", "ctdgen"))


def ctdgen(tmp_path, *args):
    out = str(tmp_path / "out.ctd")
    p = subprocess.run([CTDGEN, *args, "-o", out], capture_output=True, text=True)
    return p, os.path.exists(out)


@pytest.mark.parametrize("args,status,words", [
    (["--table", "renorm", "--axis", "b:warp=log:-1"], 2,
     ["renorm.b", "warp=log:-1", "[0.1, 1000]", "x + A > 0"]),
    (["--table", "renorm", "--method", "hp17"], 2, ["hp17", "renorm", "exact"]),
    (["--table", "conv", "--method", "fast"], 2, ["fast", "exact or hp17"]),
    (["--table", "renorm", "--range", "compact", "--range", "default"], 2, ["--range", "twice"]),
    (["--table", "renorm", "--axis", "b:n=3,n=4"], 2, ["--axis b", "n given twice"]),
    (["--table", "renorm", "--tol", "1e-3", "--tol", "1e-4"], 2, ["--tol", "twice"]),
    (["--table", "renorm", "--axis", "zz:n=3"], 2, ["zz", "no selected table"]),
])
def test_cli_messages(tmp_path, args, status, words):
    p, wrote = ctdgen(tmp_path, *args)
    assert p.returncode == status, p.stderr
    assert not wrote
    assert p.stderr.count("\n") == 1, p.stderr
    for w in words:
        assert w in p.stderr, (w, p.stderr)


def test_help_lists_interp_and_methods():
    out = subprocess.run([CTDGEN, "--help"], capture_output=True, text=True).stdout
    assert "interp (linear or cubic)" in out
    assert "renorm exact" in out and "conv energy (the default), exact or hp17" in out
    # the methods ctdgen accepts are the library's (ctd_gen_methods)
    p = subprocess.run([CTDGEN, "--table", "conv", "--method", "bogus", "--dry-run"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "table conv has methods energy, exact or hp17" in p.stderr
    p = subprocess.run([CTDGEN, "--table", "conv", "--method", "energy", "--dry-run"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "table conv method energy:" in p.stdout, p.stderr


@pytest.mark.parametrize("kw,words", [
    (dict(range="huge"), ["range", "'huge'", "compact"]),
    (dict(tol=math.nan), ["tol", "nan"]),
    (dict(tol=2.0), ["tol", "[0, 1]"]),
    (dict(threads=-1), ["threads", ">= 0"]),
    (dict(method="hp17"), ["renorm", "exact", "'hp17'"]),
    (dict(overrides={"zz": {"n": 3}}), ["no axis 'zz'", "sin_theta, b, c"]),
    (dict(dtype="f16"), ["dtype", "'f16'"]),
])
def test_generate_messages(kw, words):
    with pytest.raises(ValueError) as e:
        ctd.generate("renorm", **kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_generate_lists_come_from_the_library():
    # the bindings check methods and axis names against ctd_gen_methods/axes
    with pytest.raises(ValueError, match="table 'conv' has methods energy, exact or hp17"):
        ctd.generate("conv", method="bogus")
    with pytest.raises(ValueError, match=r"its axes: p, beta, beta_rel, c, u\)"):
        ctd.generate("conv", overrides={"zz": 3})


def test_save_checks_ids(tmp_path):
    t = ctd.generate("renorm", range="compact",
                     overrides={"b": (1.0, 1.0, 1), "c": (2.0, 2.0, 1), "sin_theta": {"n": 8}})
    path = str(tmp_path / "w.ctd")
    with pytest.raises(ValueError, match="key 'wrongid' holds table 'renorm'"):
        ctd.save({"wrongid": t}, path)
    assert not os.path.exists(path)
    ctd.save({"renorm": t}, path)
    assert list(ctd.load(path)) == ["renorm"]


def test_eval_threads_zero_means_every_cpu():
    t = ctd.generate("renorm", range="compact",
                     overrides={"b": (1.0, 1.0, 1), "c": (2.0, 2.0, 1), "sin_theta": {"n": 8}})
    a = t.eval(sin_theta=np.linspace(0, 1, 5), b=1.0, c=2.0, threads=0)
    b = t.eval(sin_theta=np.linspace(0, 1, 5), b=1.0, c=2.0, threads=1)
    assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="threads must be >= 0"):
        t.eval(sin_theta=0.5, b=1.0, c=2.0, threads=-2)


def test_wavelength_in_nanometres_is_an_error():
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.03, b=1.5, c=2.5, eta=1.5)
    wi = np.array([0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="645 um is not a wavelength.*0.645"):
        ctd.brdf(None, m, wi, wi, [645.0, 526.0])
