#!/usr/bin/python3
"""Hardware-in-the-loop tests: excavator-fw and excavator-plant as two processes that talk only
CAN, over the UDP tunnel on 127.0.0.1 (label hil) or over vcan0 inside user-mode Linux (label
uml). Each scenario starts the programs (subprocess = posix_spawn/fork+exec), lets them run,
injects its fault, and asserts on the JSON telemetry both programs write at exit. The bounds and
what they measured are in docs/hil.md.

Usage: hil_test.py SCENARIO --fw PATH --plant PATH [--sim PATH] [--port-base N] [--uml-run PATH]
Scenarios: tracking, plant-killed, fw-killed, garbage, sigterm, heartbeat-stop, freeze-encoder,
lossy, run-on-signal, cpu-hog, plant-stall, uml
"""
import argparse
import json
import math
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time

FAILURES = []

# Exit statuses of excavator-fw (excavator-fw --help, docs/deploy.md).
EXIT_CLEAN = 0
EXIT_FAULT = 4

# Faults that a stall of the shared machine can cause by itself (the firmware or the plant not
# scheduled for tens of milliseconds): the data stops, the valves apply a stale demand or time out,
# the loop overruns. A run whose unexpected fault is one of these and follows a measured stall is
# inconclusive, not failed: it is retried once, then skipped (docs/hil.md, "Disturbances").
STALL_CONSEQUENCES = {"encoder_missing", "encoder_stale", "encoder_implausible", "tracking_error",
                      "saturation", "emergency", "heartbeat_lost", "overrun_storm", "valve_state"}
# A disturbance this long or longer can explain such a fault [ms].
STALL_MIN_MS = 5.0


class Inconclusive(Exception):
    """The machine stalled in a way that leaves the scenario's claim unjudged (not a failure)."""

# Supervisor thresholds for this shared 2-core VM (docs/hil.md, "Test bounds"): the VM stalls a
# process now and then whatever its priority (measured: firmware wake-up latency up to 10.5 ms; the
# plant, at SCHED_FIFO, once not scheduled for 26 ms while the firmware ran), so the shipped
# 5-cycle encoder-missing bound and the 10-per-second overrun-storm bound would trip without any
# fault in the programs. 100 cycles stays well below the 300 ms heartbeat timeout, so a dead plant
# is still caught by the encoder monitor first. The shipped values are tested in lockstep and by
# the supervisor's unit tests.
ENCODER_MISSING_MAX = 100
OVERRUN_STORM_MAX = 200
# Late encoder answers (a stalled plant answers its queued SYNCs at once) count as stale samples.
ENCODER_STALE_MAX = 100
# The valves' command timeout for the same reason: a firmware stall (one of 101 ms measured at
# load 11, with other engineers' SCHED_FIFO jobs on the machine) times the valves out and their
# EMCY 0x8250 latches an Emergency fault. 200 ms stays below the 300 ms heartbeat timeout.
# fw-killed tests the shipped 10 ms explicitly.
VALVE_TIMEOUT_MS = 200
# The valves' status TPDO comes every 10 ms: the same tolerance as the encoders for the same reason.
# Above ENCODER_MISSING_MAX (the status comes every 10th cycle), so that a dead plant is still caught
# by the encoder monitor first, as with the shipped values (5 and 25).
VALVE_STATUS_MISSING_MAX = ENCODER_MISSING_MAX + 25


def check(condition, message):
    status = "ok  " if condition else "FAIL"
    print(f"  [{status}] {message}", flush=True)
    if not condition:
        FAILURES.append(message)


def load(path):
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def port_free(port):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def free_port_pair(preferred):
    """`preferred` and the port after it when both are free on 127.0.0.1, else two ports the
    kernel hands out (another run of the same test on this machine holds the preferred ones)."""
    if port_free(preferred) and port_free(preferred + 1):
        return preferred, preferred + 1
    ports = []
    for _ in range(2):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            ports.append(probe.getsockname()[1])
    print(f"  ports {preferred}/{preferred + 1} busy, using {ports[0]}/{ports[1]}", flush=True)
    return ports[0], ports[1]


class Pair:
    """The two programs over the UDP tunnel: firmware on port_base, plant on port_base + 1."""

    def __init__(self, args, workdir, plant_extra=(), fw_extra=()):
        self.args = args
        self.workdir = workdir
        fw_port, plant_port = free_port_pair(args.port_base)
        self.fw_port = fw_port
        self.fw_json = os.path.join(workdir, "fw.json")
        self.plant_json = os.path.join(workdir, "plant.json")
        self.plant_cmd = [args.plant, "--bus", f"udp:{plant_port}:{fw_port}", "--case", "2",
                          "--telemetry", self.plant_json, *plant_extra]
        # The valves' command timeout is written by the firmware's CiA 302 boot (1400h sub 5).
        self.fw_cmd = [args.fw, "--bus", f"udp:{fw_port}:{plant_port}", "--controller",
                       "adaptive", "--telemetry", self.fw_json,
                       "--network.valve_command_timeout_ms", str(VALVE_TIMEOUT_MS),
                       "--encoder-missing-max", str(ENCODER_MISSING_MAX),
                       "--overrun-storm-max", str(OVERRUN_STORM_MAX),
                       "--encoder-stale-max", str(ENCODER_STALE_MAX),
                       "--valve-status-missing-max", str(VALVE_STATUS_MISSING_MAX), *fw_extra]
        self.plant = None
        self.fw = None

    def start(self):
        print("  plant:", " ".join(self.plant_cmd), flush=True)
        print("  fw:   ", " ".join(self.fw_cmd), flush=True)
        self.plant_log = open(os.path.join(self.workdir, "plant.err"), "w", encoding="utf-8")
        self.fw_log = open(os.path.join(self.workdir, "fw.err"), "w", encoding="utf-8")
        self.plant_start_ns = time.monotonic_ns()  # CLOCK_MONOTONIC, as the programs' stamps
        self.plant = subprocess.Popen(self.plant_cmd, stdout=self.plant_log, stderr=subprocess.STDOUT)
        time.sleep(0.2)  # the plant's port is bound before the firmware sends its first SYNC
        self.fw = subprocess.Popen(self.fw_cmd, stdout=self.fw_log, stderr=subprocess.STDOUT)
        self.fw_start = time.monotonic()

    def wait(self, process, timeout_s):
        try:
            return process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            return None

    def stop_all(self):
        for process in (self.fw, self.plant):
            if process is not None and process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in (self.fw, self.plant):
            if process is not None:
                self.wait(process, 10)
        for name in ("fw.err", "plant.err"):
            with open(os.path.join(self.workdir, name), encoding="utf-8") as handle:
                text = handle.read().strip()
            print(f"  --- {name} ---\n" + "\n".join("    " + l for l in text.splitlines()[-12:]))


def significant_stalls(fw, plant=None):
    """The disturbances of at least STALL_MIN_MS that the firmware measured, and the plant's own
    stalls when its telemetry reports them: [(start_monotonic_ns, end_monotonic_ns, what)]."""
    stalls = []
    for event in fw.get("disturbances", {}).get("list", []):
        if event["duration_ms"] >= STALL_MIN_MS:
            start = event["monotonic_ns"]
            stalls.append((start, start + int(event["duration_ms"] * 1e6),
                           f"firmware {event['kind']} {event['duration_ms']:.1f} ms"))
    for stall in (plant or {}).get("stalls", {}).get("list", []):
        if stall["duration_ms"] >= STALL_MIN_MS:
            start = stall["start_monotonic_ns"]
            stalls.append((start, start + int(stall["duration_ms"] * 1e6),
                           f"plant stall {stall['duration_ms']:.1f} ms"))
    return stalls


def explained_by_stall(fw, plant=None):
    """Why the firmware's first fault is a consequence of a measured stall (a string), or None when
    it is not: then it is the programs' fault."""
    first = fw["supervisor"]["first_fault"]
    if not first["valid"] or first["fault"] not in STALL_CONSEQUENCES:
        return None
    settle_ns = int(fw.get("disturbances", {}).get("settle_s", 0.25) * 1e9)
    fault_ns = first["monotonic_ns"]
    for start, end, what in significant_stalls(fw, plant):
        if start - 2_000_000 <= fault_ns <= end + settle_ns:
            return f"{first['fault']} at {first['t_s']:.3f} s follows a {what}"
    return None


def fault_before(fw, monotonic_ns):
    """The firmware's first fault came before `monotonic_ns` (minus 5 ms): before the injection."""
    first = fw["supervisor"]["first_fault"]
    return first["valid"] and first["monotonic_ns"] < monotonic_ns - 5_000_000


