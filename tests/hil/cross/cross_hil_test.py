#!/usr/bin/env python3
"""Cross HIL test: the cross-built aarch64 excavator-fw, run under qemu-aarch64 (user mode), against
the host's excavator-plant over the UDP tunnel on 127.0.0.1 (docs/deploy.md, section 10).

It shows that the binary that goes into the Debian package runs the whole protocol and control loop:
boot-up heartbeats, NMT start, READY, RUN, and tracks the digging cycle within the supervisor's
bound. qemu-user translates the ARM code on the host; on a loaded 2-core build machine it may not
sustain 1 kHz, so the rate is a parameter (--rate-hz, default 250) and the assertions are about
function (states, tracking within the bound, no fault), never timing.

A fault that follows a stall the firmware or the plant measured (hil_test.py's rule, docs/hil.md
"Disturbances": a stall-caused fault of STALL_CONSEQUENCES) makes the run inconclusive: it is run
once more, and skipped when that is inconclusive too. Any other failure fails.

Exit status: 0 pass, 1 fail, 77 skipped (no cross-built firmware or no qemu-aarch64, or
inconclusive twice).
"""
import argparse
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time



def load_hil_test():
    """tests/hil/hil_test.py (its stall rule: explained_by_stall), from the folder above."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "hil_test.py")
    spec = importlib.util.spec_from_file_location("hil_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


hil_test = load_hil_test()

FAILURES = []


def check(condition, message):
    print(f"  [{'ok  ' if condition else 'FAIL'}] {message}", flush=True)
    if not condition:
        FAILURES.append(message)


def tail(path, lines=12):
    with open(path, encoding="utf-8", errors="replace") as handle:
        text = handle.read().strip().splitlines()
    return "\n".join("    " + line for line in text[-lines:])


def main():
    args, skip = arguments()
    if skip is not None:
        return skip
    for attempt in (1, 2):
        FAILURES.clear()
        status, reason = run_once(args)
        if reason is None:
            return status
        print(f"  inconclusive (attempt {attempt}): {reason}", flush=True)
    print(f"SKIPPED: inconclusive twice: {reason}")
    return 77


def arguments():
    """The command line, and 77 when the test cannot run here (else None)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fw", required=True, help="cross-built excavator-fw (aarch64)")
    parser.add_argument("--plant", required=True, help="host excavator-plant")
    parser.add_argument("--qemu", default="qemu-aarch64")
    parser.add_argument("--sysroot", default="/usr/aarch64-linux-gnu")
    parser.add_argument("--config", help="configuration file for the firmware (--config)")
    parser.add_argument("--rate-hz", type=float, default=250.0)
    parser.add_argument("--duration-s", type=float, default=8.0)
    parser.add_argument("--port-base", type=int, default=47510)
    args = parser.parse_args()

    if not os.path.isfile(args.fw) or shutil.which(args.qemu) is None:
        print(f"SKIP: needs the cross-built firmware {args.fw} (toolchain/dev cross aarch64) and "
              f"{args.qemu} (package qemu-user)")
        return args, 77
    return args, None


