#!/usr/bin/env python3
"""Plots Sluice probe time series: one PNG beside each CSV listed in a probes.json index.

Usage: plot_probes.py DIR/probes/probes.json

sluice runs this itself at the end of a run (the script is compiled into the binary); run it by
hand to redraw the plots, e.g. after editing a reference. A probe with a "reference" entry gets
that CSV overlaid as points: time = time_scale * T + time_offset, value = value_scale * V +
value_offset, drawn on the panel of the probe column it names. Needs python3 and matplotlib.
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")  # headless: no display needed
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    """Header and float rows of a CSV; lines starting with '#' are comments."""
    with open(path, newline="") as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    rows = list(csv.reader(lines))
    header = [c.strip() for c in rows[0]]
    data = [[float(c) for c in row] for row in rows[1:]]
    return header, data


def column(header, data, name):
    i = header.index(name)
    return [row[i] for row in data]


def plot_probe(folder, probe):
    header, data = read_csv(os.path.join(folder, probe["csv"]))
    time = column(header, data, "time")
    panels = probe["panels"]
    units = probe["units"]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                             figsize=(7.0, 2.2 + 2.0 * len(panels)))
    for ax, names in zip(axes[:, 0], panels):
        for name in names:
            values = column(header, data, name)
            ax.plot(time, values, label=name, linewidth=1.2)
        ref = probe.get("reference")
        if ref and ref["column"] in names:
            rh, rd = read_csv(ref["file"])
            tcol = ref["time_column"] or rh[0]
            vcol = ref["value_column"] or rh[1]
            rt = [ref["time_scale"] * t + ref["time_offset"] for t in column(rh, rd, tcol)]
            rv = [ref["value_scale"] * v + ref["value_offset"] for v in column(rh, rd, vcol)]
            ax.plot(rt, rv, "o", markersize=4, fillstyle="none", color="black",
                    label=ref["label"])
        unit = units.get(names[0], "")
        ax.set_ylabel(", ".join(names) + (" [" + unit + "]" if unit and unit != "-" else ""))
        ax.grid(True, alpha=0.3)
        if len(names) > 1 or (ref and ref["column"] in names):
            ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    if time:
        axes[-1, 0].set_xlim(min(time), max(time) if max(time) > min(time) else min(time) + 1)
    fig.suptitle("%s probe '%s' (%g samples/s)" % (probe["kind"], probe["name"], probe["rate"]))
    fig.tight_layout()
    out = os.path.join(folder, probe["png"])
    tmp = os.path.join(folder, "." + probe["png"] + ".tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, out)  # atomic: a PNG that exists is complete


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_probes.py DIR/probes/probes.json")
    index_path = sys.argv[1]
    folder = os.path.dirname(os.path.abspath(index_path))
    with open(index_path) as f:
        index = json.load(f)
    for probe in index["probes"]:
        plot_probe(folder, probe)
    return 0


if __name__ == "__main__":
    sys.exit(main())
