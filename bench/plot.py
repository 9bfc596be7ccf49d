"""Draws the benchmark figures of docs/ from the text results of bench/run.sh.

  docs/bench_time_vs_error.png  generation wall time against achieved error, per table;
                                every range preset, node-count sweep and --tol target,
                                1 and 2 threads, with scipy's extrapolated time for the
                                HP17 grid (bench/baseline_scipy.py) as a vertical line
  docs/bench_size_vs_error.png  encoded table size against interpolation error, per table
                                and range, f64 and f32

Usage: /usr/bin/python3 bench/plot.py [RESULTS_DIR]   (default bench/results)
Reads RESULTS_DIR/bench_gen.txt ("gen ..." lines), RESULTS_DIR/baseline_scipy.txt
("baseline ..." lines) and RESULTS_DIR/machine.txt; a missing file just leaves its
part of the figure out.  The machine and the command go into each figure's footer.
"""

import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TABLES = ["g1", "renorm", "conv"]
RANGE_STYLE = {"compact": ("tab:blue", "o"), "default": ("tab:orange", "s"),
               "hp17": ("tab:green", "^")}


def read_lines(path, prefix):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [ln.split() for ln in f if ln.startswith(prefix + " ")]


def fnum(s):
    try:
        return float(s)
    except ValueError:
        return float("nan")


def parse_gen(path):
    rows = []
    for w in read_lines(path, "gen"):
        if len(w) < 14:
            continue
        rows.append(dict(table=w[1], range=w[2], method=w[3], knob=w[4], value=fnum(w[5]),
                         threads=int(w[6]), dtype=w[7], seconds=fnum(w[8]),
                         values=int(w[9]), bytes=int(w[10]), meta_err=fnum(w[11]),
                         check_err=fnum(w[12]), same=w[13],
                         cpu=fnum(w[14]) if len(w) > 14 else float("nan")))
    return rows


def err_of(r):
    """The independent check where it exists, else the generator's own figure."""
    e = r["check_err"]
    return e if math.isfinite(e) and e > 0 else r["meta_err"]


def footer(fig, res):
    info = {}
    mpath = os.path.join(res, "machine.txt")
    if os.path.exists(mpath):
        with open(mpath) as f:
            for ln in f:
                if ":" in ln:
                    k, v = ln.split(":", 1)
                    info[k.strip()] = v.strip()
    txt = (f"{info.get('host cpu', '?')}, nproc {info.get('nproc', '?')}, "
           f"{info.get('date', '?')}, load at start {info.get('load', '?').split(' (')[0]}; "
           f"made by `make bench` (bench/run.sh -> bench/bench_gen, bench/baseline_scipy.py, "
           f"bench/plot.py)")
    fig.text(0.01, 0.005, txt, fontsize=7, color="0.35")


