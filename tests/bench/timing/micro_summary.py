#!/usr/bin/python3
"""Summary table of the Google Benchmark JSON files written by `toolchain/bench micro`
(each bench_* program run with --benchmark_repetitions=5 --benchmark_report_aggregates_only=true).

Every benchmark is listed with the median of the 5 repetitions, in CPU time (what the code costs
on a core it has to itself, as the SCHED_FIFO firmware has) and in real time (what this machine
delivered, time slices lost to other processes included), the coefficient of variation of the real
time, and both as a share of the 1 ms control period; rows are grouped by what they measure. Derived
rows: the controller step the firmware runs every cycle (adaptive law + estimator, target < 0.1 % of
the period) and the lockstep real-time factor (target >= 1000x).

Usage: micro_summary.py [--json OUT.json] BENCH.json...
"""
import json
import os
import re
import sys

PERIOD_NS = 1.0e6
UNIT_NS = {"ns": 1.0, "us": 1.0e3, "ms": 1.0e6, "s": 1.0e9}

# (group, regex on the benchmark name). First match wins; the order is the table's order.
GROUPS = [
    ("controller step", r"^BM_(RobustAdaptive\w*|Pd\w*)Step\b"),
    ("estimator", r"^BM_Estimator"),
    ("trajectory", r"^BM_Trajectory"),
    ("codec", r"^BM_(Encode|Decode)"),
    ("dynamics", r"^BM_(ForwardDynamics|InverseDynamics|PlantAcceleration)"),
    ("RK4 step (1 ms)", r"^BM_PlantStep"),
    # bench_hal's cycle is the bus traffic of one cycle only (codecs + MemoryBus, no law, no plant).
    ("bus cycle", r"^BM_LockstepCycleOverMemoryBus$"),
    ("lockstep cycle", r"Lockstep.*Cycle|Cycle.*Lockstep"),
    ("lockstep run", r"^BM_Full\d+sRun|Lockstep.*Run"),
]


def load(paths):
    rows = []
    for path in paths:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
        program = os.path.splitext(os.path.basename(path))[0]
        by_name = {}
        for b in data.get("benchmarks", []):
            if b.get("run_type") != "aggregate":
                continue
            name = b.get("run_name", b["name"])
            entry = by_name.setdefault(name, {"program": program, "name": name,
                                              "label": b.get("label", "")})
            scale = UNIT_NS[b.get("time_unit", "ns")]
            agg = b.get("aggregate_name")
            if agg in ("mean", "median", "stddev"):
                entry[agg + "_ns"] = b["real_time"] * scale
                entry[agg + "_cpu_ns"] = b["cpu_time"] * scale
            elif agg == "cv":
                entry["cv"] = b["real_time"]  # a fraction, no unit
            if b.get("error_occurred"):
                entry["error"] = b.get("error_message", "error")
            for k, v in b.items():  # user counters (e.g. simulated seconds per run)
                if agg == "median" and k not in entry and isinstance(v, (int, float)) and k not in (
                        "real_time", "cpu_time", "iterations", "repetitions", "repetition_index",
                        "threads", "per_family_instance_index", "family_index"):
                    entry[k] = v
        context = data.get("context", {})
        for e in by_name.values():
            e["context"] = {k: context.get(k) for k in ("host_name", "num_cpus", "mhz_per_cpu",
                                                        "library_build_type", "date")}
            rows.append(e)
    for e in rows:
        e["group"] = next((g for g, rx in GROUPS if re.search(rx, e["name"])), "other")
        if "median_ns" in e:
            e["percent_of_period"] = 100.0 * e["median_ns"] / PERIOD_NS
        if "median_cpu_ns" in e:
            e["percent_of_period_cpu"] = 100.0 * e["median_cpu_ns"] / PERIOD_NS
    order = [g for g, _ in GROUPS] + ["other"]
    rows.sort(key=lambda e: order.index(e["group"]))
    return rows


def fmt_ns(ns):
    if ns is None:
        return "-"
    if ns >= 1e6:
        return "%.2f ms" % (ns / 1e6)
    if ns >= 1e3:
        return "%.2f us" % (ns / 1e3)
    return "%.1f ns" % ns