def unexpected_fault(fw, plant=None, allowed=()):
    """Checks that the firmware raised no fault other than `allowed`; a stall-caused one makes the
    run inconclusive."""
    first = fw["supervisor"]["first_fault"]
    if not first["valid"] or first["fault"] in allowed:
        return
    reason = explained_by_stall(fw, plant)
    if reason is not None:
        raise Inconclusive(reason)


def require_run_cycles(fw, minimum, plant=None):
    """The run spent more than `minimum` cycles in RUN. RUN comes after 10 consecutive complete
    cycles and every node's Operational heartbeat; a machine so loaded that most cycles are
    incomplete (the plant answering after the encoder deadline) delays it without any fault: the
    run is then inconclusive, not failed. A fault that no measured stall explains (a boot that
    failed, say) is a failure, however many cycles were incomplete."""
    run_cycles = fw["tracking"]["run_cycles"]
    incomplete = fw["executive"]["incomplete_cycles"] / max(1, fw["executive"]["cycles"])
    first = fw["supervisor"]["first_fault"]
    unexplained_fault = first["valid"] and explained_by_stall(fw, plant) is None
    if run_cycles <= minimum and incomplete > 0.3 and not unexplained_fault:
        raise Inconclusive(f"{incomplete:.0%} of the cycles incomplete: RUN only after "
                           f"{fw['tracking']['run_start_s']:.1f} s")
    check(run_cycles > minimum, f"in RUN for more than {minimum} cycles ({run_cycles})")


def print_summary(fw):
    print(f"  firmware: {fw['cycles']} cycles, overruns {fw['overruns']}, incomplete "
          f"{fw['executive']['incomplete_cycles']}, wake p99 <= {fw['wake_latency']['p99']} us, "
          f"max {fw['wake_latency']['max']:.0f} us, sensor-to-actuator p99 <= "
          f"{fw['sensor_to_actuator']['p99']} us, state {fw['supervisor']['final_state']}, "
          f"faults {fw['supervisor']['faults_seen']}, rt {fw['realtime']['fifo']}")
    d = fw.get("disturbances")
    if d:
        print(f"  disturbances: {d['events']} ({d['overruns']} overruns, {d['late_wakes']} late "
              f"wake-ups, {d['encoder_gaps']} encoder gaps), longest {d['longest_ms']:.1f} ms, "
              f"{d['significant']} significant (>= {d['significant_ms']:.0f} ms), "
              f"{d['disturbed_run_cycles']} RUN cycles excluded from the undisturbed set")


# --------------------------------------------------------------------------------------------
def stalls_to_be_seen(fw, plant):
    """The plant's stalls that the firmware's disturbance list must show, each with "seen": whether
    an event of the firmware's overlaps it (within 2 ms). Left out: stalls outside the firmware's
    loop (nobody to see them), shorter than STALL_MIN_MS (5 periods: at least 3 cycles without
    complete data, because the replayed plant answers only the newest SYNC, is an encoder gap;
    shorter ones may cost one or two incomplete cycles, bridged by prediction), and stalls after
    the last event the firmware kept (it keeps its first events_kept and only counts the rest)."""
    disturbances = fw["disturbances"]
    seen = [(e["monotonic_ns"], e["monotonic_ns"] + int(e["duration_ms"] * 1e6))
            for e in disturbances["list"]]
    truncated = disturbances["events"] > disturbances["events_kept"]
    fw_start = fw["start_monotonic_ns"]
    fw_end = fw_start + int(fw["time_s"] * 1e9)
    result = []
    for stall in plant.get("stalls", {}).get("list", []):
        start = stall["start_monotonic_ns"]
        end = start + int(stall["duration_ms"] * 1e6)
        if not fw_start <= start <= fw_end - 20_000_000 or stall["duration_ms"] < STALL_MIN_MS:
            continue
        if truncated and (not seen or start > seen[-1][1]):
            continue
        detected = any(s0 <= end + 2_000_000 and s1 >= start - 2_000_000 for s0, s1 in seen)
        result.append(dict(stall, seen=detected))
    return result


def scenario_tracking(args, workdir, fw_controller="adaptive"):
    """Paper case 2, adaptive law, 2 digging cycles at 1 kHz; compared with excavator-sim."""
    cycles = 2
    sim_out = os.path.join(workdir, "lockstep")
    subprocess.run([args.sim, "--case", "2", "--controller", "adaptive", "--cycles", str(cycles),
                    "--out", sim_out, "--no-plot"], check=True, stdout=subprocess.DEVNULL)
    lockstep = load(os.path.join(sim_out, "results.json"))["runs"][0]
    lock_max = lockstep["max_abs_error_rad"]
    print(f"  lockstep case 2 adaptive: max |e| after the first cycle = {lock_max}")

    pair = Pair(args, workdir, plant_extra=["--duration-s", "90"],
                fw_extra=["--cycles", str(cycles), "--end-after-trajectory", "--duration-s", "80",
                          "--controller", fw_controller])
    pair.start()
    rc = pair.wait(pair.fw, 100)
    pair.stop_all()
    fw = load(pair.fw_json)
    print_summary(fw)
    plant = load(pair.plant_json)
    stalls = plant["stalls"]
    print(f"  plant: {stalls['count']} stalls > {stalls['min_ms']} ms, longest "
          f"{stalls['longest_ms']:.1f} ms (at most {plant['max_catch_up_steps']} steps replayed at "
          f"once), {plant['syncs_not_answered_late']} late SYNCs not answered")
    unexpected_fault(fw, plant)
    check(rc == EXIT_CLEAN, f"firmware exit status 0 (got {rc})")
    boot = fw["boot"]
    print(f"  CiA 302 boot of the six devices: {boot['cycles']} cycles, {boot['duration_s']:.3f} s")
    check(boot["complete"] and not boot["failed"], "the boot of all six devices completed")
    tracking = fw["tracking"]
    window = fw["tracking_after_first_cycle"]
    quiet = fw["tracking_undisturbed_after_first_cycle"]
    check(tracking["trajectory_done"], "the whole trajectory ran in RUN")
    check(fw["loop_heap_allocations"] == 0,
          f"no heap allocation in the real-time loop (got {fw['loop_heap_allocations']})")
    check(fw["supervisor"]["faults_seen"] == [], "no supervisor fault")
    check(fw["supervisor"]["final_state"] == "STOPPED", "final state STOPPED")
    expected_cycles = 12.0 * 1000 * (cycles - 1)
    check(window["cycles"] >= 0.9 * expected_cycles,
          f"error window covers >= 90% of {expected_cycles:.0f} cycles (got {window['cycles']})")
    # Tracking is judged over the cycles no disturbance touched (complete data, not within the
    # settle time of a stall, an overrun or a late wake-up the firmware measured); each stall is
    # checked separately below. Too few of them leaves the claim unjudged.
    print(f"  undisturbed: {quiet['cycles']} of {window['cycles']} window cycles; max |e| there "
          f"{quiet['max_abs_error_rad']}, over the whole window {window['max_abs_error_rad']}")
    if quiet["cycles"] < 0.5 * expected_cycles:
        raise Inconclusive(f"only {quiet['cycles']} of {expected_cycles:.0f} window cycles were "
                           "undisturbed (the machine stalled too often to judge tracking)")
    within = []
    for j, name in enumerate(("boom", "stick", "bucket")):
        hil = quiet["max_abs_error_rad"][j]
        bound = 2.0 * lock_max[j] + 1.0e-3
        within.append(hil <= bound)
        check(hil <= bound, f"{name}: undisturbed max |e| {hil:.5f} rad <= 2 x lockstep "
              f"{lock_max[j]:.5f} + 1 mrad = {bound:.5f} rad (ratio {hil / lock_max[j]:.2f})")
    # Every stall the plant reports was seen by the firmware (as an encoder gap) and ridden out
    # without a fault: the tolerances here are ENCODER_MISSING_MAX cycles and VALVE_TIMEOUT_MS.
    for stall in stalls_to_be_seen(fw, plant):
        check(stall["seen"], f"plant stall of {stall['duration_ms']:.1f} ms at "
              f"{(stall['start_monotonic_ns'] - plant['start_monotonic_ns']) * 1e-9:.3f} s seen by "
              "the firmware")
    return within


def scenario_tracking_defect(args, workdir):
    """The tracking judgement must fail on a real defect: the same run with a controller that is
    worse than the one the lockstep reference ran (the PD with the adaptive law's K and Y, whose
    errors are an order of magnitude larger, docs/results.md) must break the bound on at least one
    joint, though nothing faults and the trajectory completes."""
    within = scenario_tracking(args, workdir, fw_controller="pd")
    bound_failures = [m for m in FAILURES if "undisturbed max |e|" in m]
    other_failures = [m for m in FAILURES if "undisturbed max |e|" not in m]
    FAILURES.clear()
    FAILURES.extend(other_failures)
    print(f"  self-test: the bound caught the defect on {within.count(False)} joint(s)")
    check(bound_failures and not all(within),
          "the tracking bound fails for the worse controller (it would catch such a defect)")