def plot_time(rows, base, res, out):
    fig, axs = plt.subplots(1, 3, figsize=(15, 5))
    for ax, tab in zip(axs, TABLES):
        sub = [r for r in rows if r["table"] == tab and r["dtype"] == "f64"]
        for r in sub:
            e = err_of(r)
            if not (math.isfinite(e) and e > 0 and r["seconds"] > 0):
                continue
            col, mk = RANGE_STYLE.get(r["range"], ("k", "x"))
            face = col if r["threads"] == 2 else "none"
            if r["method"] == "hp17":
                mk = "D"
            ax.scatter(r["seconds"], e, marker=mk, facecolors=face, edgecolors=col, s=40)
            if r["knob"] != "preset":
                ax.annotate(f"{r['knob']} {r['value']:g}", (r["seconds"], e), fontsize=6,
                            xytext=(3, 3), textcoords="offset points", color="0.3")
        for b in base:
            if b[1] == tab:
                ax.axvline(float(b[5]), color="tab:red", ls="--", lw=1)
                ax.text(float(b[5]), 0.97, " scipy quad\n (HP17 grid,\n extrapolated)",
                        color="tab:red", fontsize=7, va="top",
                        transform=ax.get_xaxis_transform())
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{tab}")
        ax.set_xlabel("generation wall time [s]")
        ax.set_ylabel("max interpolation error" + (" (scale: relative)" if tab == "conv"
                                                   else " (absolute)"))
        ax.grid(True, which="both", alpha=0.3)
    handles = [plt.Line2D([], [], ls="", marker=m, color=c, label=k)
               for k, (c, m) in RANGE_STYLE.items()]
    handles += [plt.Line2D([], [], ls="", marker="o", mfc="none", color="k",
                           label="1 thread (hollow)"),
                plt.Line2D([], [], ls="", marker="o", color="k", label="2 threads (filled)"),
                plt.Line2D([], [], ls="", marker="D", color="k", label="conv method hp17")]
    fig.legend(handles=handles, loc="upper center", ncol=6, fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 0.93))
    footer(fig, res)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_size(rows, res, out):
    fig, axs = plt.subplots(1, 3, figsize=(15, 5))
    for ax, tab in zip(axs, TABLES):
        sub = [r for r in rows if r["table"] == tab and r["threads"] == 2]
        for rng in RANGE_STYLE:
            for dt, ls in (("f64", "-"), ("f32", ":")):
                pts = sorted((r["bytes"], err_of(r)) for r in sub
                             if r["range"] == rng and r["dtype"] == dt and
                             r["knob"] in ("preset", "nodes", "n_axis") and
                             r["method"] != "hp17" and
                             math.isfinite(err_of(r)) and err_of(r) > 0)
                if not pts:
                    continue
                col, mk = RANGE_STYLE[rng]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], ls=ls, marker=mk, color=col,
                        label=f"{rng} {dt}")
        if tab == "renorm":
            ax.axvline(8.9e6, color="tab:red", ls="--", lw=1)
            ax.text(8.9e6, 0.03, " HP17 text header\n 8.9 MB (quoted)", color="tab:red",
                    fontsize=7, transform=ax.get_xaxis_transform())
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(tab)
        ax.set_xlabel("encoded table size [bytes]")
        ax.set_ylabel("max interpolation error")
        ax.grid(True, which="both", alpha=0.3)
        if ax.has_data():
            ax.legend(fontsize=7)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    footer(fig, res)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def fmt_e(x):
    return f"{x:.2e}" if math.isfinite(x) else "-"


def markdown(rows, base):
    """The tables docs/performance.md and docs/accuracy.md quote, printed to stdout
    (so bench/results/plot.txt holds them verbatim)."""
    print("\n## generation: presets (and conv on small grids), from bench_gen.txt\n")
    print("| table | range | method | knob | threads | dtype | wall s | CPU s | values | bytes "
          "| recorded err | check err | 1 vs 2 threads |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["knob"] not in ("preset", "n_axis"):
            continue
        knob = "preset" if r["knob"] == "preset" else f"{int(r['value'])} nodes/axis"
        print(f"| {r['table']} | {r['range']} | {r['method']} | {knob} | {r['threads']} | "
              f"{r['dtype']} | {r['seconds']:.3f} | {r['cpu']:.3f} | {r['values']} | "
              f"{r['bytes']} | {fmt_e(r['meta_err'])} | {fmt_e(r['check_err'])} | "
              f"{r['same']} |")
    print("\n## generation: sweeps (2 threads, f64)\n")
    print("| table | range | knob | value | wall s | CPU s | values | bytes | recorded err "
          "| check err |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["knob"] in ("nodes", "tol"):
            print(f"| {r['table']} | {r['range']} | {r['knob']} | {r['value']:g} | "
                  f"{r['seconds']:.3f} | {r['cpu']:.3f} | {r['values']} | {r['bytes']} | "
                  f"{fmt_e(r['meta_err'])} | {fmt_e(r['check_err'])} |")
    if base:
        print("\n## scipy baseline, from baseline_scipy.txt\n")
        print("| table | values sampled | s per value (mean) | grid values | extrapolated s "
              "| max rel. diff vs ctd |")
        print("|---|---|---|---|---|---|")
        for b in base:
            print(f"| {b[1]} | {b[2]} | {float(b[3]):.3e} | {b[4]} | {float(b[5]):.0f} | "
                  f"{b[6]} |")


def main():
    res = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "results")
    rows = parse_gen(os.path.join(res, "bench_gen.txt"))
    base = read_lines(os.path.join(res, "baseline_scipy.txt"), "baseline")
    docs = os.path.join(ROOT, "docs")
    os.makedirs(docs, exist_ok=True)
    # A quick run draws next to its results, never over the recorded figures.
    outdir = docs if os.path.abspath(res) == os.path.join(HERE, "results") else res
    if not rows:
        print(f"plot.py: no 'gen' lines in {res}/bench_gen.txt, nothing to draw")
        return 0
    t = os.path.join(outdir, "bench_time_vs_error.png")
    s = os.path.join(outdir, "bench_size_vs_error.png")
    plot_time(rows, base, res, t)
    plot_size(rows, res, s)
    print(f"wrote {t}\nwrote {s}")
    markdown(rows, base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
