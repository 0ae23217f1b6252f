#!/usr/bin/python3
"""Parameters by SDO against the real excavator-fw over the UDP tunnel on 127.0.0.1 (label hil;
docs/deploy.md "Parameters over the bus").

The test is a service tool on the tunnel's other end, with its own SDO client written here from
CiA 301 (expedited and segmented transfers), independent of the firmware's code. The firmware
runs alone: its devices never answer, so it stays out of RUN (BOOT, then FAULT on the boot
timeout), where parameter writes are allowed. (Refusal in RUN is the unit tier's
ParameterService tests, on the in-memory bus with the simulated devices.)

  1. The object numbering is the documented one: 3000h + the position of the key among the
     parameter keys of `excavator-fw --print-keys` (numeric and boolean keys of the laws'
     sections, [limits], [estimator], [trajectory], [supervisor], in the table's order).
  2. A read gives what runs (the --config file's value); an accepted write is read back; the
     validator's refusals come with their CiA 301 codes; 1010h stores the file with the write and
     without the command-line flags.
  3. A restart with that file runs the stored value (it persists); excavator-canopen's
     `params dump` prints what runs as TOML and `params load` writes a file's differing values
     (retrying one that another key's rule refused until that key is written; a bad file is
     refused before anything is sent); 1011h restores the defaults into the file, while a read
     still gives what runs.
  4. Without --config, 1010h is refused (0800 0020h).
  Every run's telemetry counts what happened, and its loop allocated nothing.

Usage: parameters_test.py --fw PATH [--canopen PATH] [--port-base N]
"""
import argparse
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hil_test  # noqa: E402  (free ports, check)
from hil_test import check  # noqa: E402

CONTROLLER = 1
SAVE = 0x65766173  # "save"
LOAD = 0x64616F6C  # "load"
ABORTS = {0x06090031: "value too high", 0x06090032: "value too low",
          0x06040043: "parameter incompatible", 0x08000020: "cannot store",
          0x08000022: "device state", 0x06020000: "no object"}


