#!/usr/bin/python3
"""Figures of an excavator-tune campaign (docs/results.md, "Fair comparison").

usage: /usr/bin/python3 sim/tune/plot_tune.py DIR [FIGURE_DIR]

Reads DIR/results.json and DIR/series-<scenario>-<law>.csv (written by `excavator-tune --merge
DIR`) and writes into FIGURE_DIR (default DIR):
  tune_worst_case.png      worst-case max|e| per joint over the held-out scenarios, every law
  tune_errors_<s>.png      e(t) per joint, every law, on scenario s (payload-2, beyond-case-3)
  tune_parameters_<s>.png  slotine-li's estimated base parameters over time against the truth
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

JOINTS = ["boom", "stick", "bucket"]
PARAMETERS = ["J_boom", "J_stick", "J_bucket", "m_boom_c", "m_boom_s", "m_stick_c",
              "m_stick_s", "m_bucket_c", "m_bucket_s", "B_boom", "B_stick", "B_bucket"]


def read_series(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]} if rows else {}


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    directory = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else directory
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(directory, "results.json")) as f:
        results = json.load(f)
    laws = results["laws"]
    held_out = results["held_out"]

    # Worst case over the held-out scenarios every law completed, on the torque plant (as
    # results.md's table: the hydraulic scenario is reported on its own).
    compared = [s for s in held_out if s != "hydraulic"
                and all(law["scenarios"][s]["completed"] for law in laws)] or held_out
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for j, axis in enumerate(axes):
        names, values = [], []
        for law in laws:
            worst = max(law["scenarios"][s]["max_abs_error_rad"][j] for s in compared)
            names.append(law["name"])
            values.append(1e3 * worst)
        axis.bar(range(len(names)), values)
        axis.set_xticks(range(len(names)))
        axis.set_xticklabels(names, rotation=45, ha="right")
        axis.set_yscale("log")
        axis.set_title(f"{JOINTS[j]}: worst max|e| [mrad]")
        axis.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tune_worst_case.png"), dpi=110)
    plt.close(fig)

    for scenario in ("payload-2", "beyond-case-3"):
        series = {}
        for law in laws:
            path = os.path.join(directory, f"series-{scenario}-{law['name']}.csv")
            if os.path.exists(path):
                series[law["name"]] = read_series(path)
        if not series:
            continue
        fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
        for j, axis in enumerate(axes):
            for name, s in series.items():
                axis.plot(s["t_s"], [1e3 * v for v in s[f"e{j}_rad"]], label=name, lw=0.8)
            axis.set_ylabel(f"{JOINTS[j]} e [mrad]")
            axis.grid(True, alpha=0.3)
        axes[0].legend(ncol=3, fontsize=8)
        axes[-1].set_xlabel("t [s] (RUN)")
        fig.suptitle(f"{scenario}: tracking error")
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"tune_errors_{scenario}.png"), dpi=110)
        plt.close(fig)

        s = series.get("slotine-li")
        truth = results["true_base_parameters"].get(scenario)
        if s and truth and "adapted0" in s:
            fig, axes = plt.subplots(3, 4, figsize=(14, 8), sharex=True)
            for k, axis in enumerate(axes.flat):
                axis.plot(s["t_s"], s[f"adapted{k}"], lw=0.9, label="estimate")
                axis.axhline(truth[k], color="k", ls="--", lw=0.9, label="true")
                axis.set_title(PARAMETERS[k], fontsize=9)
                axis.grid(True, alpha=0.3)
            axes[0][0].legend(fontsize=8)
            fig.suptitle(f"{scenario}: slotine-li's base parameters against the true ones")
            fig.tight_layout()
            fig.savefig(os.path.join(out, f"tune_parameters_{scenario}.png"), dpi=110)
            plt.close(fig)


if __name__ == "__main__":
    main()
