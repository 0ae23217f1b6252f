#!/usr/bin/python3
"""Hardware-in-the-loop tests: excavator-fw and excavator-plant as two processes that talk only
CAN, over the UDP tunnel on 127.0.0.1 (label hil) or over vcan0 inside user-mode Linux (label
uml). Each scenario starts the programs (subprocess = posix_spawn/fork+exec), lets them run,
injects its fault, and asserts on the JSON telemetry both programs write at exit. The bounds and
what they measured are in docs/hil.md.

Usage: hil_test.py SCENARIO --fw PATH --plant PATH [--sim PATH] [--port-base N] [--uml-run PATH]
Scenarios: tracking, plant-killed, fw-killed, garbage, sigterm, heartbeat-stop, freeze-encoder,
lossy, uml
"""
import argparse
import json
import math
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time

FAILURES = []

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


def check(condition, message):
    status = "ok  " if condition else "FAIL"
    print(f"  [{status}] {message}", flush=True)
    if not condition:
        FAILURES.append(message)


def load(path):
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


class Pair:
    """The two programs over the UDP tunnel: firmware on port_base, plant on port_base + 1."""

    def __init__(self, args, workdir, plant_extra=(), fw_extra=()):
        self.args = args
        self.workdir = workdir
        fw_port, plant_port = args.port_base, args.port_base + 1
        self.fw_json = os.path.join(workdir, "fw.json")
        self.plant_json = os.path.join(workdir, "plant.json")
        self.plant_cmd = [args.plant, "--bus", f"udp:{plant_port}:{fw_port}", "--case", "2",
                          "--telemetry", self.plant_json,
                          "--command-timeout-ms", str(VALVE_TIMEOUT_MS), *plant_extra]
        self.fw_cmd = [args.fw, "--bus", f"udp:{fw_port}:{plant_port}", "--controller",
                       "adaptive", "--telemetry", self.fw_json,
                       "--encoder-missing-max", str(ENCODER_MISSING_MAX),
                       "--overrun-storm-max", str(OVERRUN_STORM_MAX),
                       "--encoder-stale-max", str(ENCODER_STALE_MAX), *fw_extra]
        self.plant = None
        self.fw = None

    def start(self):
        print("  plant:", " ".join(self.plant_cmd), flush=True)
        print("  fw:   ", " ".join(self.fw_cmd), flush=True)
        self.plant_log = open(os.path.join(self.workdir, "plant.err"), "w", encoding="utf-8")
        self.fw_log = open(os.path.join(self.workdir, "fw.err"), "w", encoding="utf-8")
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


def print_summary(fw):
    print(f"  firmware: {fw['cycles']} cycles, overruns {fw['overruns']}, incomplete "
          f"{fw['executive']['incomplete_cycles']}, wake p99 <= {fw['wake_latency']['p99']} us, "
          f"max {fw['wake_latency']['max']:.0f} us, sensor-to-actuator p99 <= "
          f"{fw['sensor_to_actuator']['p99']} us, state {fw['supervisor']['final_state']}, "
          f"faults {fw['supervisor']['faults_seen']}, rt {fw['realtime']['fifo']}")