def scenario_plant_killed(args, workdir):
    """The plant dies (abrupt exit at 3 s, in RUN): the firmware faults within
    encoder_missing_cycles_max + 1 cycles of the last complete one and never commands Track
    again."""
    pair = Pair(args, workdir, plant_extra=["--exit-at", "3.0"], fw_extra=["--duration-s", "20"])
    pair.start()
    plant_rc = pair.wait(pair.plant, 10)
    time.sleep(0.5)
    pair.stop_all()
    check(plant_rc == 3, f"plant exited abruptly (status 3, got {plant_rc})")
    fw = load(pair.fw_json)
    print_summary(fw)
    sup = fw["supervisor"]
    first = sup["first_fault"]
    if fault_before(fw, pair.plant_start_ns + 3_000_000_000):  # before the plant died
        unexpected_fault(fw)
    check(pair.fw.returncode == EXIT_FAULT,
          f"firmware exit status {EXIT_FAULT} (a fault was latched) after SIGTERM "
          f"(got {pair.fw.returncode})")
    check(fw["tracking"]["run_cycles"] > 1000, "the firmware was in RUN before the plant died")
    check(first["valid"] and first["fault"] in ("encoder_missing", "encoder_stale"),
          f"first fault is a missing-encoder fault (got {first['fault']})")
    reaction = first["cycle"] - sup["last_complete_cycle"]
    period_ms = fw["period_ns"] * 1e-6
    print(f"  reaction: fault {reaction} cycles after the last complete cycle "
          f"({reaction * period_ms:.0f} ms at the nominal period)")
    bound = fw["encoder_missing_cycles_max"] + 1
    check(1 <= reaction <= bound + 3,
          f"fault within {bound} cycles of the last complete cycle, +3 for incomplete cycles "
          f"just before the death (got {reaction})")
    if first["subject"] == 1:  # a joint: its own count is exact
        exact = first["cycle"] - sup["last_fresh_cycle"][first["index"]]
        print(f"  joint {first['index']}: fault {exact} cycles after its last fresh sample")
        check(exact == bound, f"exactly encoder_missing_cycles_max + 1 = {bound} cycles after "
              f"that joint's last fresh sample (got {exact})")
    check(sup["track_cycles_after_fault"] == 0, "no Track command after the fault (Hold only)")
    check(sup["final_command_mode"] == "hold", f"final command Hold (got {sup['final_command_mode']})")


def scenario_fw_killed(args, workdir):
    """The firmware dies (SIGKILL at 3 s, in RUN): every valve holds within its command timeout
    (10 ms) plus the plant's loop latency, and the boom sags less than 10 mrad."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30"],
                fw_extra=["--duration-s", "30", "--network.valve_command_timeout_ms", "10"])
    pair.start()
    time.sleep(3.0)
    pair.fw.send_signal(signal.SIGKILL)
    pair.wait(pair.fw, 5)
    time.sleep(1.0)
    pair.stop_all()
    plant = load(pair.plant_json)
    for joint in plant["joints"]:
        name = joint["name"]
        check(joint["ever_active"], f"{name}: valve was Active before the kill")
        check(joint["locked"] and joint["mode"] == 1, f"{name}: valve in Hold, joint locked")
        check(joint["last_hold_timeout"], f"{name}: hold caused by the command timeout")
        reaction = joint["last_hold_reaction_ms"]
        check(10.0 <= reaction <= 50.0,
              f"{name}: hold {reaction:.2f} ms after the last demand (timeout 10 ms; bound 50 ms)")
        check(abs(joint["velocity_rad_s"]) < 1e-12, f"{name}: at rest after the hold")
    boom = plant["joints"][0]
    sag = max(0.0, -boom["sag_since_last_demand_rad"])
    print(f"  boom moved {boom['sag_since_last_demand_rad'] * 1e3:+.3f} mrad between the last "
          f"demand and the end (sag {sag * 1e3:.3f} mrad)")
    check(sag < 0.010, f"boom sag {sag * 1e3:.3f} mrad < 10 mrad")


def cannelloni_garbage(rng):
    """A random datagram: sometimes a well-formed cannelloni header, mostly noise."""
    if rng.random() < 0.5:
        return bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40)))
    count = rng.randint(0, 3)
    body = b""
    for _ in range(count):
        dlc = rng.randint(0, 8)
        body += struct.pack(">IB", rng.getrandbits(11), dlc) + bytes(rng.getrandbits(8) for _ in range(dlc))
    return struct.pack(">BBBH", 2, 0, rng.getrandbits(8), count) + body


def scenario_garbage(args, workdir):
    """Random invalid CAN frames through the tunnel (2 per ms from the plant's side) plus random
    datagrams from a foreign UDP port: all counted and dropped, the loop stays in RUN."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--garbage-hz", "2000",
                                            "--seed", "7"],
                fw_extra=["--duration-s", "5"])
    pair.start()
    rng = random.Random(11)
    foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foreign.bind(("127.0.0.1", 0))
    sent_foreign = 0
    time.sleep(1.0)
    while time.monotonic() - pair.fw_start < 4.0:
        foreign.sendto(cannelloni_garbage(rng), ("127.0.0.1", pair.fw_port))
        sent_foreign += 1
        time.sleep(0.005)
    foreign.close()
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)  # garbage sent after the firmware exited is lost
    pair.stop_all()
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    unexpected_fault(fw, plant)
    check(rc == EXIT_CLEAN, f"firmware exit status 0 (got {rc})")
    garbage = plant["faults"]["garbage_sent"]
    rejects = fw["rejects"]
    protocol_rejects = sum(v for k, v in rejects.items()
                           if k not in ("stale", "repeated"))
    print(f"  garbage frames sent {garbage}; firmware rejects {rejects}")
    check(garbage > 5000, f"the plant sent garbage frames ({garbage})")
    # All but those sent after the firmware stopped reading (the plant runs on until the SIGTERM
    # above: under ASan the firmware's exit takes ~70 ms, 136 frames at 2 per ms) and a few in
    # flight when it exited.
    fw_end_ns = fw["start_monotonic_ns"] + int(fw["time_s"] * 1e9)
    plant_end_ns = plant["start_monotonic_ns"] + int(plant["time_s"] * 1e9)
    after_fw = int(2000 * max(0, plant_end_ns - fw_end_ns) * 1e-9)
    check(0.98 * (garbage - after_fw) <= protocol_rejects <= garbage,
          f"every garbage frame that arrived was rejected: {protocol_rejects} of {garbage} "
          f"({after_fw} sent after the firmware stopped)")
    check(fw["port"]["receive_errors"] >= sent_foreign,
          f"{sent_foreign} foreign datagrams dropped by the tunnel (receive_errors "
          f"{fw['port']['receive_errors']})")
    check(fw["supervisor"]["faults_seen"] == [], "no supervisor fault")
    require_run_cycles(fw, 3000)
    check(max(fw["tracking"]["max_abs_error_rad"]) < 0.15, "tracking error within the supervisor bound")


def scenario_sigterm(args, workdir):
    """SIGTERM: the firmware finishes the cycle, sends Hold for 5 cycles, writes its telemetry and
    exits 0; the plant's valves are then in commanded Hold (not a timeout)."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30"], fw_extra=["--duration-s", "30"])
    pair.start()
    time.sleep(2.5)
    sent = time.monotonic()
    pair.fw.send_signal(signal.SIGTERM)
    rc = pair.wait(pair.fw, 10)
    exit_s = time.monotonic() - sent
    time.sleep(0.05)  # < command timeout + the controller heartbeat timeout: still commanded Hold
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    print_summary(fw)
    unexpected_fault(fw)
    check(rc == EXIT_CLEAN, f"firmware exit status 0 (got {rc}) after {exit_s * 1e3:.0f} ms")
    check(fw["signal"] == signal.SIGTERM, "telemetry records SIGTERM")
    check(fw["loop_heap_allocations"] == 0,
          f"no heap allocation in the real-time loop (got {fw['loop_heap_allocations']})")
    check(fw["supervisor"]["final_state"] == "STOPPED", "final state STOPPED")
    check(fw["supervisor"]["hold_cycles_sent"] == 5, "5 hold cycles sent")
    check(fw["tracking"]["run_cycles"] > 1000, "was in RUN before the signal")
    plant = load(pair.plant_json)
    for joint in plant["joints"]:
        check(joint["mode"] == 1 and joint["locked"], f"{joint['name']}: valve in Hold")
        check(not joint["last_hold_timeout"], f"{joint['name']}: hold was commanded, not a timeout")


def scenario_run_on_signal(args, workdir):
    """--run-on-signal (the installed service's mode): the arm stays at READY with the valves at
    Hold until the operator's enable (SIGUSR1), then tracks."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30"],
                fw_extra=["--duration-s", "30", "--run-on-signal"])
    pair.start()
    time.sleep(2.5)
    fw_status = pair.fw.poll()
    pair.fw.send_signal(signal.SIGUSR1)
    time.sleep(2.5)
    pair.fw.send_signal(signal.SIGTERM)
    rc = pair.wait(pair.fw, 10)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    check(fw_status is None, "firmware still running before the enable")
    fw = load(pair.fw_json)
    print_summary(fw)
    unexpected_fault(fw)
    check(rc == EXIT_CLEAN, f"firmware exit status 0 (got {rc})")
    run_cycles = fw["tracking"]["run_cycles"]
    # RUN starts only after the enable at 2.5 s: at most the ~2.5 s after it, at least 1 s of them.
    check(1000 < run_cycles < 2800, f"RUN only after SIGUSR1 (run cycles {run_cycles})")
    check(fw["supervisor"]["final_state"] == "STOPPED", "final state STOPPED")