def derived(rows):
    def median(rx, key):
        for e in rows:
            if re.search(rx, e["name"]) and key in e:
                return e[key]
        return None

    out = {}
    for key, law_rx in (("adaptive (tuned) + estimator", r"^BM_RobustAdaptiveTunedStep$"),
                        ("adaptive (paper) + estimator", r"^BM_RobustAdaptivePaperStep$")):
        law, est = median(law_rx, "median_ns"), median(r"^BM_EstimatorStep$", "median_ns")
        law_cpu = median(law_rx, "median_cpu_ns")
        est_cpu = median(r"^BM_EstimatorStep$", "median_cpu_ns")
        if None not in (law, est, law_cpu, est_cpu):
            total, total_cpu = law + est, law_cpu + est_cpu
            out[key] = {"median_ns": total, "percent_of_period": 100.0 * total / PERIOD_NS,
                        "median_cpu_ns": total_cpu,
                        "percent_of_period_cpu": 100.0 * total_cpu / PERIOD_NS,
                        "target_percent": 0.1,
                        "met": 100.0 * max(total, total_cpu) / PERIOD_NS < 0.1}
    # One RK4 substep: the 1 ms plant step divided by its substep count (from its label).
    for e in rows:
        m = re.search(r"(\d+) RK4 substeps", e.get("label", ""))
        if e["group"] == "RK4 step (1 ms)" and m and "median_ns" in e and "median_cpu_ns" in e:
            per, per_cpu = e["median_ns"] / int(m.group(1)), e["median_cpu_ns"] / int(m.group(1))
            out["one RK4 substep (%s / %s)" % (e["name"], m.group(1))] = {
                "median_ns": per, "percent_of_period": 100.0 * per / PERIOD_NS,
                "median_cpu_ns": per_cpu, "percent_of_period_cpu": 100.0 * per_cpu / PERIOD_NS}
    # Lockstep real-time factor: from a whole-run benchmark if one reports simulated time, else
    # from one cycle (1 ms simulated per cycle).
    for e in rows:
        if e["group"] == "lockstep run" and "median_ns" in e:
            sim_s = next((e[k] for k in ("simulated_s", "sim_s", "simulated_seconds") if k in e),
                         None)
            m = re.search(r"(\d+(?:\.\d+)?) s simulated", e.get("label", ""))
            if sim_s is None and m:
                sim_s = float(m.group(1))
            if sim_s:
                factor = sim_s * 1e9 / e["median_ns"]
                factor_cpu = sim_s * 1e9 / e.get("median_cpu_ns", e["median_ns"])
                out["lockstep real-time factor, %s [%s]" % (
                    re.sub(r"/iterations:\d+", "", e["name"]), e.get("label", ""))] = {
                    "factor": factor, "factor_cpu": factor_cpu, "target": 1000.0,
                    "met": factor >= 1000.0}
    for e in rows:
        if e["group"] == "lockstep cycle" and "median_ns" in e:
            factor = PERIOD_NS / e["median_ns"]
            factor_cpu = PERIOD_NS / e.get("median_cpu_ns", e["median_ns"])
            out["lockstep real-time factor, 1 ms / %s [%s]" % (e["name"],
                                                                   e.get("label", ""))] = {
                "factor": factor, "factor_cpu": factor_cpu, "target": 1000.0,
                "met": factor >= 1000.0}
    return out


def main(argv):
    out_json = None
    if len(argv) >= 2 and argv[0] == "--json":
        out_json, argv = argv[1], argv[2:]
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    rows = load(argv)
    if not rows:
        print("micro_summary: no aggregate results in %s" % " ".join(argv), file=sys.stderr)
        return 1
    print("%-16s %-62s %11s %11s %6s %9s %9s" % (
        "group", "benchmark (program) [label]", "CPU", "real", "cv", "CPU %", "real %"))
    for e in rows:
        name = "%s (%s)" % (e["name"], e["program"].replace("bench_", ""))
        if e.get("label"):
            name += " [%s]" % e["label"]
        pct, pct_cpu = e.get("percent_of_period"), e.get("percent_of_period_cpu")
        print("%-16s %-62s %11s %11s %5.1f%% %9s %9s%s" % (
            e["group"], name[:62], fmt_ns(e.get("median_cpu_ns")), fmt_ns(e.get("median_ns")),
            100.0 * e.get("cv", 0.0), "-" if pct_cpu is None else "%.4f" % pct_cpu,
            "-" if pct is None else "%.4f" % pct, "  ERROR " + e["error"] if "error" in e else ""))
    d = derived(rows)
    for key, v in d.items():
        if "factor" in v:
            print("%-79s %10.0fx %10.0fx  target >= %.0fx (real): %s" % (
                key[:79], v["factor_cpu"], v["factor"], v["target"],
                "met" if v["met"] else "MISSED"))
        else:
            print("%-79s %11s %11s %16.4f %9.4f%s" % (
                key, fmt_ns(v["median_cpu_ns"]), fmt_ns(v["median_ns"]),
                v["percent_of_period_cpu"], v["percent_of_period"],
                "  target < %.1f %%: %s" % (v["target_percent"], "met" if v["met"] else "MISSED")
                if "target_percent" in v else ""))
    if out_json:
        with open(out_json, "w", encoding="utf-8") as f:
            json.dump({"period_ns": PERIOD_NS, "benchmarks": rows, "derived": d}, f, indent=1)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