# --------------------------------------------------------------------------------------------
def scenario_tracking(args, workdir):
    """Paper case 2, adaptive law, 2 digging cycles at 1 kHz; compared with excavator-sim."""
    cycles = 2
    sim_out = os.path.join(workdir, "lockstep")
    subprocess.run([args.sim, "--case", "2", "--controller", "adaptive", "--cycles", str(cycles),
                    "--out", sim_out, "--no-plot"], check=True, stdout=subprocess.DEVNULL)
    lockstep = load(os.path.join(sim_out, "results.json"))["runs"][0]
    lock_max = lockstep["max_abs_error_rad"]
    print(f"  lockstep case 2 adaptive: max |e| after the first cycle = {lock_max}")

    pair = Pair(args, workdir, plant_extra=["--duration-s", "90"],
                fw_extra=["--cycles", str(cycles), "--end-after-trajectory", "--duration-s", "80"])
    pair.start()
    rc = pair.wait(pair.fw, 100)
    pair.stop_all()
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    print_summary(fw)
    plant = load(pair.plant_json)
    print(f"  plant: longest stall {plant['max_catch_up_steps']} ms (steps integrated at once)")
    tracking = fw["tracking"]
    window = fw["tracking_after_first_cycle"]
    check(tracking["trajectory_done"], "the whole trajectory ran in RUN")
    check(fw["loop_heap_allocations"] == 0,
          f"no heap allocation in the real-time loop (got {fw['loop_heap_allocations']})")
    check(fw["supervisor"]["faults_seen"] == [], "no supervisor fault")
    check(fw["supervisor"]["final_state"] == "STOPPED", "final state STOPPED")
    expected_cycles = 12.0 * 1000 * (cycles - 1)
    check(window["cycles"] >= 0.9 * expected_cycles,
          f"error window covers >= 90% of {expected_cycles:.0f} cycles (got {window['cycles']})")
    for j, name in enumerate(("boom", "stick", "bucket")):
        hil = window["max_abs_error_rad"][j]
        bound = 2.0 * lock_max[j] + 1.0e-3
        check(hil <= bound, f"{name}: max |e| {hil:.5f} rad <= 2 x lockstep {lock_max[j]:.5f} + "
              f"1 mrad = {bound:.5f} rad (ratio {hil / lock_max[j]:.2f})")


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
    check(pair.fw.returncode == 0, f"firmware exit status 0 after SIGTERM (got {pair.fw.returncode})")
    fw = load(pair.fw_json)
    print_summary(fw)
    sup = fw["supervisor"]
    first = sup["first_fault"]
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
    pair = Pair(args, workdir, plant_extra=["--duration-s", "30", "--command-timeout-ms", "10"],
                fw_extra=["--duration-s", "30"])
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
        foreign.sendto(cannelloni_garbage(rng), ("127.0.0.1", args.port_base))
        sent_foreign += 1
        time.sleep(0.005)
    foreign.close()
    rc = pair.wait(pair.fw, 15)
    pair.plant.send_signal(signal.SIGTERM)  # garbage sent after the firmware exited is lost
    pair.stop_all()
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    garbage = plant["faults"]["garbage_sent"]
    rejects = fw["rejects"]
    protocol_rejects = sum(v for k, v in rejects.items()
                           if k not in ("stale_counter", "repeated_counter"))
    print(f"  garbage frames sent {garbage}; firmware rejects {rejects}")
    check(garbage > 5000, f"the plant sent garbage frames ({garbage})")
    # All but those in flight when the firmware exited (a few ms at 2 per ms).
    check(0.98 * garbage <= protocol_rejects <= garbage,
          f"every garbage frame that arrived was rejected: {protocol_rejects} of {garbage}")
    check(fw["port"]["receive_errors"] >= sent_foreign,
          f"{sent_foreign} foreign datagrams dropped by the tunnel (receive_errors "
          f"{fw['port']['receive_errors']})")
    check(fw["supervisor"]["faults_seen"] == [], "no supervisor fault")
    check(fw["tracking"]["run_cycles"] > 3000, f"stayed in RUN ({fw['tracking']['run_cycles']} cycles)")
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
    check(rc == 0, f"firmware exit status 0 (got {rc}) after {exit_s * 1e3:.0f} ms")
    fw = load(pair.fw_json)
    print_summary(fw)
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
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    print_summary(fw)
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
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    print_summary(fw)
    sup = fw["supervisor"]
    first = sup["first_fault"]
    check(fw["realtime"]["fifo"], "firmware ran SCHED_FIFO (the hog outranks it only then)")
    # The starved loop trips OverrunStorm, or first its consequence, TrackingError (the arm drifts
    # while the law runs 1 cycle in 4; seen under TSan): both are defined faults that hold.
    check(first["valid"] and first["fault"] in ("overrun_storm", "tracking_error"),
          f"first fault is overrun_storm or tracking_error "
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
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    first = fw["supervisor"]["first_fault"]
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
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    print_summary(fw)
    first = fw["supervisor"]["first_fault"]
    print(f"  first fault {first['fault']} (joint {first['index']}) at {first['t_s']:.3f} s")
    check(first["valid"] and first["fault"] in ("tracking_error", "saturation", "joint_limit"),
          f"a tracking/saturation/joint-limit fault stopped the arm (got {first['fault']})")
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
    check(rc == 0, f"firmware exit status 0 (got {rc})")
    fw = load(pair.fw_json)
    plant = load(pair.plant_json)
    print_summary(fw)
    print(f"  plant: dropped {plant['faults']['dropped']}, delayed {plant['faults']['delayed']}")
    check(plant["faults"]["dropped"] > 100, "frames were dropped")
    check(fw["executive"]["incomplete_cycles"] >= 0.5 * plant["faults"]["dropped"] / 3,
          "the drops show as incomplete cycles")
    check(fw["supervisor"]["faults_seen"] == [], f"no fault ({fw['supervisor']['faults_seen']})")
    check(fw["tracking"]["run_cycles"] > 4000, "stayed in RUN")
    check(max(fw["tracking"]["max_abs_error_rad"]) < 0.15, "tracking error within the bound")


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
    duration = 8.0
    dump = os.path.join(workdir, "candump.log")
    fw_json = os.path.join(workdir, "fw.json")
    plant_json = os.path.join(workdir, "plant.json")
    timeout_ms = 5 * period_ms
    # --no-rt: SCHED_FIFO inside UML starves the UML kernel's own network processing (measured:
    # no frame reached either program's socket with both at FIFO, while candump saw the bus).
    inner = (f"candump -L vcan0 > {dump} & dump=$!; sleep 0.3; "
             f"{args.plant} --no-rt --bus socketcan:vcan0 --case 2 --duration-s {duration + 4} "
             f"--idle-wake-ms 20 --command-timeout-ms {timeout_ms:.0f} --telemetry {plant_json} "
             f"& plant=$!; sleep 0.3; {args.fw} --no-rt --bus socketcan:vcan0 --rate-hz {rate} "
             f"--encoder-missing-max {ENCODER_MISSING_MAX} --encoder-stale-max {ENCODER_STALE_MAX} "
             f"--overrun-storm-max 1000 "
             f"--duration-s {duration} --telemetry {fw_json}; status=$?; kill -TERM $plant; "
             f"wait $plant; sleep 0.2; kill -INT $dump; wait $dump; exit $status")
    result = subprocess.run([args.uml_run, "-t", "60", inner], capture_output=True, text=True)
    print("\n".join("    " + l for l in (result.stdout + result.stderr).splitlines()[-20:]))
    check(result.returncode == 0, f"uml run exit status 0 (got {result.returncode})")
    fw = load(fw_json)
    plant = load(plant_json)
    print_summary(fw)
    executive = fw["executive"]
    check(fw["tracking"]["run_cycles"] > 0, f"firmware reached RUN over SocketCAN "
          f"({fw['tracking']['run_cycles']} RUN cycles)")
    check(executive["incomplete_cycles"] <= 0.15 * executive["cycles"],
          f"encoder samples complete in >= 85% of the cycles ({executive['incomplete_cycles']} "
          f"of {executive['cycles']} incomplete)")
    protocol_rejects = sum(v for k, v in fw["rejects"].items()
                           if k not in ("stale_counter", "repeated_counter"))
    check(protocol_rejects == 0, f"no protocol rejects at the firmware ({fw['rejects']})")
    plant_rejects = sum(v for k, v in plant["rejects"].items()
                        if k not in ("stale_counter", "repeated_counter", "not_operational"))
    check(plant_rejects == 0, f"no protocol rejects at the plant ({plant['rejects']})")
    sup = fw["supervisor"]
    if sup["first_fault"]["valid"]:
        print(f"  first fault {sup['first_fault']['fault']} at cycle {sup['first_fault']['cycle']}")
    check(sup["track_cycles_after_fault"] == 0, "after any fault only Hold was commanded")

    frames = parse_candump(dump)
    syncs = [(t, d[0]) for t, i, d in frames if i == 0x080 and len(d) == 1]
    check(len(syncs) >= 0.98 * fw["cycles"] and len(syncs) >= 0.3 * duration * rate,
          f"{len(syncs)} SYNC frames on the bus for {fw['cycles']} firmware cycles")
    intervals = sorted((b[0] - a[0]) * 1e3 for a, b in zip(syncs, syncs[1:]))
    median = intervals[len(intervals) // 2]
    mean = (syncs[-1][0] - syncs[0][0]) * 1e3 / (len(syncs) - 1)
    print(f"  SYNC interval: median {median:.3f} ms, mean {mean:.3f} ms, min {intervals[0]:.3f}, "
          f"max {intervals[-1]:.3f} ms (period {period_ms:.3f} ms)")
    check(abs(median - period_ms) <= 0.2 * period_ms, "median SYNC interval within 20% of the nominal")
    check(intervals[0] >= 0.5 * period_ms, "no SYNC burst (shortest interval >= half a period)")
    # Absolute deadlines: SYNCs stay on the grid t0 + k·T (an overrun skips boundaries, it never
    # shifts the grid; relative sleeps would drift off it by the accumulated latency).
    t0 = syncs[0][0]
    phases = [((t - t0) * 1e3 + 0.5 * period_ms) % period_ms - 0.5 * period_ms for t, _ in syncs]
    on_grid = sum(1 for p in phases if abs(p) <= 0.25 * period_ms)
    print(f"  SYNCs within 25% of a period of the grid t0 + k*T: {on_grid} of {len(syncs)}")
    check(on_grid >= 0.9 * len(syncs), "SYNCs stay on the absolute-deadline grid (>= 90%)")
    counters_ok = all((b[1] - 1) % 240 == a[1] % 240 for a, b in zip(syncs, syncs[1:]))
    check(counters_ok, "SYNC counters increase by 1 (1..240 wrapping)")
    # Decode: every encoder PDO answers the latest SYNC with a valid in-range position.
    last_sync = None
    answered = 0
    bad = 0
    demands = 0
    for _, ident, data in frames:
        if ident == 0x080 and len(data) == 1:
            last_sync = data[0]
        elif 0x191 <= ident <= 0x193:
            ok = len(data) == 6
            if ok:
                counts, status, counter = struct.unpack("<iBB", data)
                ok = (status & 0x01 and not status & 0xF8 and -131072 <= counts <= 131071
                      and counter == last_sync)
            answered += 1 if ok else 0
            bad += 0 if ok else 1
        elif 0x221 <= ident <= 0x223:
            if len(data) == 5:
                _, control, counter = struct.unpack("<hHB", data)
                demands += 1 if control & 0xFFFC == 0 and counter == last_sync else 0
    print(f"  decoded: {answered} encoder PDOs answering the current SYNC, {bad} not, "
          f"{demands} valve demands for the current SYNC")
    check(answered >= 3 * 0.85 * len(syncs), "encoder PDOs answer >= 85% of the SYNCs (3 each)")
    check(bad <= 0.15 * answered, "late/invalid encoder PDOs <= 15%")
    check(demands >= 3 * 0.9 * len(syncs), "valve demands for >= 90% of the SYNCs")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenario", choices=["tracking", "plant-killed", "fw-killed", "garbage",
                                             "sigterm", "heartbeat-stop", "freeze-encoder", "lossy", "uml",
                                             "run-on-signal", "cpu-hog"])
    parser.add_argument("--fw", required=True)
    parser.add_argument("--plant", required=True)
    parser.add_argument("--sim")
    parser.add_argument("--uml-run")
    parser.add_argument("--uml-rate-hz", type=float, default=10.0)
    parser.add_argument("--port-base", type=int, default=47200)
    parser.add_argument("--keep", action="store_true", help="keep the work folder")
    args = parser.parse_args()
    workdir = tempfile.mkdtemp(prefix=f"hil-{args.scenario}-")
    print(f"hil {args.scenario}: work folder {workdir}", flush=True)
    scenario = {"tracking": scenario_tracking, "plant-killed": scenario_plant_killed,
                "fw-killed": scenario_fw_killed, "garbage": scenario_garbage,
                "sigterm": scenario_sigterm, "heartbeat-stop": scenario_heartbeat_stop,
                "freeze-encoder": scenario_freeze_encoder, "lossy": scenario_lossy,
                "run-on-signal": scenario_run_on_signal, "cpu-hog": scenario_cpu_hog,
                "uml": scenario_uml}[args.scenario]
    scenario(args, workdir)
    if FAILURES:
        print(f"hil {args.scenario}: {len(FAILURES)} check(s) failed (files kept in {workdir})")
        return 1
    if not args.keep:
        subprocess.run(["rm", "-rf", workdir], check=False)
    print(f"hil {args.scenario}: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