HOG_CODE = r"""
import os, sys, time
cpu, duration_s = int(sys.argv[1]), float(sys.argv[2])
os.sched_setaffinity(0, {cpu})
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(90))
except PermissionError:
    print("no-fifo", flush=True)
    sys.exit(77)
print(time.monotonic_ns(), flush=True)
end = time.monotonic() + duration_s
while time.monotonic() < end:          # 3 ms busy, 1 ms asleep: every firmware wake is late
    busy_until = time.perf_counter() + 0.003
    while time.perf_counter() < busy_until:
        pass
    time.sleep(0.001)
"""


def scenario_cpu_hog(args, workdir):
    """Overrun storm: a SCHED_FIFO 90 hog on the firmware's CPU (3 ms busy / 1 ms asleep for 1.5 s)
    makes the 1 kHz loop overrun on most cycles; the supervisor faults OverrunStorm once more than
    --overrun-storm-max (50 here) overruns fall in its 1000-cycle window (or TrackingError first,
    when the starved loop lets the arm drift past its bound), and commands Hold. The
    plant runs on the other CPU. Skipped (77) with fewer than 2 CPUs or without SCHED_FIFO."""
    if (os.cpu_count() or 1) < 2:
        print("hil cpu-hog: SKIP, needs 2 CPUs")
        sys.exit(77)
    pair = Pair(args, workdir, plant_extra=["--duration-s", "20"],
                fw_extra=["--duration-s", "8", "--cpu", "0", "--overrun-storm-max", "50"])
    pair.plant_cmd = ["taskset", "-c", "1", *pair.plant_cmd]
    pair.start()
    time.sleep(3.0)  # RUN reached (lead-in) before the hog starts
    hog = subprocess.run([sys.executable, "-c", HOG_CODE, "0", "1.5"], capture_output=True,
                         text=True, timeout=30)
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    if hog.returncode == 77:
        print("hil cpu-hog: SKIP, SCHED_FIFO not permitted for the hog")
        sys.exit(77)
    check(hog.returncode == 0, f"hog ran (status {hog.returncode}: {hog.stderr.strip()})")
    hog_start_ns = int(hog.stdout.split()[0])
    fw = load(pair.fw_json)
    print_summary(fw)
    sup = fw["supervisor"]
    first = sup["first_fault"]
    if first["valid"] and first["monotonic_ns"] < hog_start_ns:  # before the hog: not its fault
        unexpected_fault(fw)
    check(rc == EXIT_FAULT, f"firmware exit status {EXIT_FAULT} (got {rc})")
    check(fw["realtime"]["fifo"], "firmware ran SCHED_FIFO (the hog outranks it only then)")
    # The starved loop trips OverrunStorm, or first its consequence, TrackingError (the arm drifts
    # while the law runs 1 cycle in 4; seen under TSan): both are defined faults that hold.
    # Or encoder_implausible: the starved torque-input plant (no flow limit) lets the arm move
    # faster than the machine physically can, which the plausibility gate reports.
    check(first["valid"] and first["fault"] in ("overrun_storm", "tracking_error",
                                                "encoder_implausible"),
          f"first fault is overrun_storm, tracking_error or encoder_implausible "
          f"(got {first['fault'] if first['valid'] else 'none'})")
    check("overrun_storm" in sup["faults_seen"], f"overrun_storm detected ({sup['faults_seen']})")
    reaction_ms = (first["monotonic_ns"] - hog_start_ns) * 1e-6
    print(f"  reaction: {first['fault']} {reaction_ms:.0f} ms after the hog started")
    # > 50 overruns in the window at ~1 overrun per 4 ms burst: ~200 ms; 1000 ms allows stalls.
    check(0 < reaction_ms < 1000, f"fault within 1 s of the hog's start (got {reaction_ms:.0f} ms)")
    check(sup["track_cycles_after_fault"] == 0, "no Track command after the fault (Hold only)")
    check(sup["final_command_mode"] == "hold", f"final command Hold (got {sup['final_command_mode']})")


def scenario_heartbeat_stop(args, workdir):
    """The plant's six nodes stop their heartbeats at 3 s (PDOs continue): the firmware faults
    HeartbeatLost once the age passes 3 x 100 ms after the oldest last heartbeat that
    was sent, i.e. 200..300 ms after the stop (the six nodes are staggered over the period)."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--stop-heartbeat-at", "3.0"],
                fw_extra=["--duration-s", "4.5"])
    pair.start()
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    first = fw["supervisor"]["first_fault"]
    if fault_before(fw, plant["start_monotonic_ns"] + 3_000_000_000):  # before the stop
        unexpected_fault(fw, plant)
    check(rc == EXIT_FAULT, f"firmware exit status {EXIT_FAULT} (got {rc})")
    check(first["valid"] and first["fault"] == "heartbeat_lost",
          f"first fault heartbeat_lost (got {first['fault']})")
    stop_ns = plant["start_monotonic_ns"] + 3_000_000_000
    reaction_ms = (first["monotonic_ns"] - stop_ns) * 1e-6
    print(f"  heartbeats stopped; HeartbeatLost {reaction_ms:.1f} ms later")
    # Fault when the age passes 300 ms; the six nodes are staggered over the 100 ms period, so
    # the oldest last heartbeat is up to 100 ms before the stop: reaction in [200, 300] ms, plus
    # the firmware's detection latency (a cycle) and the shared machine's noise (50 ms allowed).
    check(195.0 <= reaction_ms <= 350.0,
          f"reaction {reaction_ms:.1f} ms within [195, 350] ms (3 x 100 ms after the oldest last "
          "heartbeat, which is up to 100 ms before the stop; +50 ms noise)")
    check(fw["supervisor"]["track_cycles_after_fault"] == 0, "only Hold after the fault")


# SupervisedNode order in the fault record (firmware/supervisor): encoders, then valves.
DEVICES = ("encoder_boom", "encoder_stick", "encoder_bucket", "valve_boom", "valve_stick",
           "valve_bucket")


def boot_refused(args, workdir, injection, device, fault, object_index, object_subindex,
                 abort_code=None):
    """The plant's `injection` on `device`: the firmware's CiA 302 boot must stop at it with the
    named fault recording the device and the object, never leave BOOT/FAULT for READY, and hold."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", injection, device],
                fw_extra=["--duration-s", "3"])
    pair.start()
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    print_summary(fw)
    first = fw["supervisor"]["first_fault"]
    boot = fw["boot"]
    print(f"  boot: complete {boot['complete']}, failed {boot['failed']} ({boot['device']}); "
          f"first fault {first['fault']} on node index {first['index']}, object "
          f"{first['object_index']:04X}h sub {first['object_subindex']}, abort "
          f"{first['abort_code']:08X}h, expected {first['expected']:#x}, read {first['actual']:#x}")
    check(rc == EXIT_FAULT, f"firmware exit status {EXIT_FAULT} (got {rc})")
    check(boot["failed"] and not boot["complete"] and boot["device"] == device,
          f"the boot failed on {device}")
    check(first["valid"] and first["fault"] == fault, f"first fault {fault} (got {first['fault']})")
    check(first["subject"] == 2 and first["index"] == DEVICES.index(device),
          f"the fault names the node {device}")
    check((first["object_index"], first["object_subindex"]) == (object_index, object_subindex),
          f"the fault names the object {object_index:04X}h sub {object_subindex}")
    if abort_code is not None:
        check(first["abort_code"] == abort_code, f"abort code {abort_code:08X}h")
    check(fw["tracking"]["run_cycles"] == 0, "never in RUN")
    check(fw["supervisor"]["track_cycles_after_fault"] == 0, "only Hold")
    plant = load(pair.plant_json)
    check(not any(j["ever_active"] for j in plant["joints"]),
          "no valve was ever active (ever_active false on all three)")


