#!/usr/bin/python3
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
    "err_speed_t1": "relative error of max |u| at t = 1",
    "err_speed_t2": "relative error of max |u| at t = 2",
    "err_rms_t2": "RMS velocity error / exact max |u| at t = 2",
    "err_profile_l2": "L2 error of u(y) / u_max, no-slip at the plates",
    "err_profile_l2_layer": "L2 error of u(y) / u_max, no-slip at the first boundary layer",
}
# The candidates for the defaults (bench/accuracy/cases.h, candidateOptionSets) and the sets the
# stress cases also run: drawn bold in the plots, compared with the defaults in the table.
CANDIDATES = ["symplectic_cfl_0.2", "symplectic_cfl_0.3", "beeman_cfl_0.5",
              "beeman_cfl_0.4_delta_0.1", "symplectic_cfl_0.3_delta_0.1"]
# Stress bounds (docs/validation.md, "Stability stress tests"): still tank, CFL margin.
STILL_KE, STILL_DENSITY, CFL_MARGIN = 1e-4, 0.02, 2.0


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


# Integrator, CFL and delta of the option sets the stress cases screen (bench/accuracy/cases.h).
SCHEMES = {"default": ("beeman", 0.4, 0.0), "verlet": ("verlet", 0.2, 0.0),
           "predictor_corrector": ("predictor_corrector", 0.2, 0.0),
           "beeman": ("beeman", 0.2, 0.0), "delta_0.1": ("symplectic", 0.2, 0.1),
           "symplectic_cfl_0.2": ("symplectic", 0.2, 0.0),
           "symplectic_cfl_0.3": ("symplectic", 0.3, 0.0),
           "beeman_cfl_0.5": ("beeman", 0.5, 0.0),
           "beeman_cfl_0.4_delta_0.1": ("beeman", 0.4, 0.1),
           "symplectic_cfl_0.3_delta_0.1": ("symplectic", 0.3, 0.1)}
# Relative cost of a step, per particle: force evaluations per step (Verlet 1, the others 2)
# times 1.04 with delta-SPH (docs/validation.md, session-2 measurement of its cost per step).
DELTA_STEP_COST = 1.04
# Two runs closer than this (relative) in cost or in error are not told apart.
FRONT_TOLERANCE = 0.02


def work(r):
    """Deterministic cost of a run of a screened set: fluid particles x steps x evaluations per
    step (x DELTA_STEP_COST with delta-SPH). CPU seconds under load vary by up to 1.7x for
    identical work; this does not."""
    integ, _, delta = SCHEMES[r["options"]]
    evals = 1.0 if integ == "verlet" else 2.0
    return (value(r, "particles") * value(r, "steps") * evals
            * (DELTA_STEP_COST if delta > 0 else 1.0))


def work_front(rows, err):
    """Runs of the screened sets that no other is both cheaper in work and more accurate by
    more than FRONT_TOLERANCE; and for the runs off it, the run that dominates them most."""
    pts = [r for r in rows if r["options"] in SCHEMES and ok(r) and value(r, err) > 0]
    on, off = [], []
    for r in pts:
        worst = None
        for q in pts:
            if (work(q) < (1 - FRONT_TOLERANCE) * work(r)
                    and value(q, err) < (1 - FRONT_TOLERANCE) * value(r, err)):
                if worst is None or value(q, err) < value(worst, err):
                    worst = q
        (on if worst is None else off).append((r, worst))
    return on, off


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