class Tool:
    """A CANopen SDO client on the UDP tunnel (cannelloni's datagram format)."""

    def __init__(self, local_port, fw_port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", local_port))
        self.fw = ("127.0.0.1", fw_port)
        self.seq = 0

    def close(self):
        self.sock.close()

    def send(self, can_id, data):
        self.seq = (self.seq + 1) & 0xFF
        frame = struct.pack(">IB", can_id, len(data)) + bytes(data)
        self.sock.sendto(struct.pack(">BBBH", 2, 0, self.seq, 1) + frame, self.fw)

    def receive(self, can_id, timeout_s=3.0):
        """The next frame with `can_id` (others are the firmware's own traffic)."""
        end = time.monotonic() + timeout_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no frame {can_id:#x} in {timeout_s} s")
            self.sock.settimeout(left)
            try:
                datagram = self.sock.recv(2048)
            except socket.timeout:
                continue
            if len(datagram) < 5:
                continue
            count = struct.unpack(">H", datagram[3:5])[0]
            at = 5
            for _ in range(count):
                ident, length = struct.unpack(">IB", datagram[at:at + 5])
                data = datagram[at + 5:at + 5 + (length & 0x0F)]
                at += 5 + (length & 0x0F)
                if ident == can_id:
                    return data

    def wait_up(self, timeout_s=60.0):
        """Until the controller answers an SDO read of its status object (it has started)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.send(0x600 + CONTROLLER, b"\x40\x00\x2f\x01" + b"\0" * 4)
            try:
                self.receive(0x580 + CONTROLLER, timeout_s=0.5)
                return True
            except TimeoutError:
                continue
        check(False, f"the controller answered within {timeout_s} s")
        return False

    def request(self, data):
        self.send(0x600 + CONTROLLER, data)
        reply = self.receive(0x580 + CONTROLLER)
        if reply[0] == 0x80:
            return None, struct.unpack("<I", reply[4:8])[0]
        return reply, 0

    def upload(self, index, sub):
        """(bytes, 0) or (None, abort code)."""
        mux = struct.pack("<HB", index, sub)
        reply, code = self.request(b"\x40" + mux + b"\0" * 4)
        if reply is None:
            return None, code
        if reply[0] & 0x02:  # expedited
            size = 4 - ((reply[0] >> 2) & 3) if reply[0] & 0x01 else 4
            return bytes(reply[4:4 + size]), 0
        size = struct.unpack("<I", reply[4:8])[0]
        out, toggle = b"", 0
        while True:
            reply, code = self.request(bytes([0x60 | (toggle << 4)]) + b"\0" * 7)
            if reply is None:
                return None, code
            n = 7 - ((reply[0] >> 1) & 7)
            out += bytes(reply[1:1 + n])
            toggle ^= 1
            if reply[0] & 0x01:
                return (out if len(out) == size else None), (0 if len(out) == size else -1)

    def download(self, index, sub, value):
        """0 or the abort code."""
        mux = struct.pack("<HB", index, sub)
        if len(value) <= 4:
            command = 0x23 | ((4 - len(value)) << 2)
            reply, code = self.request(bytes([command]) + mux + value + b"\0" * (4 - len(value)))
            return code
        reply, code = self.request(b"\x21" + mux + struct.pack("<I", len(value)))
        if reply is None:
            return code
        toggle, at = 0, 0
        while at < len(value):
            chunk = value[at:at + 7]
            at += len(chunk)
            last = at >= len(value)
            command = (toggle << 4) | ((7 - len(chunk)) << 1) | (1 if last else 0)
            reply, code = self.request(bytes([command]) + chunk + b"\0" * (7 - len(chunk)))
            if reply is None:
                return code
            toggle ^= 1
        return 0

    def read_real(self, index, sub):
        value, code = self.upload(index, sub)
        check(code == 0 and value is not None and len(value) == 8,
              f"read {index:04X}h sub {sub}: 8 bytes (abort {code:#010x})")
        return struct.unpack("<d", value)[0] if value and len(value) == 8 else None


def parameter_indices(fw):
    """key -> object index, from --print-keys by the documented rule."""
    text = subprocess.run([fw, "--print-keys"], capture_output=True, text=True, check=True).stdout
    indices = {}
    for line in text.splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        key, kind = cells[0].strip("`"), cells[1]
        if "string" in kind:
            continue
        if key.split(".")[0] in ("controller", "limits", "estimator", "trajectory", "supervisor"):
            indices[key] = 0x3000 + len(indices)
    return indices


def run_fw(args, workdir, name, port_pair, duration_s, config=None):
    a, b = port_pair
    telemetry = os.path.join(workdir, f"{name}.json")
    cmd = [args.fw, "--bus", f"udp:{a}:{b}", "--duration-s", str(duration_s), "--telemetry",
           telemetry, "--overrun-storm-max", str(hil_test.OVERRUN_STORM_MAX)]
    if config:
        cmd += ["--config", config]
    print("  fw:", " ".join(cmd), flush=True)
    err = open(os.path.join(workdir, f"{name}.err"), "w", encoding="utf-8")
    return subprocess.Popen(cmd, stdout=err, stderr=subprocess.STDOUT), telemetry, err


def finish(process, telemetry, err, workdir, name):
    process.send_signal(subprocess.signal.SIGTERM)  # it runs long enough for any machine's pace
    process.wait(timeout=60)
    err.close()
    with open(os.path.join(workdir, f"{name}.err"), encoding="utf-8") as handle:
        text = handle.read()
    print("\n".join("    " + line for line in text.strip().splitlines()[-12:]))
    with open(telemetry, encoding="utf-8") as handle:
        t = json.load(handle)
    check(t["loop_heap_allocations"] == 0,
          f"{name}: the loop allocated nothing ({t['loop_heap_allocations']})")
    return t, text


def params_tool(args, workdir, ports, gain, rho, indices):
    """excavator-canopen params dump and load on the tunnel's tool end (between two Tool uses:
    one socket on the port at a time)."""
    if not args.canopen:
        print("  (no excavator-canopen: params dump/load not run)")
        return
    bus = f"udp:{ports[1]}:{ports[0]}"
    dump = subprocess.run([args.canopen, "--bus", bus, "params", "dump"], capture_output=True,
                          text=True, timeout=60)
    check(dump.returncode == 0, f"params dump exits 0 ({dump.returncode}: {dump.stderr.strip()})")
    dumped = tomllib.loads(dump.stdout) if dump.returncode == 0 else {}
    check(dumped.get("controller", {}).get("adaptive", {}).get("gain_K") ==
          [300000.0, 21000.25, 4000.0], "params dump gives what runs")
    check("program" not in dumped and "network" not in dumped, "and only the parameter keys")
    check(f"{len(indices)} objects" in dump.stderr, f"it read all {len(indices)} objects")
    # A file whose rho_initial exceeds the running rho_max: written after rho_max is.
    load_file = os.path.join(workdir, "load.toml")
    with open(load_file, "w", encoding="utf-8") as handle:
        handle.write("[controller.adaptive]\ngain_K = [300000.0, 21000.25, 4500.0]\n"
                     "rho_initial = [30.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
                     "rho_max = [40.0, 20.0, 20.0, 20.0, 50.0, 50.0]\n"
                     # what the command line set: a file without it would set it back to 10
                     f"[supervisor]\noverruns_in_window_max = {hil_test.OVERRUN_STORM_MAX}\n")
    load = subprocess.run([args.canopen, "--bus", bus, "params", "load", load_file],
                          capture_output=True, text=True, timeout=60)
    check(load.returncode == 0 and "3 values written" in load.stdout,
          f"params load writes the 3 values that differ ({load.returncode}: "
          f"{load.stdout.strip()} {load.stderr.strip()})")
    tool = Tool(ports[1], ports[0])
    try:
        check(tool.read_real(gain, 3) == 4500.0, "the loaded value runs")
        check(tool.read_real(rho, 1) == 30.0, "rho_initial too, once rho_max allowed it")
        # Put them back so that the rest of the test runs the stored file's values.
        check(tool.download(gain, 3, struct.pack("<d", 4000.0)) == 0, "written back")
        check(tool.download(rho, 1, struct.pack("<d", 0.0)) == 0, "written back")
    finally:
        tool.close()
    bad_file = os.path.join(workdir, "bad.toml")
    with open(bad_file, "w", encoding="utf-8") as handle:
        handle.write("[controller.adaptive]\ngain_K = [-1.0, 1.0, 1.0]\n")
    bad = subprocess.run([args.canopen, "--bus", bus, "params", "load", bad_file],
                         capture_output=True, text=True, timeout=60)
    check(bad.returncode == 2 and "gain_K[0]" in bad.stderr,
          f"a bad file is refused before anything is sent ({bad.returncode})")


UML_RATE_HZ = 10


def scenario_uml(args):
    """Over SocketCAN (vcan0 in user-mode Linux): excavator-fw and excavator-plant booted, the
    service tool excavator-canopen beside them. In READY (the status object 2F00h says so) a write
    is accepted and 1010h stores it; after the operator's enable (SIGUSR1), in RUN, a write is
    refused with 0800 0022h and what runs stays; a restart runs the stored value."""
    with tempfile.TemporaryDirectory(prefix="exc-uml-params-") as workdir:
        config = os.path.join(workdir, "fw.toml")
        # The PD law with a slow surface (Upsilon T = 0.1 at 10 Hz) and the widest tracking bounds:
        # at UML's 10 Hz the shipped gains go unstable (Upsilon T = 3..20) and fault within a
        # second of RUN, and RUN must last for the refusal to be tried in it.
        with open(config, "w", encoding="utf-8") as handle:
            handle.write("[controller]\nlaw = \"pd\"\n\n[controller.pd]\n"
                         "gain_K = [300000.0, 20000.0, 4000.0]\nupsilon_1_s = [1.0, 1.0, 1.0]\n\n"
                         "[supervisor]\ntracking_error_max_rad = [1.84, 2.1, 3.1]\n")
        network, boot_allow_s = hil_test.uml_network_arguments(workdir, UML_RATE_HZ)
        gain = parameter_indices(args.fw)["controller.pd.gain_K"]
        fw = (f"{args.fw} --no-rt --bus socketcan:vcan0 --rate-hz {UML_RATE_HZ} {network}"
              f"--encoder-missing-max {hil_test.ENCODER_MISSING_MAX} "
              f"--encoder-stale-max {hil_test.ENCODER_STALE_MAX} --overrun-storm-max 1000 "
              # UML stalls the loop for up to 0.6 s (measured here): the valves' command
              # timeout 2 s, so that they do not hold with an EMCY while the arm waits in READY
              f"--network.valve_command_timeout_ms 2000 --run-on-signal --config {config}")
        tool = f"{args.canopen} --bus socketcan:vcan0 --timeout-ms 3000"
        log = os.path.join(workdir, "steps.log")
        # Each step's output and exit status go to steps.log ("== NAME rc=N" after its output).
        inner = f"""
step() {{ name=$1; shift; "$@" >> {log} 2>&1; echo "== $name rc=$?" >> {log}; }}
state() {{ {tool} sdo read 1 0x2F00 1 --type u8 2>/dev/null | sed -n 's/.* = \\([0-9]*\\) (.*/\\1/p'; }}
wait_state() {{ i=0; while [ $i -lt 60 ]; do s=$(state); echo "state $s" >> {log};
  [ "$s" = "$1" ] && return 0; sleep 1; i=$((i+1)); done; return 1; }}
{args.plant} --no-rt --bus socketcan:vcan0 --case 2 --duration-s 200 --idle-wake-ms 20 \
  > {workdir}/plant.err 2>&1 & plant=$!
sleep 0.3
{fw} --duration-s 120 --telemetry {workdir}/fw1.json > {workdir}/fw1.err 2>&1 & fw=$!
step ready wait_state 2
step write_ready {tool} sdo write 1 {gain:#06x} 2 --type r64 21000.25
step store_ready {tool} sdo write 1 0x1010 1 --type u32 0x65766173
kill -USR1 $fw
step run wait_state 3
step write_run {tool} sdo write 1 {gain:#06x} 2 --type r64 22000
step state_run state
step read_run {tool} sdo read 1 {gain:#06x} 2 --type r64
kill -TERM $fw; wait $fw
kill -TERM $plant; wait $plant
# The restart alone (no devices: it stays in BOOT, where the status object reads 0).
{fw} --duration-s 120 --telemetry {workdir}/fw2.json > {workdir}/fw2.err 2>&1 & fw=$!
step up_again wait_state 0
step read_restarted {tool} sdo read 1 {gain:#06x} 2 --type r64
kill -TERM $fw; wait $fw
exit 0
"""
        timeout_s = int(4 * (boot_allow_s + 20) + 60)
        result = subprocess.run([args.uml_run, "-t", str(timeout_s), inner], capture_output=True,
                                text=True, timeout=timeout_s + 60)
        print("\n".join("    " + l for l in (result.stdout + result.stderr).splitlines()[-10:]))
        for name in ("fw1.err", "fw2.err"):
            path = os.path.join(workdir, name)
            if os.path.exists(path):
                with open(path, encoding="utf-8") as handle:
                    lines = handle.read().strip().splitlines()
                print(f"  --- {name} ---\n" + "\n".join("    " + l for l in lines[-8:]))
        text = ""
        if os.path.exists(log):
            with open(log, encoding="utf-8") as handle:
                text = handle.read()
        print("\n".join("    " + l for l in text.splitlines()))
        rc, out = hil_test.uml_steps(text)
        state_run = out("state_run").strip()
        if rc("write_run") == 0 and state_run != "3":
            # The arm left RUN (a fault under UML's stalls) before the write reached it: the
            # write was then rightly accepted, and nothing was shown about RUN.
            return f"the arm was no longer in RUN at the write (state {state_run or '?'})"
        check(result.returncode == 0, f"uml run exit status 0 ({result.returncode})")
        check(rc("ready") == 0, "the controller reported READY (2F00h sub 1 = 2)")
        check(rc("write_ready") == 0, "in READY a write is accepted")
        check(rc("store_ready") == 0, "and 1010h stores it")
        check(rc("run") == 0, "after the enable it reported RUN (3)")
        check(rc("write_run") == 1 and "0x08000022" in out("write_run"),
              "in RUN a write is refused with 0800 0022h")
        # (0800 0022h comes only while the executive is in RUN or about to be: the refusal itself
        # says where it was. At 10 Hz the arm may fault soon after; 1010h's refusal in RUN is
        # parameters_unit_tests'.)
        print(f"  state right after the refused write: {out('state_run').strip()} (3 = RUN)")
        check(rc("read_run") == 0 and "= 21000.25 " in out("read_run"),
              "in RUN what runs is the value written in READY")
        check(rc("up_again") == 0 and rc("read_restarted") == 0 and
              "= 21000.25 " in out("read_restarted"), "after a restart the stored value runs")
        with open(config, "rb") as handle:
            stored = tomllib.load(handle)
        check(stored["controller"]["pd"]["gain_K"] == [300000.0, 21000.25, 4000.0],
              "the file holds the value stored in READY")
        for name in ("fw1", "fw2"):
            path = os.path.join(workdir, f"{name}.json")
            if os.path.exists(path):
                with open(path, encoding="utf-8") as handle:
                    t = json.load(handle)
                check(t["loop_heap_allocations"] == 0, f"{name}: the loop allocated nothing")
                if name == "fw1":
                    p = t.get("parameters", {})
                    counts = (p.get("writes_accepted"), p.get("refused_in_run"), p.get("stores"))
                    check(counts == (1, 1, 1),
                          f"fw1 counts 1 write, 1 refused in RUN, 1 store ({counts})")
                    check(t["tracking"]["run_cycles"] > 0, "fw1 ran in RUN")
            else:
                check(False, f"{name} wrote its telemetry")
        return None


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--fw", required=True)
    parser.add_argument("--port-base", type=int, default=47300)
    parser.add_argument("--canopen", help="excavator-canopen, for its params dump/load")
    parser.add_argument("--uml-run", help="tests/uml/uml-run.sh: the scenario over vcan0 instead")
    parser.add_argument("--plant", help="excavator-plant (with --uml-run)")
    args = parser.parse_args()
    if args.uml_run:
        for attempt in (1, 2):
            reason = scenario_uml(args)
            if reason is None:
                break
            print(f"  inconclusive (attempt {attempt}): {reason}")
        else:
            print(f"SKIPPED: inconclusive twice: {reason}")
            return 77
        if hil_test.FAILURES:
            print(f"FAILED: {len(hil_test.FAILURES)} checks")
            return 1
        print("PASSED")
        return 0
    indices = parameter_indices(args.fw)
    gain = indices.get("controller.adaptive.gain_K")
    rho = indices.get("controller.adaptive.rho_initial")
    check(gain is not None and rho is not None, "the adaptive law's keys are parameters")
    print(f"  {len(indices)} parameter objects, controller.adaptive.gain_K at {gain:04X}h")
    with tempfile.TemporaryDirectory(prefix="exc-hil-params-") as workdir:
        config = os.path.join(workdir, "fw.toml")
        with open(config, "w", encoding="utf-8") as handle:
            handle.write("# the machine's file\n[controller.adaptive]\n"
                         "gain_K = [300000.0, 20000.0, 4000.0]\n")
        ports = hil_test.free_port_pair(args.port_base)

        # 1. Write, refusals, store.
        fw, telemetry, err = run_fw(args, workdir, "first", ports, 300, config)
        tool = Tool(ports[1], ports[0])
        try:
            tool.wait_up()
            check(tool.read_real(gain, 2) == 20000.0, "a read gives the file's value (what runs)")
            check(tool.download(gain, 2, struct.pack("<d", 21000.25)) == 0, "a write is accepted")
            check(tool.read_real(gain, 2) == 21000.25, "and read back")
            code = tool.download(gain, 1, struct.pack("<d", -1.0))
            check(code == 0x06090032, f"out of range: value too low ({code:#010x})")
            code = tool.download(rho, 1, struct.pack("<d", 30.0))
            check(code == 0x06040043, f"rho_initial > rho_max: incompatible ({code:#010x})")
            code = tool.download(0x3000 + len(indices), 0, struct.pack("<d", 1.0))
            check(code == 0x06020000, f"past the last parameter: no object ({code:#010x})")
            check(tool.download(0x1010, 1, struct.pack("<I", SAVE)) == 0, "1010h stores")
        finally:
            tool.close()
        t, text = finish(fw, telemetry, err, workdir, "first")
        p = t.get("parameters", {})
        counts = (p.get("writes_accepted"), p.get("writes_refused"), p.get("stores"))
        check(counts == (1, 2, 1), f"telemetry counts 1 accepted, 2 refused, 1 store ({counts})")
        check("gain_K = [3e+05, 21000.25, 4000]" in p.get("configuration_at_exit", ""),
              "and what ran at the end has the write")
        check("controller.adaptive.gain_K[1]" in text and "refused" in text,
              "the refusals are explained on stderr, naming the key")
        with open(config, "rb") as handle:
            stored = tomllib.load(handle)
        check(stored["controller"]["adaptive"]["gain_K"] == [300000.0, 21000.25, 4000.0],
              f"the file has the write ({stored['controller']['adaptive']['gain_K']})")
        check(stored["program"]["duration_s"] == 0, "and not the command line's --duration-s")

        # 2. It persists across a restart; 1011h restores the defaults for the next start.
        fw, telemetry, err = run_fw(args, workdir, "second", ports, 300, config)
        tool = Tool(ports[1], ports[0])
        try:
            tool.wait_up()
            check(tool.read_real(gain, 2) == 21000.25, "after a restart the stored value runs")
            tool.close()
            tool = None
            params_tool(args, workdir, ports, gain, rho, indices)
            tool = Tool(ports[1], ports[0])
            check(tool.download(0x1011, 1, struct.pack("<I", LOAD)) == 0, "1011h restores")
            check(tool.read_real(gain, 2) == 21000.25, "what runs stays until the next start")
        finally:
            if tool is not None:
                tool.close()
        t, _ = finish(fw, telemetry, err, workdir, "second")
        check(t.get("parameters", {}).get("restores") == 1, "telemetry counts the restore")
        with open(config, "rb") as handle:
            restored = tomllib.load(handle)
        check(restored["controller"]["adaptive"]["gain_K"] == [350000.0, 25000.0, 5000.0],
              f"the file has the defaults ({restored['controller']['adaptive']['gain_K']})")

        # 3. No --config: nothing to store into.
        fw, telemetry, err = run_fw(args, workdir, "third", ports, 300)
        tool = Tool(ports[1], ports[0])
        try:
            tool.wait_up()
            code = tool.download(0x1010, 1, struct.pack("<I", SAVE))
            check(code == 0x08000020, f"no file: cannot store ({code:#010x})")
        finally:
            tool.close()
        t, _ = finish(fw, telemetry, err, workdir, "third")
        check(t.get("parameters", {}).get("store_failures") == 1, "telemetry counts the failure")
    if hil_test.FAILURES:
        print(f"FAILED: {len(hil_test.FAILURES)} checks")
        return 1
    print("PASSED")
    return 0


if __name__ == "__main__":
    sys.exit(main())