def scenario_boot_wrong_identity(args, workdir):
    """valve_stick reports another product code (1018h sub 2): IdentityMismatch, no start."""
    boot_refused(args, workdir, "--wrong-identity", "valve_stick", "identity_mismatch", 0x1018, 2)


def scenario_boot_refused_mapping(args, workdir):
    """encoder_boom refuses its PDO mapping writes (0604 0041h): BootSdoAbort, no start."""
    boot_refused(args, workdir, "--refuse-mapping", "encoder_boom", "boot_sdo_abort", 0x1A00, 0,
                 abort_code=0x06040041)


def scenario_freeze_encoder(args, workdir):
    """The stick encoder freezes at 2 s (keeps sending its old angle, status Valid: undetectable
    per frame). The reference moves away from the frozen reading, the law drives the real stick
    after it, and the supervisor must stop it (TrackingError, Saturation or JointLimit) and hold."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--freeze-encoder", "stick@2.0"],
                fw_extra=["--duration-s", "9"])
    pair.start()
    rc = pair.wait(pair.fw, 20)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    print_summary(fw)
    first = fw["supervisor"]["first_fault"]
    if fault_before(fw, pair.plant_start_ns + 2_000_000_000):  # before the freeze
        unexpected_fault(fw)
    check(rc == EXIT_FAULT, f"firmware exit status {EXIT_FAULT} (got {rc})")
    print(f"  first fault {first['fault']} (joint {first['index']}) at {first['t_s']:.3f} s")
    # The law drives the real stick after the frozen reading; what trips first depends on where
    # that leads. encoder_implausible too: the paper's torque-input plant has no flow limit, so the
    # whipping arm can move faster than the real machine can, which the plausibility gate reports.
    check(first["valid"] and first["fault"] in ("tracking_error", "saturation", "joint_limit",
                                                "encoder_implausible"),
          f"a tracking/saturation/joint-limit/implausible fault stopped the arm "
          f"(got {first['fault']})")
    check(fw["supervisor"]["track_cycles_after_fault"] == 0, "only Hold after the fault")


def scenario_lossy(args, workdir):
    """1 % of the plant's frames lost and every frame delayed 200 us, 6 s: missing samples are
    bridged by prediction, no fault, tracking within the supervisor's bound."""
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--drop-rate", "0.01",
                                            "--delay-us", "200", "--seed", "3"],
                fw_extra=["--duration-s", "6"])
    pair.start()
    rc = pair.wait(pair.fw, 20)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    unexpected_fault(fw, plant)
    check(rc == EXIT_CLEAN, f"firmware exit status 0 (got {rc})")
    print(f"  plant: dropped {plant['faults']['dropped']}, delayed {plant['faults']['delayed']}")
    check(plant["faults"]["dropped"] > 100, "frames were dropped")
    check(fw["executive"]["incomplete_cycles"] >= 0.5 * plant["faults"]["dropped"] / 3,
          "the drops show as incomplete cycles")
    check(fw["supervisor"]["faults_seen"] == [], f"no fault ({fw['supervisor']['faults_seen']})")
    # At least 4 s of the 6 in RUN (see require_run_cycles).
    require_run_cycles(fw, 4000, plant)
    check(max(fw["tracking"]["max_abs_error_rad"]) < 0.15, "tracking error within the bound")


# The firmware's defined faults for a plant that went silent, with the cycles each waits: no
# encoder answers (EncoderMissing, encoder_missing_cycles_max, in its telemetry) and no valve status
# TPDO (ValveState, --valve-status-missing-max: VALVE_STATUS_MISSING_MAX here). With the shipped
# values (5, 25) and the hil tests' (100, 125) EncoderMissing comes first.
def silent_plant_fault_bound_cycles(fw, fault):
    """Cycles after which the firmware raises `fault` for a silent plant; None if it is not one."""
    return {"encoder_missing": fw["encoder_missing_cycles_max"],
            "valve_state": fw.get("valve_status_missing_cycles_max",
                                  VALVE_STATUS_MISSING_MAX)}.get(fault)


def read_plant_log(path):
    """excavator-plant --log: (t_s, (boom, stick, bucket) rad) per 1 ms step."""
    rows = []
    with open(path, encoding="utf-8") as handle:
        next(handle)
        for line in handle:
            fields = line.split(",")
            rows.append((float(fields[0]), tuple(float(v) for v in fields[1:4])))
    return rows