def run_once(args):
    """One run: (exit status, None), or (1, why) when it failed only through a stall-caused
    fault (inconclusive)."""
    qemu = shutil.which(args.qemu)
    machine = subprocess.run(["file", "-b", args.fw], capture_output=True, text=True).stdout \
        if shutil.which("file") else ""
    print(f"  firmware binary: {args.fw}: {machine.strip() or '(file(1) not installed)'}")
    if machine and "aarch64" not in machine and "ARM aarch64" not in machine:
        check(False, "the firmware under test is an aarch64 binary")
        return 1, None

    workdir = tempfile.mkdtemp(prefix="exc-cross-hil.")
    fw_json = os.path.join(workdir, "fw.json")
    plant_json = os.path.join(workdir, "plant.json")
    fw_port, plant_port = args.port_base, args.port_base + 1
    plant_cmd = [args.plant, "--bus", f"udp:{plant_port}:{fw_port}", "--case", "2",
                 "--telemetry", plant_json, "--no-rt", "--duration-s", str(args.duration_s + 20)]
    # No kernel receive timestamps under qemu-user: the UDP port then stamps on read (docs/bindings.md).
    # The sysroot's C library first (/lib under -L), not a multiarch libc6:arm64 from the host's
    # ld.so.cache (toolchain/linux-cross-common.cmake says why).
    fw_cmd = [qemu, "-L", args.sysroot, "-E", "LD_LIBRARY_PATH=/lib:/usr/lib/aarch64-linux-gnu",
              args.fw]
    # Generous supervisor limits for missed and stale encoder samples and overruns: a
    # qemu-translated program on a shared 2-core machine stalls where an ECU does not. They come
    # from the configuration file (qemu-250hz.toml), which exercises --config in the cross build.
    if args.config:
        fw_cmd += ["--config", args.config]
    else:
        fw_cmd += ["--encoder-missing-max", "50", "--overrun-storm-max", "500"]
    fw_cmd += ["--bus", f"udp:{fw_port}:{plant_port}", "--controller", "adaptive",
               "--rate-hz", f"{args.rate_hz:g}", "--duration-s", f"{args.duration_s:g}",
               "--no-rt", "--telemetry", fw_json,
               # The valves' command timeout (written by the firmware's CiA 302 boot) is 10
               # periods at 1 kHz (docs/protocol.md); at the reduced rate and with qemu's stalls,
               # 25 periods of this rate.
               "--network.valve_command_timeout_ms",
               f"{max(10.0, 25.0 * 1000.0 / args.rate_hz):.0f}"]
    print("  plant:", " ".join(plant_cmd), flush=True)
    print("  fw:   ", " ".join(fw_cmd), flush=True)
    with open(os.path.join(workdir, "plant.err"), "w", encoding="utf-8") as plant_log, \
            open(os.path.join(workdir, "fw.err"), "w", encoding="utf-8") as fw_log:
        plant = subprocess.Popen(plant_cmd, stdout=plant_log, stderr=subprocess.STDOUT)
        time.sleep(0.3)  # the plant's port is bound before the first SYNC
        fw = subprocess.Popen(fw_cmd, stdout=fw_log, stderr=subprocess.STDOUT)
        try:
            rc = fw.wait(timeout=args.duration_s + 60)
        except subprocess.TimeoutExpired:
            fw.kill()
            rc = fw.wait()
        if plant.poll() is None:
            plant.send_signal(signal.SIGTERM)
        try:
            plant.wait(timeout=10)
        except subprocess.TimeoutExpired:
            plant.kill()
            plant.wait()
    print("  --- fw.err ---\n" + tail(os.path.join(workdir, "fw.err")))
    print("  --- plant.err ---\n" + tail(os.path.join(workdir, "plant.err")))

    check(rc == 0, f"firmware under qemu exited with status 0 (got {rc})")
    if not os.path.isfile(fw_json):
        check(False, "firmware wrote its telemetry")
        return 1, None
    with open(fw_json, encoding="utf-8") as handle:
        telemetry = json.load(handle)
    plant_telemetry = None
    if os.path.isfile(plant_json):
        with open(plant_json, encoding="utf-8") as handle:
            plant_telemetry = json.load(handle)
    tracking = telemetry["tracking"]
    supervisor = telemetry["supervisor"]
    print(f"  firmware: {telemetry['cycles']} cycles at {telemetry['rate_hz']:.0f} Hz, overruns "
          f"{telemetry['overruns']}, incomplete {telemetry['executive']['incomplete_cycles']}, "
          f"RUN cycles {tracking['run_cycles']} from t = {tracking['run_start_s']:.3f} s, "
          f"max |e| {tracking['max_abs_error_rad']} rad, rms {tracking['rms_error_rad']} rad, "
          f"faults {supervisor['faults_seen']}, final {supervisor['final_state']}")
    expected_cycles = args.rate_hz * args.duration_s
    check(telemetry["cycles"] >= 0.8 * expected_cycles,
          f"ran >= 80% of {expected_cycles:.0f} cycles ({telemetry['cycles']})")
    check(tracking["run_cycles"] > 0 and tracking["run_start_s"] >= 0.0,
          f"reached RUN (after {tracking['run_start_s']:.3f} s)")
    check(tracking["run_cycles"] >= 0.5 * expected_cycles,
          f"in RUN for at least half of the run ({tracking['run_cycles']} cycles)")
    check(supervisor["faults_seen"] == [], "no supervisor fault")
    check(supervisor["final_state"] == "STOPPED", "clean stop at the end of --duration-s")
    # Tracking. How far a host stall of the emulator pushes the arm off the reference depends on
    # the machine's load, not on the firmware, so the bounds separate "tracks" from "does not":
    # the digging cycle moves the joints by 0.3-0.8 rad, a loop that does not track leaves errors
    # of that size. Max |e| < 0.3 rad (below qemu-250hz.toml's 0.35 rad fault bound) and RMS
    # < 0.05 rad per joint; measured values are in docs/deploy.md.
    for j, name in enumerate(("boom", "stick", "bucket")):
        error = tracking["max_abs_error_rad"][j]
        rms = tracking["rms_error_rad"][j]
        check(error < 0.3 and rms < 0.05,
              f"{name} tracks: max |e| {error:.4f} rad < 0.3 rad, rms {rms:.4f} rad < 0.05 rad")
    if not FAILURES:
        shutil.rmtree(workdir, ignore_errors=True)
        return 0, None
    print(f"  files kept in {workdir}")
    # Only the fault and what follows from it (exit status 4, RUN cut short) failed, and a
    # measured stall explains the fault: inconclusive.
    reason = hil_test.explained_by_stall(telemetry, plant_telemetry)
    consequences = {f"firmware under qemu exited with status 0 (got {rc})",
                    f"in RUN for at least half of the run ({tracking['run_cycles']} cycles)",
                    "no supervisor fault", "clean stop at the end of --duration-s"}
    if reason is not None and rc == 4 and set(FAILURES) <= consequences:
        for stall in hil_test.significant_stalls(telemetry, plant_telemetry):
            print(f"  measured: {stall[2]}")
        return 1, reason
    return 1, None


if __name__ == "__main__":
    sys.exit(main())
