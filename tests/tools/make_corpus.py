#!/usr/bin/python3
"""make_corpus.py - writes the seed inputs of tests/fuzz-corpus/.

Small valid files that reach every part of the loader (both element types,
ranks 1..4, every warp, +inf nodes, relative axes, inner clamp ranges,
metadata, several tables), encoded by the spec-only writer
tests/tools/ctdread.py and checked to decode again.  The golden and hostile
files are corpus inputs too (make fuzz-run passes their directories).

    /usr/bin/python3 tests/tools/make_corpus.py [OUTDIR]
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ctdread as cr  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
A = cr.Axis


def grid(shape, nch, f):
    out = []

    def rec(idx, d):
        if d == len(shape):
            for c in range(nch):
                out.append(f(idx, c))
            return
        for i in range(shape[d]):
            rec(idx + [i], d + 1)
    rec([], 0)
    return out


def seeds():
    inf = math.inf
    s = {}
    t = cr.Table("g1", cr.F64, [A("p", "1", cr.LOG, 0.0, [0.05, 0.5, 5.0]),
                                A("t", "1", cr.EXPINVPOW, 20.0, [0.0, 0.1, 1.0, 10.0, inf])],
                 ["g1"], grid([3, 5], 1, lambda i, c: 1.0 / (1 + i[0] + i[1])),
                 [("method", "exact"), ("writer", "seed")], encodings=[cr.ENC_LOG1M])
    s["g1-f64.ctd"] = cr.CtdFile([t])
    t = cr.Table("renorm", cr.F32,
                 [A("sin_theta", "1", cr.LINEAR, 0.0, [0.0, 0.5, 0.99]),
                  A("b", "1", cr.RECIPROCAL, 10.0, [0.1, 1.0, 1000.0]),
                  A("c", "1", cr.RECIPROCAL, 0.0, [1.01, 2.0, 101.0])],
                 ["sigma_rel2"], grid([3, 3, 3], 1, lambda i, c: 0.1 * sum(i)))
    s["renorm-f32.ctd"] = cr.CtdFile([t])
    t = cr.Table("conv", cr.F32,
                 [A("p", "1", cr.LINEAR, 0.0, [0.5, 1.0, 5.0]),
                  A("beta_rel", "1", cr.POW, 0.5, [0.0, 0.25, 1.0], rel_axis=0,
                    knot_x=[0.5, 1.0, 5.0], knot_y=[0.5, 0.3, 0.058]),
                  A("c", "1", cr.LOG, -1.0, [1.5, 3.0]),
                  A("u", "um", cr.RATIONAL, 1.0, [0.0, 1.0, 100.0, inf], 0.1, 50.0)],
                 ["scale", "uprime", "resid"],
                 grid([3, 3, 2, 4], 3, lambda i, c: i[0] - i[1] + 0.5 * i[2] * i[3] + c),
                 [("command", "seed"), ("error.max_abs.scale", "1e-6"), ("range", "hp17")],
                 encodings=[cr.ENC_LOG, cr.ENC_IDENTITY, cr.ENC_LOG1M])
    s["conv-rel-f32.ctd"] = cr.CtdFile([t])
    s["three-tables.ctd"] = cr.CtdFile([s["g1-f64.ctd"].tables[0], s["renorm-f32.ctd"].tables[0],
                                       s["conv-rel-f32.ctd"].tables[0]])
    t = cr.Table("warps", cr.F64, [A("s", "1", cr.LOG1PSQ, 0.5, [0.0, 0.1, 1.0, 4.0]),
                                   A("q", "1", cr.NEGLOG, 1.0, [0.0, 0.9, 0.99, 0.999])],
                 ["v", "w"], grid([4, 4], 2, lambda i, c: i[0] * 0.25 - i[1] + c),
                 encodings=[cr.ENC_IDENTITY, cr.ENC_LOG])
    s["warps-6-7.ctd"] = cr.CtdFile([t])
    t = cr.Table("one", cr.F64, [A("x", "1", cr.LINEAR, 0.0, [1.0])], ["v"], [2.0])
    s["one-node.ctd"] = cr.CtdFile([t], minor=3)
    return s


def main(argv):
    out = argv[1] if len(argv) > 1 else os.path.join(ROOT, "tests/fuzz-corpus")
    os.makedirs(out, exist_ok=True)
    for name, f in seeds().items():
        data = cr.encode(f)
        cr.decode(data)
        with open(os.path.join(out, name), "wb") as fh:
            fh.write(data)
    print("make_corpus: wrote %d seeds to %s" % (len(seeds()), os.path.relpath(out, ROOT)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