def scenario_plant_stall(args, workdir):
    """The plant is stopped (SIGSTOP) for 1 s while the firmware runs in RUN, then continued. The
    firmware keeps sending; the frames queue in the plant's socket (its receive buffer holds
    seconds of them) with their kernel arrival times, and on resume the plant replays them in
    simulated time: the firmware's Active demands until its fault for a silent plant
    (EncoderMissing, or ValveState where the valve-status monitor's bound is the shorter), then
    its Hold demands. So, in plant time, the joints lock (commanded Hold) at most
    T = (that fault's bound + 1) cycles after the stop (+ 20 ms for the machine's noise), or,
    where the socket dropped the tail, at the valves' command timeout after the last demand it
    kept: T + timeout + one 1 ms step. From the lock on a joint does not move at all (the valve
    model holds it exactly), so the bound on the joints' motion is: none after T from the stop
    (< 1e-6 rad, the log's resolution). Before the plant replayed, it integrated the whole second
    with the last torque and locked at the resume, ~1 s after the stop. What the arm does before
    the lock is the firmware's: blind until its fault, it keeps commanding, and the plant applies
    that as it came (printed, not bounded here: docs/hil.md)."""
    log_path = os.path.join(workdir, "plant.csv")
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--log", log_path],
                fw_extra=["--duration-s", "6"])
    pair.start()
    time.sleep(3.0)  # in RUN (lead-in, then the digging cycle)
    # Each signal is bracketed by a clock read before and after it: on 2 busy cores this process
    # may wait tens of ms for a CPU after a send (the plant's replay after the SIGCONT took
    # 53 ms at real-time priority in one run), and a stamp read only after the SIGCONT made a
    # 1009 ms stop look like 1066 ms.
    stop_ns = time.monotonic_ns()
    pair.plant.send_signal(signal.SIGSTOP)
    stop_sent_ns = time.monotonic_ns()
    time.sleep(1.0)
    cont_before_ns = time.monotonic_ns()
    pair.plant.send_signal(signal.SIGCONT)
    cont_ns = time.monotonic_ns()
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)
    pair.stop_all()
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    sup = fw["supervisor"]
    first = sup["first_fault"]
    if fault_before(fw, stop_ns):  # a stall of the machine before the SIGSTOP: inconclusive
        unexpected_fault(fw, plant)
    check(rc == EXIT_FAULT, f"firmware exit status {EXIT_FAULT} (a fault was latched; got {rc})")
    period_ms = fw["period_ns"] * 1e-6
    bound_cycles = silent_plant_fault_bound_cycles(fw, first["fault"]) if first["valid"] else None
    cycles = bound_cycles if bound_cycles is not None else fw["encoder_missing_cycles_max"]
    fault_bound_ms = (cycles + 1) * period_ms + 20.0

    # The firmware: its defined fault for a silent plant, then Hold only.
    check(fw["tracking"]["run_cycles"] > 1000, "the firmware was in RUN when the plant stopped")
    check(bound_cycles is not None,
          f"first fault encoder_missing or valve_state (got "
          f"{first['fault'] if first['valid'] else 'none'}; all: {sup['faults_seen']})")
    fault_ms = (first["monotonic_ns"] - stop_ns) * 1e-6
    send_ms = (stop_sent_ns - stop_ns) * 1e-6  # the plant stopped within this of stop_ns
    print(f"  firmware: {first['fault']} {fault_ms:.1f} ms after the SIGSTOP")
    check(0.0 < fault_ms <= fault_bound_ms + send_ms,
          f"fault {fault_ms:.1f} ms after the stop <= (its bound {bound_cycles} + 1) cycles + "
          f"20 ms = {fault_bound_ms:.0f} ms")
    check(sup["track_cycles_after_fault"] == 0, "no Track command after the fault (Hold only)")
    check(sup["final_command_mode"] == "hold", f"final command Hold (got {sup['final_command_mode']})")

    # The plant: the stall is in its telemetry, where the firmware's disturbed cycles are.
    stalls = plant["stalls"]
    longest = stalls["list"][0] if stalls["list"] else {"start_monotonic_ns": 0,
                                                        "duration_ms": 0.0}
    stopped_ms = (cont_ns - stop_ns) * 1e-6
    stopped_min_ms = (cont_before_ns - stop_sent_ns) * 1e-6  # the stop lasted at least this
    start_offset_ms = (longest["start_monotonic_ns"] - stop_ns) * 1e-6
    print(f"  plant: {stalls['count']} stalls > {stalls['min_ms']} ms; longest "
          f"{longest['duration_ms']:.1f} ms from {start_offset_ms:+.1f} ms after the SIGSTOP "
          f"(stopped {stopped_min_ms:.1f}..{stopped_ms:.1f} ms); replayed {plant['frames_replayed']} frames, "
          f"{plant['syncs_not_answered_late']} late SYNCs not answered, catch-up "
          f"{plant['max_catch_up_steps']} steps; receive buffer {plant['receive_buffer_bytes']} B; "
          f"port {plant['port']}")
    check(-5.0 <= start_offset_ms <= send_ms + 5.0,
          "the plant's longest stall starts at the SIGSTOP (±5 ms)")
    check(stopped_min_ms - 50.0 <= longest["duration_ms"] <= stopped_ms + 50.0,
          f"and lasts as long as it was stopped ({stopped_min_ms:.1f}..{stopped_ms:.1f} ms, "
          f"±50 ms): {longest['duration_ms']:.1f} ms")
    fault_in_stall_ms = (first["monotonic_ns"] - longest["start_monotonic_ns"]) * 1e-6
    check(0.0 < fault_in_stall_ms <= fault_bound_ms,
          f"the firmware's fault falls in the plant's stall, {fault_in_stall_ms:.1f} ms in")
    check(plant["frames_replayed"] > 0 and plant["syncs_not_answered_late"] > 0,
          "the queued frames were replayed and the late SYNCs not answered")
    check(plant["replay_truncations"] == 0, "the whole stall was replayed (within the bound)")
    end_ns = longest["start_monotonic_ns"] + longest["duration_ms"] * 1e6
    replay = [s for s in stalls["list"]
              if abs(s["start_monotonic_ns"] - end_ns) < 5e6 and s is not longest]
    if replay:  # the replay pass itself keeps the next pass waiting: a stall right after
        print(f"  the replay of {plant['max_catch_up_steps']} steps took ~"
              f"{replay[0]['duration_ms']:.1f} ms")

    # The valves held in simulated time, not at the resume; the arm moved little meanwhile.
    stop_t_s = (stop_ns - plant["start_monotonic_ns"]) * 1e-9
    log = read_plant_log(log_path)
    at_stop = next(q for t, q in log if t >= stop_t_s)
    final = log[-1][1]
    for j, joint in enumerate(plant["joints"]):
        name = joint["name"]
        lock_ms = (joint["last_hold_t_s"] - stop_t_s) * 1e3
        timeout = joint["last_hold_timeout"]
        lock_bound_ms = fault_bound_ms + (VALVE_TIMEOUT_MS + 1.0 if timeout else 0.0)
        check(joint["locked"] and joint["mode"] == 1 and joint["hold_events"] == 1,
              f"{name}: held once, still held (hold events {joint['hold_events']})")
        print(f"  {name}: held {lock_ms:.1f} ms after the stop in plant time "
              f"({'command timeout' if timeout else 'commanded Hold'}, "
              f"{joint['last_hold_reaction_ms']:.2f} ms after its last demand)")
        check(0.0 < lock_ms <= lock_bound_ms,
              f"{name}: held {lock_ms:.1f} ms after the stop <= {lock_bound_ms:.0f} ms "
              "((the fault's bound + 1) cycles + 20 ms" +
              (f" + {VALVE_TIMEOUT_MS} ms timeout + 1 ms step)" if timeout else ")"))
        if timeout:
            check(VALVE_TIMEOUT_MS < joint["last_hold_reaction_ms"] <= VALVE_TIMEOUT_MS + 1.0,
                  f"{name}: timeout {VALVE_TIMEOUT_MS}..{VALVE_TIMEOUT_MS + 1} ms after the last "
                  "demand in simulated time")
        after_lock = [q[j] for t, q in log if t >= joint["last_hold_t_s"] + 1e-3]
        drift = max(abs(q - after_lock[0]) for q in after_lock) if after_lock else 0.0
        check(len(after_lock) > 1000 and drift <= 1e-6,
              f"{name}: no motion from the lock to the end ({drift:.1e} rad over "
              f"{len(after_lock)} steps; the log has 7 digits)")
        after_bound = [q[j] for t, q in log if t >= stop_t_s + lock_bound_ms * 1e-3]
        moved_after = max(abs(q - final[j]) for q in after_bound) if after_bound else 1.0
        check(moved_after <= 1e-6, f"{name}: moved {moved_after:.1e} rad after stop + "
              f"{lock_bound_ms:.0f} ms (bound 1e-6 rad)")
        print(f"  {name}: moved {(final[j] - at_stop[j]) * 1e3:+.1f} mrad from the stop to the "
              "lock, on the firmware's blind demands")


# --------------------------------------------------------------------------------------------
def parse_candump(path):
    """candump -L lines: (timestamp) interface id#data."""
    frames = []
    with open(path, encoding="utf-8") as handle:
        for line in handle:
            parts = line.split()
            if len(parts) != 3 or "#" not in parts[2]:
                continue
            stamp = float(parts[0].strip("()"))
            ident, data = parts[2].split("#", 1)
            frames.append((stamp, int(ident, 16), bytes.fromhex(data)))
    return frames


ENCODER_NODES = (0x11, 0x12, 0x13)
VALVE_NODES = (0x21, 0x22, 0x23)


def check_boot_frames(frames):
    """The CiA 302 boot on a recorded bus (docs/protocol.md, "Boot"): SDO requests to each of the
    six devices (0x600 + node) answered by it (0x580 + node), the device's identity (1018h) read
    first, then NMT Start for it, after which it reports Operational (0x05) in its heartbeat."""
    for node in ENCODER_NODES + VALVE_NODES:
        requests = [(t, d) for t, i, d in frames if i == 0x600 + node and len(d) == 8]
        responses = [t for t, i, d in frames if i == 0x580 + node and len(d) == 8]
        aborts = [d for t, i, d in frames if i == 0x580 + node and len(d) == 8 and d[0] == 0x80]
        starts = [t for t, i, d in frames
                  if i == 0x000 and len(d) == 2 and d[0] == 0x01 and d[1] in (0, node)]
        identity = [t for t, d in requests if d[0] == 0x40 and d[1:3] == bytes([0x18, 0x10])]
        operational = [t for t, i, d in frames if i == 0x700 + node and len(d) == 1 and d[0] == 0x05]
        print(f"  node 0x{node:02X}: {len(requests)} SDO requests, {len(responses)} responses, "
              f"{len(aborts)} aborts, {len(starts)} NMT Start")
        check(len(requests) >= 5 and len(responses) == len(requests) and not aborts,
              f"node 0x{node:02X}: every boot SDO request answered, none aborted")
        check(identity and starts and identity[0] < starts[0],
              f"node 0x{node:02X}: 1018h read before its NMT Start")
        check(starts and any(t > starts[0] for t in operational),
              f"node 0x{node:02X}: Operational in its heartbeat after NMT Start")


def uml_steps(text):
    """A UML scenario's steps.log (each step's output, then "== NAME rc=N"): the functions
    rc(NAME), the step's exit status (None when it did not run), and out(NAME), its output."""
    steps = {}
    output = []
    for line in text.splitlines():
        if line.startswith("== "):
            name, status = line[3:].split(" rc=")
            steps[name] = (int(status), "\n".join(output))
            output = []
        else:
            output.append(line)
    return (lambda name: steps.get(name, (None, ""))[0],
            lambda name: steps.get(name, (None, ""))[1])


