#!/usr/bin/python3
"""Plot out/bench/jitter.json (tests/bench/timing/jitter.py): wake-up latency histograms of
excavator-fw and cyclictest from the same run, and the firmware's compute and sensor-to-actuator
histograms. Usage: plot_jitter.py JITTER.json OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def steps(ax, s, label, color):
    bins = s["bins_us"]
    n = s["count"]
    if not bins or n == 0:
        return
    xs = list(range(len(bins) + 1))
    ys = [c / n for c in bins] + [0.0]
    if s.get("overflow"):
        label += "  (%d beyond 2000 µs)" % s["overflow"]
    ax.step(xs, ys, where="post", label=label, color=color, linewidth=1.0)
    for key, style in (("p99_us", "--"), ("p999_us", ":")):
        if s.get(key) is not None:
            ax.axvline(s[key], color=color, linestyle=style, linewidth=0.8)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        d = json.load(f)
    m = d["machine"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7.5))
    ct, fw = d["cyclictest"]["wake_latency"], d["firmware"]["wake_latency"]
    steps(a, ct, "cyclictest  p50 %s  p99 %s  p99.9 %s  max %s µs" % (
        ct["p50_us"], ct["p99_us"], ct["p999_us"], ct["max_us"]), "tab:blue")
    steps(a, fw, "excavator-fw  p50 %s  p99 %s  p99.9 %s  max %.0f µs" % (
        fw["p50_us"], fw["p99_us"], fw["p999_us"], fw["max_us"] or 0), "tab:red")
    a.set_yscale("log")
    a.set_xscale("symlog", linthresh=100)
    a.set_xlim(0, 2000)
    a.set_xticks([0, 10, 20, 50, 100, 200, 500, 1000, 2000])
    a.set_xticklabels(["0", "10", "20", "50", "100", "200", "500", "1000", "2000"])
    a.set_xlabel("wake-up latency [µs] (1 µs bins; dashed p99, dotted p99.9)")
    a.set_ylabel("fraction of cycles")
    a.set_title("Wake-up latency at 1 kHz, SCHED_FIFO %d, same run (%s s firmware)\n"
                "%s × %s, kernel %s, PREEMPT_RT %s" % (
                    d["priority"], d["duration_s"], m["nproc"], m["cpu_model"],
                    m["kernel_release"], "yes" if m["preempt_rt"] else "no"), fontsize=9)
    a.legend(fontsize=8)
    a.grid(True, which="both", alpha=0.3)
    for key, color, name in (("compute", "tab:green", "compute"),
                             ("sensor_to_actuator", "tab:purple", "sensor-to-actuator"),
                             ("cycle", "tab:gray", "wake to finish")):
        s = d["firmware"][key]
        steps(b, s, "%s  p50 %s  p99 %s  max %.0f µs" % (
            name, s["p50_us"], s["p99_us"], s["max_us"] or 0), color)
    b.set_yscale("log")
    b.set_xscale("symlog", linthresh=100)
    b.set_xlim(0, 2000)
    b.set_xticks([0, 10, 20, 50, 100, 200, 500, 1000, 2000])
    b.set_xticklabels(["0", "10", "20", "50", "100", "200", "500", "1000", "2000"])
    b.set_xlabel("excavator-fw per-cycle durations [µs]")
    b.set_ylabel("fraction of cycles")
    b.set_title("excavator-fw: %s cycles, %s overruns" % (
        d["firmware"]["cycles"], d["firmware"]["overruns"]), fontsize=9)
    b.legend(fontsize=8)
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
