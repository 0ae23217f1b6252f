#!/usr/bin/python3
"""Figures of an excavator-sim output folder, in the style of the paper's Figs. 2-4.

usage: /usr/bin/python3 sim/lockstep/plot_results.py OUT [FIGURE_DIR]

Reads OUT/results.json and OUT/case<N>_<controller>.csv and writes into FIGURE_DIR (default OUT):
  case<N>_tracking.png  theta_d against theta per joint, adaptive and PD side by side
  case<N>_error.png     tracking error e = theta - theta_d per joint, every controller
  case<N>_torque.png    actuator torque per joint, every controller, with the limits
  summary_max_error.png max |e| after the first cycle per case, controller and joint (log)
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

JOINTS = ("boom", "stick", "bucket")
LIMITS_NM = (5.0e5, 2.5e5, 8.0e4)
ORDER = ("adaptive-paper", "adaptive", "pd", "pd-paper", "computed-torque")
COLOURS = {"adaptive-paper": "tab:orange", "adaptive": "tab:blue", "pd": "tab:red",
           "pd-paper": "tab:purple", "computed-torque": "tab:gray"}


def read_series(path):
    with open(path, newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        columns = {name: [] for name in header}
        for row in reader:
            for name, value in zip(header, row):
                columns[name].append(float(value))
    return columns


def tracking_figure(case, series, columns, path):
    fig, axes = plt.subplots(3, len(columns), figsize=(5.5 * len(columns), 8), sharex=True,
                             squeeze=False)
    for col, controller in enumerate(columns):
        data = series[controller]
        for row, joint in enumerate(JOINTS):
            ax = axes[row][col]
            ax.plot(data["t_s"], data["theta_d_%s_rad" % joint], "k--", lw=1.2, label="desired")
            ax.plot(data["t_s"], data["theta_%s_rad" % joint], color=COLOURS[controller], lw=1.0,
                    label=controller)
            ax.set_ylabel("%s angle [rad]" % joint)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title("case %d: %s" % (case, controller))
                ax.legend(loc="best", fontsize=8)
        axes[2][col].set_xlabel("time since RUN [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def per_joint_figure(case, series, quantity, ylabel, path, limits=None, scale=1.0):
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for row, joint in enumerate(JOINTS):
        ax = axes[row]
        for controller in ORDER:
            if controller not in series:
                continue
            data = series[controller]
            values = [v * scale for v in data["%s_%s_%s" % (quantity, joint, "rad" if quantity == "e" else "Nm")]]
            ax.plot(data["t_s"], values, color=COLOURS[controller], lw=0.8, label=controller)
        if limits is not None:
            for sign in (1, -1):
                ax.axhline(sign * limits[row] * scale, color="k", ls=":", lw=0.8)
        ax.set_ylabel("%s %s" % (joint, ylabel))
        ax.grid(True, alpha=0.3)
    axes[0].set_title("case %d" % case)
    axes[0].legend(loc="best", fontsize=8, ncol=3)
    axes[2].set_xlabel("time since RUN [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary_figure(runs, path):
    cases = sorted({run["case"] for run in runs})
    controllers = [c for c in ORDER if any(run["controller"] == c for run in runs)]
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 4.5), sharey=True,
                             squeeze=False)
    width = 0.8 / max(len(controllers), 1)
    for col, case in enumerate(cases):
        ax = axes[0][col]
        for k, controller in enumerate(controllers):
            for run in runs:
                if run["case"] == case and run["controller"] == controller:
                    xs = [j + (k - (len(controllers) - 1) / 2) * width for j in range(3)]
                    ax.bar(xs, run["max_abs_error_rad"], width, color=COLOURS[controller],
                           label=controller if col == 0 else None)
        ax.axhline(0.005, color="k", ls=":", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks(range(3))
        ax.set_xticklabels(JOINTS)
        ax.set_title("case %d: max |e| after the first cycle" % case)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0][0].set_ylabel("max |e| [rad] (dotted: 0.005)")
    fig.legend(loc="lower center", ncol=len(controllers), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) >= 2 else 2
    out = argv[1]
    figures = argv[2] if len(argv) > 2 else out
    os.makedirs(figures, exist_ok=True)
    with open(os.path.join(out, "results.json")) as handle:
        runs = json.load(handle)["runs"]
    written = []
    for case in sorted({run["case"] for run in runs}):
        series = {}
        for run in runs:
            if run["case"] != case:
                continue
            path = os.path.join(out, "case%d_%s.csv" % (case, run["controller"]))
            if os.path.exists(path):
                series[run["controller"]] = read_series(path)
        if not series:
            continue
        adaptive = next((c for c in ("adaptive", "adaptive-paper")
                         if c in series), None)
        columns = [c for c in (adaptive, "pd") if c in series] or list(series)[:1]
        targets = [
            ("case%d_tracking.png" % case,
             lambda p, s=series, c=columns, n=case: tracking_figure(n, s, c, p)),
            ("case%d_error.png" % case,
             lambda p, s=series, n=case: per_joint_figure(n, s, "e", "e [mrad]", p, scale=1e3)),
            ("case%d_torque.png" % case,
             lambda p, s=series, n=case: per_joint_figure(n, s, "tau", "torque [kN m]", p,
                                                         limits=LIMITS_NM, scale=1e-3)),
        ]
        for name, draw in targets:
            path = os.path.join(figures, name)
            draw(path)
            written.append(path)
    path = os.path.join(figures, "summary_max_error.png")
    summary_figure(runs, path)
    written.append(path)
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