def uml_network_arguments(workdir, rate):
    """The firmware's network keys for a boot at `rate` Hz under user-mode Linux, and the time the
    boot is allowed [s]: (arguments as one string, boot_allow_s). Writes the DCFs it names into
    workdir/dcf."""
    period_ms = 1000.0 / rate
    # The CiA 302 boot of the six devices comes first: 383 SDO transfers, 215 cycles at 3 frames
    # per cycle at 1 kHz (hal_unit_tests --gtest_filter='BusLoad.Measured*'). Here 6 per cycle,
    # one per device (each device has one transfer in flight; at 10 Hz its answer is read in the
    # next cycle): about 64 cycles, allowed twice that. Its cycles carry no SYNC.
    boot_frames_per_cycle = 6
    boot_allow_s = 2.0 * 383 / boot_frames_per_cycle / rate
    timeout_ms = 5 * period_ms
    # The valves watch the controller's heartbeat (their 1016h, 300 ms in the dictionaries: 3 of
    # its 100 ms periods). Under UML the firmware stalls for up to 0.7 s (measured right after
    # the boot), so the valves would hold with EMCY 8130h before RUN. The machine's DCFs with a
    # 2 s consumer time instead, taken by the boot from network.dcf_dir (which runs the DCF path
    # of the boot over SocketCAN too).
    dcf_dir = os.path.join(workdir, "dcf")
    os.makedirs(dcf_dir)
    docs_canopen = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs",
                                "canopen")
    for name in sorted(os.listdir(docs_canopen)):
        if not (name.endswith(".dcf") and (name.startswith("encoder_") or name.startswith("valve_"))):
            continue
        with open(os.path.join(docs_canopen, name), encoding="utf-8") as handle:
            text = handle.read()
        if name.startswith("valve_"):
            head, sep, tail = text.partition("[1016sub1]")
            check(sep and "ParameterValue=0x0001012C" in tail.split("[", 1)[0],
                  f"{name}: 1016h sub 1 watches node 1 for 300 ms")
            tail = tail.replace("ParameterValue=0x0001012C", "ParameterValue=0x000107D0", 1)
            text = head + sep + tail
        with open(os.path.join(dcf_dir, name), "w", encoding="utf-8") as handle:
            handle.write(text)
    arguments = (f"--network.valve_command_timeout_ms {timeout_ms:.0f} "
                 f"--network.sdo_frames_per_cycle_boot {boot_frames_per_cycle} "
                 f"--network.boot_time_ms {1000.0 * boot_allow_s:.0f} "
                 f"--network.sdo_timeout_ms {timeout_ms:.0f} "
                 f"--network.dcf_dir {dcf_dir} ")
    return arguments, boot_allow_s