def plot_case(case, rows, errs, out, passing=None):
    options = list(dict.fromkeys(r["options"] for r in rows))
    ncol = min(2, len(errs))
    nrow = (len(errs) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.8 * ncol, 5.0 * nrow), squeeze=False)
    markers = "os^vD<>pPX*h"
    colors = plt.get_cmap("tab20").colors
    for k, err in enumerate(errs):
        ax = axes[k // ncol][k % ncol]
        for i, o in enumerate(options):
            pts = [r for r in rows if r["options"] == o and ok(r) and value(r, err) > 0]
            pts.sort(key=lambda r: value(r, "cpu_s"))
            if not pts:
                continue
            xs = [max(value(r, "cpu_s"), 1e-3) for r in pts]
            ys = [value(r, err) for r in pts]
            style = dict(marker=markers[i % len(markers)], label=o,
                         color=colors[(2 * i + i // 10) % len(colors)], linewidth=0.9,
                         markersize=4)
            if o in CANDIDATES:
                style.update(linewidth=1.8, markersize=6, linestyle="--")
            if o == "default":
                style.update(color="black", linewidth=2.4, markersize=7, zorder=5)
            ax.plot(xs, ys, **style)
            for x, y, r in zip(xs, ys, pts):
                ax.annotate(fmt(value(r, "resolution")), (x, y), textcoords="offset points",
                            xytext=(3, 3), fontsize=7)
        front = pareto(rows, err)
        if front:
            ax.plot([max(value(r, "cpu_s"), 1e-3) for r in front], [value(r, err) for r in front],
                    color="grey", linestyle=":", linewidth=1, label="Pareto front")
        if passing is not None:
            front = pareto([r for r in rows if r["options"] in passing], err)
            if front:
                ax.plot([max(value(r, "cpu_s"), 1e-3) for r in front],
                        [value(r, err) for r in front], color="red", linestyle=":",
                        linewidth=1.2, label="front of the stress-passing sets")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("run time (CPU s, 1 thread)")
        label = LABELS.get(err, err)
        if case == "dam_break_3d":  # the 3D errors are against the data as published
            label = label.replace("time-shifted data", "as published")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        if k == 0:
            ax.legend(fontsize=6, ncol=2)
    for k in range(len(errs), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    fig.suptitle(TITLES.get(case, case) + " (labels: resolution)")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_dam_curves(curves, data_dir, out):
    rows = read(curves)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4))
    for key in dict.fromkeys((r["options"], r["resolution"]) for r in rows):
        pts = [r for r in rows if (r["options"], r["resolution"]) == key]
        tau = [value(r, "tau") for r in pts]
        a1.plot([t * math.sqrt(2) for t in tau], [value(r, "Z") for r in pts],
                label=f"{key[0]}, a/dp = {key[1]}")
        a2.plot(tau, [value(r, "H") for r in pts], label=f"{key[0]}, a/dp = {key[1]}")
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
    a1.set_ylim(0.9, 5.0)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def self_convergence(curves):
    """Three-grid observed order per option set of the curves file, independent of the
    experiment: with e(r1, r2) the RMS over the common sample times of the difference of two
    resolutions' curves, p = log2(e(10, 20) / e(20, 40)) for the front Z and the height H."""
    rows = read(curves)
    for options in dict.fromkeys(r["options"] for r in rows):
        series = {}
        for r in rows:
            if r["options"] == options:
                series.setdefault(value(r, "resolution"), {})[round(value(r, "t_s"), 6)] = (
                    value(r, "Z"), value(r, "H"))
        res = sorted(series)
        if len(res) < 3:
            continue

        def diff(a, b, k):
            common = sorted(set(series[a]) & set(series[b]))
            return math.sqrt(sum((series[a][t][k] - series[b][t][k]) ** 2 for t in common)
                             / len(common))
        print(f"Self-convergence of `{options}` (three grids, no reference data):\n")
        for k, name in ((0, "front Z"), (1, "height H")):
            e1, e2 = diff(res[0], res[1], k), diff(res[1], res[2], k)
            ratio = res[1] / res[0]
            p = math.log(e1 / e2) / math.log(ratio) if e1 > 0 and e2 > 0 else math.nan
            print(f"- {name}: RMS difference a/dp {fmt(res[0])} vs {fmt(res[1])}: {fmt(e1)}, "
                  f"{fmt(res[1])} vs {fmt(res[2])}: {fmt(e2)}; observed order {fmt(p, 2)}")
        print()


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


def stress_screen(results):
    """Per option set, the stress checks it was run through and whether it passed each: still
    tank (100k steps: KE, density, no escape), impact (every run completes, nothing through a
    wall or into the obstacle, every particle accounted for), CFL margin (the largest stable
    Courant number of its integrator and density treatment at least CFL_MARGIN times its own)
    and perturbed start (every perturbed front RMS within one spacing, 0.1 a at a/dp = 10, of
    the unperturbed run of the same set). Returns {options: {check: (passed, detail)}}."""
    screen = {}
    path = os.path.join(results, "still_tank.csv")
    if os.path.exists(path):
        for r in read(path):
            ke, dens = value(r, "max_kinetic_ratio"), value(r, "max_density_error")
            passed = (ok(r) and ke < STILL_KE and dens < STILL_DENSITY
                      and r["crossed"] == "0" and r["removed"] == "0")
            screen.setdefault(r["options"], {})["still tank"] = (
                passed, f"KE {fmt(ke, 2)}, density {fmt(100 * dens, 2)} %")
    path = os.path.join(results, "impact.csv")
    if os.path.exists(path):
        by = {}
        for r in read(path):
            by.setdefault(r["options"], []).append(r)
        for o, rs in by.items():
            passed = all(ok(r) and r["crossed"] == "0" and r.get("into_obstacle", "0") == "0"
                         and r["unaccounted"] == "0" for r in rs)
            worst = max(value(r, "max_density_dev") for r in rs)
            screen.setdefault(o, {})["impact"] = (
                passed, f"{len(rs)} runs, max density dev {fmt(100 * worst, 2)} %")
    def limits(name):
        """Largest stable CFL per (integrator, delta) of a sweep: the last stable value below
        the first unstable one (sweeps ascend and stop after two failures)."""
        path = os.path.join(results, name)
        limit, broken = {}, set()
        if not os.path.exists(path):
            return limit
        for r in read(path):
            key = (r["integrator"], value(r, "delta"))
            limit.setdefault(key, 0.0)
            if r["stable"] == "1" and key not in broken:
                limit[key] = value(r, "cfl")
            elif r["stable"] != "1":
                broken.add(key)
        return limit

    dam, still = limits("cfl_sweep.csv"), limits("still_tank_cfl.csv")
    if dam:
        sets = SCHEMES
        for o, (integ, cfl, delta) in sets.items():
            if (integ, delta) not in dam:
                continue
            lim = dam[(integ, delta)]
            detail = f"dam break to {fmt(lim)}"
            if (integ, delta) in still:
                lim = min(lim, still[(integ, delta)])
                detail += f", still tank to {fmt(still[(integ, delta)])}"
            screen.setdefault(o, {})["CFL margin"] = (
                lim >= CFL_MARGIN * cfl - 1e-9, f"{detail}: {fmt(lim / cfl, 2)}x")
    path = os.path.join(results, "perturbed.csv")
    if os.path.exists(path):
        by = {}
        for r in read(path):
            if "options" in r:
                by.setdefault(r["options"], []).append(r)
        for o, rs in by.items():
            base = [r for r in rs if r["seed"] == "0" and value(r, "resolution") == 10]
            pert = [r for r in rs if r["seed"] != "0" and value(r, "resolution") == 10]
            if not base or not pert:
                continue
            b = value(base[0], "err_front_rms")
            dev = max(abs(value(r, "err_front_rms") - b) for r in pert)
            passed = all(ok(r) for r in rs) and dev <= 0.1
            screen.setdefault(o, {})["perturbed"] = (passed, f"front RMS within {fmt(dev, 2)}")
    return screen


def passing_sets(screen):
    """Option sets that passed every stress check they were run through, among them at least
    the CFL margin and the long still tank (the checks every set of the screen runs; the impact
    and the perturbed start run for the defaults and the closest candidates only)."""
    return {o for o, v in screen.items()
            if {"CFL margin", "still tank"} <= set(v) and all(p for p, _ in v.values())}


def print_screen(screen):
    checks = ["CFL margin", "still tank", "impact", "perturbed"]
    print("### Stress screening of the option sets\n")
    print("| options | " + " | ".join(checks) + " | passes all |")
    print("|---|" + "---|" * (len(checks) + 1))
    passing = passing_sets(screen)
    for o in screen:
        cells = []
        for c in checks:
            if c in screen[o]:
                p, d = screen[o][c]
                cells.append(("pass" if p else "**fail**") + f" ({d})")
            else:
                cells.append("not run")
        print(f"| {o} | " + " | ".join(cells) + f" | {'yes' if o in passing else 'no'} |")
    print()


def defaults_table(all_rows):
    """Per case, error measure and option set among the default and the candidates: the CPU
    time and the error against the defaults' at the same resolution (geometric means over the
    resolutions both ran)."""
    sets = ["default"] + CANDIDATES + ["verlet", "beeman", "delta_0.1"]
    print("### The candidates against the defaults\n")
    print("Ratios to the defaults at the same resolution, geometric mean over the resolutions "
          "both ran (below 1: cheaper, or more accurate): CPU seconds / steps / error. Steps "
          "are exact; CPU seconds on a loaded machine vary by up to 1.7x for identical work.\n")
    print("| case | error | " + " | ".join(f"{o}" for o in sets[1:]) + " |")
    print("|---|---|" + "---|" * (len(sets) - 1))
    for case, rows, errs in all_rows:
        base = {value(r, "resolution"): r for r in rows if r["options"] == "default" and ok(r)}
        for err in errs:
            cells = []
            for o in sets[1:]:
                lc, ls, le, n = 0.0, 0.0, 0.0, 0
                failed = False
                for r in rows:
                    if r["options"] != o:
                        continue
                    if not ok(r):
                        failed = True
                        continue
                    b = base.get(value(r, "resolution"))
                    if not b or value(r, err) <= 0 or value(b, err) <= 0:
                        continue
                    lc += math.log(value(r, "cpu_s") / value(b, "cpu_s"))
                    ls += math.log(value(r, "steps") / value(b, "steps"))
                    le += math.log(value(r, err) / value(b, err))
                    n += 1
                if n == 0:
                    cells.append("failed" if failed else "-")
                else:
                    cells.append(f"{math.exp(lc / n):.2f} / {math.exp(ls / n):.2f} / "
                                 f"{math.exp(le / n):.2f}"
                                 + (" (a run failed)" if failed else ""))
            print(f"| {case} | `{err}` | " + " | ".join(cells) + " |")
    print()


def summarize(case, rows, errs, passing=None):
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
        if passing is not None:
            sub = [r for r in rows if r["options"] in passing]
            on, off = work_front(sub, err)
            names = ", ".join(f"{r['options']}@{fmt(value(r, 'resolution'))}" for r, _ in on)
            dflt = [fmt(value(r, "resolution")) for r, _ in on if r["options"] == "default"]
            print(f"  Work front of the stress-passing sets (particle-steps x evaluations, "
                  f"{int(100 * FRONT_TOLERANCE)} % tolerance): {names}; defaults on it at "
                  f"resolution {', '.join(dflt) if dflt else 'none'}.")
            for r, q in off:
                if r["options"] == "default":
                    print(f"  Defaults@{fmt(value(r, 'resolution'))} dominated by "
                          f"{q['options']}@{fmt(value(q, 'resolution'))}: work "
                          f"{work(q) / work(r):.2f}x, error {value(q, err) / value(r, err):.2f}x.")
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
    screen = stress_screen(results)
    passing = passing_sets(screen) if screen else None
    if screen:
        print_screen(screen)
    all_rows = []
    for case in CASES:
        path = os.path.join(results, case + ".csv")
        if not os.path.exists(path):
            continue
        rows = read(path)
        errs = [c for c in rows[0].keys() if c.startswith("err_")]
        if not rows or not errs:
            continue
        all_rows.append((case, rows, errs))
        plot_case(case, rows, errs, os.path.join(images, f"accuracy_{case}.png"), passing)
        summarize(case, rows, errs, passing)
    defaults_table(all_rows)
    curves = os.path.join(results, "dam_break_2d_curves.csv")
    if os.path.exists(curves):
        self_convergence(curves)
        plot_dam_curves(curves, data_dir, os.path.join(images, "accuracy_dam_break_2d_curves.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
