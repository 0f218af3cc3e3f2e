#!/usr/bin/env python3
"""Plots and tables of the accuracy bench (bench_accuracy, docs/validation.md).

    plot_accuracy.py RESULTS_DIR IMAGES_DIR [--data SHARED_DATA_DIR]

For each case CSV with error columns (named err_*) it writes IMAGES_DIR/accuracy_<case>.png:
error against CPU seconds of the run (one thread), log-log, one panel per error column, one
series per option set, each point labelled with its resolution. It prints Markdown to stdout:
per case the table of runs, the Pareto front (runs no other run beats in both cost and error),
the best option set per unit time, whether the defaults sit on the front, and the observed
convergence order of each option set (least-squares slope of log error against log spacing).
Needs only python3 and python3-matplotlib (Debian packages).
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CASES = ["dam_break_2d", "hydrostatic_2d", "taylor_green_2d", "poiseuille_2d", "dam_break_3d"]
TITLES = {
    "dam_break_2d": "2D dam break vs Martin & Moyce 1952",
    "hydrostatic_2d": "2D hydrostatic tank, pressure profile after 1.5 s",
    "taylor_green_2d": "Taylor-Green vortex, Re = 100",
    "poiseuille_2d": "Poiseuille flow (Morris et al. 1997)",
    "dam_break_3d": "3D dam break vs Martin & Moyce 1952",
}
LABELS = {
    "err_front_rms": "RMS error of surge front Z = x/a (time-shifted data)",
    "err_height_rms": "RMS error of column height H = h/2a (time-shifted data)",
    "err_pressure_max": "max pressure-bin error / (rho0 g H)",
    "err_pressure_rms": "RMS pressure-bin error / (rho0 g H)",
    "err_front_max": "max error of surge front Z",
    "err_height_max": "max error of column height H",
}


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def value(row, key):
    try:
        v = float(row[key])
    except (KeyError, ValueError):
        return math.nan
    return v


def ok(row):
    return row.get("status", "ok") == "ok"


def pareto(rows, err):
    """Runs not dominated in (cpu_s, err): no other run is both cheaper and more accurate."""
    pts = [r for r in rows if ok(r) and value(r, err) > 0 and value(r, "cpu_s") > 0]
    pts.sort(key=lambda r: (value(r, "cpu_s"), value(r, err)))
    front, best = [], math.inf
    for r in pts:
        if value(r, err) < best:
            front.append(r)
            best = value(r, err)
    return front


def order(rows, err):
    """Least-squares slope of log(err) against log(spacing): the observed convergence order."""
    pts = [(math.log(value(r, "spacing")), math.log(value(r, err)))
           for r in rows if ok(r) and value(r, err) > 0]
    if len(pts) < 2:
        return math.nan
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else math.nan


def fmt(v, digits=3):
    if isinstance(v, str):
        return v
    if math.isnan(v):
        return "-"
    return f"{v:.{digits}g}"


def plot_case(case, rows, errs, out):
    options = list(dict.fromkeys(r["options"] for r in rows))
    ncol = min(2, len(errs))
    nrow = (len(errs) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.2 * ncol, 4.6 * nrow), squeeze=False)
    markers = "os^vD<>pPX*h"
    for k, err in enumerate(errs):
        ax = axes[k // ncol][k % ncol]
        for i, o in enumerate(options):
            pts = [r for r in rows if r["options"] == o and ok(r) and value(r, err) > 0]
            pts.sort(key=lambda r: value(r, "cpu_s"))
            if not pts:
                continue
            xs = [max(value(r, "cpu_s"), 1e-3) for r in pts]
            ys = [value(r, err) for r in pts]
            style = dict(marker=markers[i % len(markers)], label=o)
            if o == "default":
                style.update(color="black", linewidth=2.2, markersize=7, zorder=5)
            ax.plot(xs, ys, **style)
            for x, y, r in zip(xs, ys, pts):
                ax.annotate(fmt(value(r, "resolution")), (x, y), textcoords="offset points",
                            xytext=(3, 3), fontsize=7)
        front = pareto(rows, err)
        if front:
            ax.plot([max(value(r, "cpu_s"), 1e-3) for r in front], [value(r, err) for r in front],
                    color="grey", linestyle=":", linewidth=1, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("run time (CPU s, 1 thread)")
        ax.set_ylabel(LABELS.get(err, err))
        ax.grid(True, which="both", alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, ncol=2)
    for k in range(len(errs), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    fig.suptitle(TITLES.get(case, case) + " (labels: resolution)")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_dam_curves(curves, data_dir, out):
    rows = read(curves)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4))
    for res in dict.fromkeys(r["resolution"] for r in rows):
        pts = [r for r in rows if r["resolution"] == res]
        tau = [value(r, "tau") for r in pts]
        a1.plot([t * math.sqrt(2) for t in tau], [value(r, "Z") for r in pts],
                label=f"default, a/dp = {res}")
        a2.plot(tau, [value(r, "H") for r in pts], label=f"default, a/dp = {res}")
    if data_dir:
        for ax, name, col in ((a1, "front", ("T", "Z")), (a2, "height", ("tau", "H"))):
            path = os.path.join(data_dir, f"martin_moyce_1952_{name}_n2_2.csv")
            with open(path) as f:
                lines = [line for line in f if not line.startswith("#")]
            data = list(csv.DictReader(lines))
            ax.plot([float(d[col[0]]) for d in data], [float(d[col[1]]) for d in data], "ko",
                    label="Martin & Moyce 1952")
    a1.set_xlabel("T = t sqrt(2g/a)")
    a1.set_ylabel("Z = x/a (surge front)")
    a2.set_xlabel("tau = t sqrt(g/a)")
    a2.set_ylabel("H = h/2a (column height at the wall)")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    a1.set_xlim(0, 3.5)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def table(rows, columns):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        cells = []
        for c in columns:
            v = r.get(c, "")
            try:
                cells.append(fmt(float(v)))
            except ValueError:
                cells.append(v if len(v) < 40 else v[:37] + "...")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summarize(case, rows, errs):
    print(f"### {case}\n")
    base = ["options", "resolution", "particles", "steps", "cpu_s"]
    extra = [c for c in rows[0].keys() if c not in base and c not in ("spacing", "wall_s")]
    print(table(rows, base + extra) + "\n")
    options = list(dict.fromkeys(r["options"] for r in rows))
    for err in errs:
        front = pareto(rows, err)
        names = ", ".join(f"{r['options']}@{fmt(value(r, 'resolution'))}" for r in front)
        print(f"- `{err}`: Pareto front (cheapest first): {names}.")
        counts = {}
        for r in front:
            counts[r["options"]] = counts.get(r["options"], 0) + 1
        best = max(counts, key=counts.get) if counts else "-"
        on = [fmt(value(r, "resolution")) for r in front if r["options"] == "default"]
        print(f"  Best per unit time (most points on the front): **{best}**; defaults on the "
              f"front at resolution {', '.join(on) if on else 'none'}.")
        orders = ", ".join(f"{o} {fmt(order([r for r in rows if r['options'] == o], err), 2)}"
                           for o in options)
        print(f"  Observed order (error ~ dp^p): {orders}.")
    print()


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    data_dir = None
    if "--data" in sys.argv:
        data_dir = sys.argv[sys.argv.index("--data") + 1]
        args.remove(data_dir)
    if len(args) != 2:
        print(__doc__)
        return 2
    results, images = args
    os.makedirs(images, exist_ok=True)
    for case in CASES:
        path = os.path.join(results, case + ".csv")
        if not os.path.exists(path):
            continue
        rows = read(path)
        errs = [c for c in rows[0].keys() if c.startswith("err_")]
        if not rows or not errs:
            continue
        plot_case(case, rows, errs, os.path.join(images, f"accuracy_{case}.png"))
        summarize(case, rows, errs)
    curves = os.path.join(results, "dam_break_2d_curves.csv")
    if os.path.exists(curves):
        plot_dam_curves(curves, data_dir, os.path.join(images, "accuracy_dam_break_2d_curves.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