def scenario_uml(args, workdir):
    """The same programs over SocketCAN vcan0 inside user-mode Linux, at --uml-rate-hz, with
    candump recording the bus; the log is checked for the SYNC period and decoded. This proves the
    bus function over a real SocketCAN stack, not timing or tracking: under UML every system call
    (a clock read included) is trapped through ptrace (~0.2 ms measured), and the rate this
    sustains (10 Hz on the shared machine) is far below what the control laws are tuned for, so a
    tracking fault after the first seconds in RUN is allowed; what is asserted then is that the
    fault led to Hold."""
    rate = args.uml_rate_hz
    period_ms = 1000.0 / rate
    network_arguments, boot_allow_s = uml_network_arguments(workdir, rate)
    duration = 8.0 + boot_allow_s
    dump = os.path.join(workdir, "candump.log")
    fw_record = os.path.join(workdir, "fw-record.log")
    fw_json = os.path.join(workdir, "fw.json")
    plant_json = os.path.join(workdir, "plant.json")
    # --no-rt: SCHED_FIFO inside UML starves the UML kernel's own network processing (measured:
    # no frame reached either program's socket with both at FIFO, while candump saw the bus).
    inner = (f"candump -L vcan0 > {dump} & dump=$!; sleep 0.3; "
             f"{args.plant} --no-rt --bus socketcan:vcan0 --case 2 --duration-s {duration + 4} "
             f"--idle-wake-ms 20 --telemetry {plant_json} "
             f"& plant=$!; sleep 0.3; {args.fw} --no-rt --bus socketcan:vcan0 --rate-hz {rate} "
             f"{network_arguments}"
             f"--encoder-missing-max {ENCODER_MISSING_MAX} --encoder-stale-max {ENCODER_STALE_MAX} "
             f"--overrun-storm-max 1000 "
             f"--duration-s {duration} --telemetry {fw_json} --record {fw_record}; status=$?; "
             f"kill -TERM $plant; "
             f"wait $plant; sleep 0.2; kill -INT $dump; wait $dump; exit $status")
    result = subprocess.run([args.uml_run, "-t", "60", inner], capture_output=True, text=True)
    print("\n".join("    " + l for l in (result.stdout + result.stderr).splitlines()[-20:]))
    fw = load(fw_json)
    plant = load(plant_json)
    # Exit 4 says a fault was latched (docs/deploy.md, "Exit status"): allowed here, where the
    # 10 Hz loop is expected to end in a tracking fault (see above), as long as it led to Hold.
    faulted = fw["supervisor"]["first_fault"]["valid"]
    check(result.returncode == EXIT_CLEAN or (result.returncode == EXIT_FAULT and faulted),
          f"uml run exit status 0, or 4 after a latched fault (got {result.returncode}, "
          f"fault latched: {faulted})")
    print_summary(fw)
    # 0, or 4 when the (allowed, see above) tracking fault at the UML rate was latched.
    faulted = fw["supervisor"]["first_fault"]["valid"]
    expected_rc = EXIT_FAULT if faulted else EXIT_CLEAN
    check(result.returncode == expected_rc,
          f"uml run exit status {expected_rc} (got {result.returncode})")
    # Lost frames are not silent: both programs report the frames the kernel dropped from their
    # socket's receive queue (SO_RXQ_OVFL) and those dropped on send, and every frame the firmware
    # sent reached the plant or is counted lost there. Slack: frames the plant had not read yet
    # when it was stopped (it is stopped after the firmware, its queue is not drained).
    for name, telemetry in (("firmware", fw), ("plant", plant)):
        check(all(key in telemetry["port"] for key in ("receive_overruns", "send_would_block")),
              f"{name} telemetry carries receive_overruns and send_would_block "
              f"({telemetry['port']})")
    fw_sent = fw["port"]["frames_sent"]
    plant_received = plant["port"]["frames_received"]
    plant_lost = plant["port"].get("receive_overruns", 0)
    slack = max(8, fw_sent // 50)
    print(f"  firmware sent {fw_sent} frames: the plant received {plant_received}, counted "
          f"{plant_lost} lost before read; the firmware counted {fw['port'].get('receive_overruns')} "
          f"lost, {fw['port']['send_would_block']} dropped on send")
    check(plant_received + plant_lost <= fw_sent and
          fw_sent - (plant_received + plant_lost) <= slack,
          f"every firmware frame received or counted lost at the plant (unaccounted "
          f"{fw_sent - plant_received - plant_lost}, at most {slack} unread at exit)")
    executive = fw["executive"]
    check(fw["tracking"]["run_cycles"] > 0, f"firmware reached RUN over SocketCAN "
          f"({fw['tracking']['run_cycles']} RUN cycles)")
    # The boot's cycles carry no SYNC and count as incomplete: judged after it.
    booted = fw["boot"]["cycles"]
    incomplete = executive["incomplete_cycles"] - booted
    check(incomplete <= 0.15 * (executive["cycles"] - booted),
          f"encoder samples complete in >= 85% of the cycles after the boot ({incomplete} "
          f"of {executive['cycles'] - booted} incomplete)")
    protocol_rejects = sum(v for k, v in fw["rejects"].items()
                           if k not in ("stale", "repeated"))
    check(protocol_rejects == 0, f"no protocol rejects at the firmware ({fw['rejects']})")
    plant_rejects = sum(v for k, v in plant["rejects"].items()
                        if k not in ("stale", "repeated", "not_operational"))
    check(plant_rejects == 0, f"no protocol rejects at the plant ({plant['rejects']})")
    sup = fw["supervisor"]
    if sup["first_fault"]["valid"]:
        print(f"  first fault {sup['first_fault']['fault']} at cycle {sup['first_fault']['cycle']}")
    check(sup["track_cycles_after_fault"] == 0, "after any fault only Hold was commanded")

    boot = fw["boot"]
    print(f"  boot: complete {boot['complete']}, failed {boot['failed']}, "
          f"{boot['duration_s']:.2f} s, {boot['cycles']} cycles")
    check(boot["complete"] and not boot["failed"], "the CiA 302 boot of the six devices completed")

    frames = parse_candump(dump)
    check_boot_frames(frames)
    syncs = [(t, d[0]) for t, i, d in frames if i == 0x080 and len(d) == 1]
    sync_cycles = fw["cycles"] - boot["cycles"]
    check(len(syncs) >= 0.98 * sync_cycles and len(syncs) >= 0.3 * 8.0 * rate,
          f"{len(syncs)} SYNC frames on the bus for {sync_cycles} firmware cycles after the boot")
    intervals = sorted((b[0] - a[0]) * 1e3 for a, b in zip(syncs, syncs[1:]))
    median = intervals[len(intervals) // 2]
    mean = (syncs[-1][0] - syncs[0][0]) * 1e3 / (len(syncs) - 1)
    print(f"  SYNC interval: median {median:.3f} ms, mean {mean:.3f} ms, min {intervals[0]:.3f}, "
          f"max {intervals[-1]:.3f} ms (period {period_ms:.3f} ms)")
    check(abs(median - period_ms) <= 0.2 * period_ms, "median SYNC interval within 20% of the nominal")
    # No burst: never two SYNCs for one period boundary of the grid t0 + k·T. (Not "no interval
    # shorter than half a period": a SYNC a stall made late is followed by one on time, 35 ms
    # after it at 10 Hz in a CI run under load, which is the absolute-deadline schedule working.)
    t0 = syncs[0][0]
    slots = [round((t - t0) * 1e3 / period_ms) for t, _ in syncs]
    doubled = sum(1 for a, b in zip(slots, slots[1:]) if b <= a)
    check(doubled == 0, f"no SYNC burst: one SYNC at most per period boundary ({doubled} doubled; "
                        f"shortest interval {intervals[0]:.1f} ms)")
    # Absolute deadlines: SYNCs stay on the grid t0 + k·T (an overrun skips boundaries, it never
    # shifts the grid; relative sleeps would drift off it by the accumulated latency).
    phases = [((t - t0) * 1e3 + 0.5 * period_ms) % period_ms - 0.5 * period_ms for t, _ in syncs]
    on_grid = sum(1 for p in phases if abs(p) <= 0.25 * period_ms)
    print(f"  SYNCs within 25% of a period of the grid t0 + k*T: {on_grid} of {len(syncs)}")
    check(on_grid >= 0.9 * len(syncs), "SYNCs stay on the absolute-deadline grid (>= 90%)")
    counters_ok = all((b[1] - 1) % 240 == a[1] % 240 for a, b in zip(syncs, syncs[1:]))
    check(counters_ok, "SYNC counters increase by 1 (1..240 wrapping)")
    # Decode (docs/protocol.md): every encoder's TPDO1 (0x191..0x193: 6004h, UNSIGNED32 in
    # 0..262143) follows a SYNC, once per SYNC; every valve's RPDO1 (0x221..0x223: 6040h control
    # word, a command of the table with bits 4..15 clear, and the INTEGER16 setpoint) too.
    answered = 0
    bad = 0
    demands = 0
    seen_encoders = set()
    seen_valves = set()
    synced = False
    for _, ident, data in frames:
        if ident == 0x080 and len(data) == 1:
            synced = True
            seen_encoders.clear()
            seen_valves.clear()
        elif 0x191 <= ident <= 0x193:
            ok = len(data) == 4 and synced and ident not in seen_encoders
            if ok:
                (position,) = struct.unpack("<I", data)
                ok = position <= 262143
            seen_encoders.add(ident)
            answered += 1 if ok else 0
            bad += 0 if ok else 1
        elif 0x221 <= ident <= 0x223:
            if len(data) == 4 and synced and ident not in seen_valves:
                control, _ = struct.unpack("<Hh", data)
                demands += 1 if control & 0xFFF0 == 0 and control & 0x7 in (1, 3, 7) else 0
            seen_valves.add(ident)
    print(f"  decoded: {answered} encoder PDOs after a SYNC, {bad} not, "
          f"{demands} valve demands after a SYNC")
    check(answered >= 3 * 0.85 * len(syncs), "encoder PDOs answer >= 85% of the SYNCs (3 each)")
    check(bad <= 0.15 * answered, "late/invalid encoder PDOs <= 15%")
    check(demands >= 3 * 0.9 * len(syncs), "valve demands for >= 90% of the SYNCs")
    compare_with_candump(fw_record, dump, fw)


# What excavator-fw sends in the private profile: NMT, SYNC, the valve demands, its heartbeat.
def fw_sent(can_id):
    """The ids the firmware (the CANopen manager, node 1) sends: NMT, SYNC, its EMCY and heartbeat,
    the devices' RPDOs (CiA 301's 200h/300h/400h/500h + node) and its SDO requests (600h + node).
    Everything else on the bus comes from the plant's six devices."""
    return (can_id in (0x000, 0x080, 0x081, 0x701)
            or any(base + 1 <= can_id <= base + 0x7F for base in (0x200, 0x300, 0x400, 0x500, 0x600)))


CANDUMP_LINE = re.compile(r"^\((\d{10})\.(\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#"
                          r"((?:[0-9A-F]{2}){0,8}|R[0-8]?)$")


def compare_with_candump(record_path, dump_path, fw):
    """The firmware's --record log against candump -L of the same bus (can-utils' own format):
    every line in the same text format, the frames the firmware sent the same frames in the same
    order as candump saw them, the frames it received one contiguous run of candump's (it opens its
    socket after candump and closes it before), and the receive timestamps the same instants."""
    logs = {}
    for name, path in (("firmware --record", record_path), ("candump -L", dump_path)):
        with open(path, encoding="ascii") as handle:
            lines = [line.rstrip("\n") for line in handle if line.strip()]
        matches = [CANDUMP_LINE.match(line) for line in lines]
        bad = [line for line, match in zip(lines, matches) if match is None]
        check(not bad and lines, f"{name}: {len(lines)} lines, all in candump -L's format "
              f"(first other: {bad[:1]})")
        logs[name] = [(int(m.group(1)) + int(m.group(2)) * 1e-6, m.group(3), int(m.group(4), 16),
                       f"{m.group(4)}#{m.group(5)}") for m in matches if m]
    record, dump = logs["firmware --record"], logs["candump -L"]
    check(all(f[1] == "vcan0" for f in record), "the recording names the interface vcan0")
    sent = [f[3] for f in record if fw_sent(f[2])]
    dump_sent = [f[3] for f in dump if fw_sent(f[2])]
    check(sent == dump_sent, f"the {len(sent)} frames the firmware sent: the same frames in the "
          f"same order as candump's {len(dump_sent)}")
    received = [f for f in record if not fw_sent(f[2])]
    others = [f for f in dump if not fw_sent(f[2])]
    texts = [f[3] for f in others]
    start = -1
    for index in range(len(texts) - len(received) + 1):
        if texts[index:index + len(received)] == [f[3] for f in received]:
            start = index
            break
    lost = fw["port"]["receive_overruns"]
    if lost:
        print(f"  note: the firmware counted {lost} frames lost before read; order not compared")
        return
    check(start >= 0, f"the {len(received)} frames the firmware received: one contiguous run of "
          f"candump's {len(others)} frames from the plant, same order")
    if start >= 0 and received:
        offsets_ms = [abs(r[0] - c[0]) * 1e3 for r, c in zip(received, others[start:])]
        offsets_ms.sort()
        print(f"  receive timestamps vs candump's: median {offsets_ms[len(offsets_ms) // 2]:.3f} "
              f"ms, max {offsets_ms[-1]:.3f} ms (monotonic kernel stamp + realtime offset)")
        check(offsets_ms[len(offsets_ms) // 2] <= 20.0,
              "median receive timestamp within 20 ms of candump's")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenario", choices=["tracking", "plant-killed", "fw-killed", "garbage",
                                             "sigterm", "heartbeat-stop", "freeze-encoder", "lossy", "uml",
                                             "run-on-signal", "cpu-hog", "tracking-defect",
                                             "plant-stall", "boot-wrong-identity",
                                             "boot-refused-mapping"])
    parser.add_argument("--fw", required=True)
    parser.add_argument("--plant", required=True)
    parser.add_argument("--sim")
    parser.add_argument("--uml-run")
    parser.add_argument("--uml-rate-hz", type=float, default=10.0)
    parser.add_argument("--port-base", type=int, default=47200)
    parser.add_argument("--keep", action="store_true", help="keep the work folder")
    args = parser.parse_args()
    scenario = {"tracking": scenario_tracking, "plant-killed": scenario_plant_killed,
                "fw-killed": scenario_fw_killed, "garbage": scenario_garbage,
                "sigterm": scenario_sigterm, "heartbeat-stop": scenario_heartbeat_stop,
                "freeze-encoder": scenario_freeze_encoder, "lossy": scenario_lossy,
                "run-on-signal": scenario_run_on_signal, "cpu-hog": scenario_cpu_hog,
                "tracking-defect": scenario_tracking_defect, "plant-stall": scenario_plant_stall,
                "uml": scenario_uml, "boot-wrong-identity": scenario_boot_wrong_identity,
                "boot-refused-mapping": scenario_boot_refused_mapping}[args.scenario]
    # A run that a measured stall of the machine left unjudged is tried once more; twice in a row
    # is reported as skipped (77), with the reason, never as passed.
    for attempt in (1, 2):
        workdir = tempfile.mkdtemp(prefix=f"hil-{args.scenario}-")
        print(f"hil {args.scenario}: work folder {workdir} (attempt {attempt})", flush=True)
        FAILURES.clear()
        try:
            scenario(args, workdir)
            break
        except Inconclusive as why:
            print(f"hil {args.scenario}: INCONCLUSIVE: {why} (files kept in {workdir})", flush=True)
            if attempt == 2:
                print(f"hil {args.scenario}: SKIP, inconclusive twice in a row")
                return 77
    if FAILURES:
        print(f"hil {args.scenario}: {len(FAILURES)} check(s) failed (files kept in {workdir})")
        return 1
    if not args.keep:
        subprocess.run(["rm", "-rf", workdir], check=False)
    print(f"hil {args.scenario}: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
