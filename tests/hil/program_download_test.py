#!/usr/bin/python3
"""Program download over the bus (CiA 302-3): excavator-agent, excavator-image and
excavator-canopen's `flash` as a user runs them (docs/deploy.md, "Program download over the bus").

Host (label hil), over the UDP tunnel on 127.0.0.1: the tool and the agent on one tunnel, the
agent's firmware (excavator-fw, started by the agent as its child) on a tunnel of its own, so
that the agent never sees it READY:
  1. a signed build downloads (--no-start) into the inactive slot, byte for byte, and the
     throughput over the tunnel is printed;
  2. a corrupted image, one signed with another key, one for another target and one without a
     signature are refused, each with its 1F57h reason, and nothing changes: the same slot, the
     same firmware process, no part file;
  3. a transfer torn by the tool's interrupt (SIGINT: it sends an abort), by the tool's death
     (SIGKILL: the agent times out) and by the agent's death (SIGKILL: its restart removes the
     part file) leaves the running firmware alone;
  4. a new firmware that never gets READY (here: any, since the agent cannot see it) is rolled
     back after --ready-timeout-s, and the previous slot runs again.
User-mode Linux (label uml), over vcan0: the plant, the agent with the firmware as its child,
and the tool on one bus:
  5. the installed firmware, started by the agent, is READY (its own 2F00h); a build that fails
     at once (/bin/false, signed) is downloaded, started, not READY in time and rolled back, and
     the previous firmware is READY again (what ctest runs, about 1.5 min);
  6. with --full (by hand, 4-15 min), before that: four bad images refused over vcan0, a
     transfer interrupted by SIGINT, and a new build of excavator-fw (stripped as the package
     ships it, ~1.2 MB) flashed while the installed one runs, started and READY. Not in ctest:
     SDO over vcan0 in user-mode Linux moves 2-13 kB/s, and at 2 kB/s (a brand-new machine) two
     of its seven transfers broke the SDO protocol (docs/deploy.md section 11).

Usage: program_download_test.py --agent PATH --image-tool PATH --canopen PATH --fw PATH
       [--port-base N] [--uml-run PATH --plant PATH [--full]]
"""
import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hil_test  # noqa: E402  (free ports, check)
from hil_test import check  # noqa: E402

AGENT = 0x7D
UML_RATE_HZ = 10


def run(cmd, **kwargs):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kwargs)


def make_keys(args, workdir):
    for name in ("vendor", "other"):
        result = run([args.image_tool, "keygen", "--secret", os.path.join(workdir, f"{name}.sec"),
                      "--public", os.path.join(workdir, f"{name}.pub")])
        check(result.returncode == 0, f"keygen {name}: {result.stdout.strip()}")


def sign(args, workdir, executable, image, version, software_id, key="vendor"):
    result = run([args.image_tool, "sign", "--key", os.path.join(workdir, f"{key}.sec"),
                  "--version", version, "--software-id", str(software_id), executable, image])
    check(result.returncode == 0, f"sign {os.path.basename(image)}: {result.stdout.strip()}"
          f"{result.stderr.strip()}")
    return image


def stripped_firmware(args, workdir):
    """excavator-fw stripped as the package ships it (a debug build is ~30 MB, this ~1.2 MB)."""
    out = os.path.join(workdir, "excavator-fw")
    objcopy = shutil.which("objcopy")
    if objcopy:
        subprocess.run([objcopy, "--strip-all", args.fw, out], check=True)
    else:
        shutil.copy(args.fw, out)
    return out


def fake_aarch64(workdir):
    """An ELF header of an aarch64 executable and some bytes: an image for another target."""
    header = bytes([0x7F, ord("E"), ord("L"), ord("F"), 2, 1, 1] + [0] * 9 + [3, 0, 183, 0])
    path = os.path.join(workdir, "aarch64-fw")
    with open(path, "wb") as handle:
        handle.write(header + bytes(range(256)) * 40)
    return path


def bad_images(args, workdir):
    """The refusals on a small executable (/bin/false): each is caught at the end of the transfer
    (the signature) or at its start (the target), whatever the size. Returns the failing build
    (signed, valid) and the corrupted, unsigned, other-key and other-target images."""
    failing = sign(args, workdir, "/bin/false", os.path.join(workdir, "false.img"), "3.0-fails", 3)
    with open(failing, "rb") as handle:
        small = handle.read()
    corrupted = os.path.join(workdir, "corrupted.img")
    data = bytearray(small)
    data[len(data) // 2] ^= 0x10
    with open(corrupted, "wb") as handle:
        handle.write(data)
    unsigned = os.path.join(workdir, "unsigned.img")
    with open(unsigned, "wb") as handle:
        handle.write(small[:-64] + bytes(64))  # the signature's place, zeroed
    other_key = sign(args, workdir, "/bin/false", os.path.join(workdir, "other.img"),
                     "2.0-other", 5, key="other")
    foreign = sign(args, workdir, fake_aarch64(workdir), os.path.join(workdir, "arm.img"),
                   "2.0-arm", 6)
    return failing, corrupted, unsigned, other_key, foreign


def firmware_pids(marker):
    """Pids of processes whose command line holds `marker` (the child firmware's --bus)."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as handle:
                cmdline = handle.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        # The agent's own command line holds the marker too (after its --): the firmware's
        # argv[0] is the slot's executable.
        if marker in cmdline and os.path.basename(cmdline[0]) == "excavator-fw":
            pids.append(int(entry))
    return sorted(pids)


def scenario_host(args):
    with tempfile.TemporaryDirectory(prefix="exc-hil-flash-") as workdir:
        make_keys(args, workdir)
        fw = stripped_firmware(args, workdir)
        good = sign(args, workdir, fw, os.path.join(workdir, "good.img"), "2.0-hil", 2)
        failing, corrupted, unsigned, other_key, foreign = bad_images(args, workdir)

        ports = hil_test.free_port_pair(args.port_base)
        fw_ports = hil_test.free_port_pair(args.port_base + 4)
        fw_bus = f"udp:{fw_ports[0]}:{fw_ports[1]}"
        slots = os.path.join(workdir, "slots")
        agent_log = os.path.join(workdir, "agent.log")

        def start_agent(initial=True, start=True):
            cmd = [args.agent, "--bus", f"udp:{ports[0]}:{ports[1]}", "--slots", slots, "--key",
                   os.path.join(workdir, "vendor.pub"), "--child", "--ready-timeout-s", "3"]
            if initial:
                cmd += ["--initial", fw]
            if not start:
                cmd += ["--no-start"]
            cmd += ["--", "--no-rt", "--bus", fw_bus, "--duration-s", "300"]
            return subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                    stderr=open(agent_log, "a", encoding="utf-8"))

        tool = [args.canopen, "--bus", f"udp:{ports[1]}:{ports[0]}", "--timeout-ms", "2000"]
        slot_b = os.path.join(slots, "b", "excavator-fw")
        part = os.path.join(slots, "b", "excavator-fw.part")

        def flash(image, *extra):
            return run(tool + ["flash", image] + list(extra))

        def flash_status():
            result = run(tool + ["sdo", "read", hex(AGENT), "0x1F57", "1", "--type", "u32"])
            text = result.stdout.split("(0x")[-1][:8] if result.returncode == 0 else ""
            return int(text, 16) if text else None

        def untouched(what, pids):
            check(os.readlink(os.path.join(slots, "current")) == "a", f"{what}: still slot a")
            check(firmware_pids(fw_bus) == pids, f"{what}: the same firmware process runs")
            check(not os.path.exists(part), f"{what}: no part file left")

        agent = start_agent()
        try:
            time.sleep(1.0)
            pids = firmware_pids(fw_bus)
            check(len(pids) == 1, f"the agent started the installed firmware ({pids})")

            # 1. A signed build, downloaded and verified, not started.
            result = flash(good, "--no-start")
            print("    " + result.stdout.strip().replace("\n", "\n    "))
            check(result.returncode == 0, f"flash --no-start: exit 0 ({result.returncode}, "
                  f"{result.stderr.strip()})")
            with open(fw, "rb") as a, open(slot_b, "rb") as b:
                check(a.read() == b.read(), "the inactive slot holds the payload byte for byte")
            untouched("after a download without start", pids)

            # 2. Refused images.
            for name, image, reason in (
                    ("corrupted", corrupted, "bad signature"),
                    ("signed with another key", other_key, "bad signature"),
                    ("without a signature", unsigned, "bad signature"),
                    ("for another target", foreign, "wrong target")):
                result = flash(image)
                text = result.stdout + result.stderr
                check(result.returncode == 1 and reason in text,
                      f"{name}: refused, exit 1, '{reason}' ({result.returncode}: "
                      f"{text.strip().splitlines()[-1] if text.strip() else ''})")
                check(not os.path.exists(slot_b), f"{name}: nothing stored in slot b")
                untouched(name, pids)

            # 3. Torn transfers.
            for how in (signal.SIGINT, signal.SIGKILL):
                process = subprocess.Popen(tool + ["flash", good], stdout=subprocess.PIPE,
                                           stderr=subprocess.PIPE, text=True)
                deadline = time.monotonic() + 10
                while not os.path.exists(part) and time.monotonic() < deadline:
                    time.sleep(0.02)
                check(os.path.exists(part), f"{how.name}: the transfer had begun")
                process.send_signal(how)
                process.communicate(timeout=30)
                time.sleep(1.5)  # the agent's SDO timeout is 1 s
                status = flash_status()
                check(status is not None and (status >> 8) & 0xFF == 6,
                      f"tool {how.name}ed mid-transfer: 1F57h says torn ({status and hex(status)})")
                untouched(f"tool {how.name}", pids)

            process = subprocess.Popen(tool + ["flash", good], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 10
            while not os.path.exists(part) and time.monotonic() < deadline:
                time.sleep(0.02)
            agent.kill()
            agent.wait()
            process.wait(timeout=30)
            check(os.path.exists(part), "agent killed mid-transfer: the part file stays behind")
            check(firmware_pids(fw_bus) == pids, "agent killed: the firmware keeps running")
            agent = start_agent(initial=False, start=False)
            time.sleep(1.0)
            check(not os.path.exists(part), "the agent's restart removed the torn download")
            check(os.readlink(os.path.join(slots, "current")) == "a", "and slot a is current")

            # 4. Rollback: the agent's start replaces the orphaned firmware by its own child.
            for pid in pids:
                os.kill(pid, signal.SIGTERM)
            result = run(tool + ["sdo", "write", hex(AGENT), "0x1F51", "1", "--type", "u8", "1"])
            check(result.returncode == 0, "start of the installed firmware")
            time.sleep(0.5)
            pids = firmware_pids(fw_bus)
            result = flash(failing, "--ready-timeout-s", "30")
            text = result.stdout + result.stderr
            print("    " + text.strip().replace("\n", "\n    "))
            check(result.returncode == 1 and "rolled back" in text,
                  f"a firmware that never gets READY is rolled back ({result.returncode})")
            time.sleep(0.5)
            check(os.readlink(os.path.join(slots, "current")) == "a", "slot a is current again")
            check(len(firmware_pids(fw_bus)) == 1, "the previous firmware runs again")
        finally:
            agent.terminate()
            try:
                agent.wait(timeout=10)
            except subprocess.TimeoutExpired:
                agent.kill()
            for pid in firmware_pids(fw_bus):
                os.kill(pid, signal.SIGKILL)
            with open(agent_log, encoding="utf-8") as handle:
                lines = [l for l in handle.read().splitlines() if l.startswith("excavator-agent")]
            print("  --- agent ---\n" + "\n".join("    " + l for l in lines[-25:]))


def scenario_uml(args):
    with tempfile.TemporaryDirectory(prefix="exc-uml-flash-") as workdir:
        make_keys(args, workdir)
        fw = stripped_firmware(args, workdir)
        good = sign(args, workdir, fw, os.path.join(workdir, "good.img"), "2.0-uml", 2)
        failing, corrupted, unsigned, other_key, foreign = bad_images(args, workdir)
        config = os.path.join(workdir, "fw.toml")
        with open(config, "w", encoding="utf-8") as handle:  # as uml.parameters_sdo's
            handle.write("[controller]\nlaw = \"pd\"\n\n[controller.pd]\n"
                         "gain_K = [300000.0, 20000.0, 4000.0]\nupsilon_1_s = [1.0, 1.0, 1.0]\n\n"
                         "[supervisor]\ntracking_error_max_rad = [1.84, 2.1, 3.1]\n")
        network, boot_allow_s = hil_test.uml_network_arguments(workdir, UML_RATE_HZ)
        fw_args = (f"--no-rt --bus socketcan:vcan0 --rate-hz {UML_RATE_HZ} {network}"
                   f"--encoder-missing-max {hil_test.ENCODER_MISSING_MAX} "
                   f"--encoder-stale-max {hil_test.ENCODER_STALE_MAX} --overrun-storm-max 1000 "
                   f"--network.valve_command_timeout_ms 2000 --run-on-signal --config {config} "
                   f"--duration-s {1500 if args.full else 400}")
        tool = f"{args.canopen} --bus socketcan:vcan0 --timeout-ms 3000"
        log = os.path.join(workdir, "steps.log")
        slots = os.path.join(workdir, "slots")
        full_steps = f"""step refuse_corrupted {tool} flash {corrupted}
step refuse_unsigned {tool} flash {unsigned}
step refuse_other_key {tool} flash {other_key}
step refuse_foreign {tool} flash {foreign}
step refused_nothing_stored test ! -e {slots}/b/excavator-fw -a ! -e {slots}/b/excavator-fw.part
step link_refused readlink {slots}/current
step torn timeout -s INT 10 {tool} flash {good}
step torn_no_part sh -c 'sleep 3; test ! -e {slots}/b/excavator-fw.part'
step link_torn readlink {slots}/current
step alive_torn answers
step flash_good {tool} flash {good} --ready-timeout-s 150
step link_good readlink {slots}/current
step ready_good wait_state 2
""" if args.full else ""
        previous = "b" if args.full else "a"
        inner = f"""
step() {{ name=$1; shift; "$@" >> {log} 2>&1; echo "== $name rc=$?" >> {log}; }}
state() {{ {tool} sdo read 1 0x2F00 1 --type u8 2>/dev/null | sed -n 's/.* = \\([0-9]*\\) (.*/\\1/p'; }}
answers() {{ s=$(state); echo "state $s" >> {log}; [ -n "$s" ]; }}
wait_state() {{ i=0; while [ $i -lt 90 ]; do s=$(state); echo "state $s" >> {log};
  [ "$s" = "$1" ] && return 0; sleep 1; i=$((i+1)); done; return 1; }}
{args.plant} --no-rt --bus socketcan:vcan0 --case 2 --duration-s {2000 if args.full else 500} --idle-wake-ms 20 \
  > {workdir}/plant.err 2>&1 & plant=$!
sleep 0.3
{args.agent} --bus socketcan:vcan0 --slots {slots} --key {workdir}/vendor.pub --initial {fw} \
  --child --ready-timeout-s {90 if args.full else 40} -- {fw_args} > {workdir}/agent.err 2>&1 & agent=$!
step ready wait_state 2
{full_steps}step flash_failing {tool} flash {failing} --ready-timeout-s 150
step link_back readlink {slots}/current
step ready_back wait_state 2
kill -TERM $agent; wait $agent
kill -TERM $plant; wait $plant
exit 0
"""
        timeout_s = int(3 * (boot_allow_s + 30) + (900 if args.full else 120))
        result = subprocess.run([args.uml_run, "-t", str(timeout_s), inner], capture_output=True,
                                text=True, timeout=timeout_s + 60)
        print("\n".join("    " + l for l in (result.stdout + result.stderr).splitlines()[-10:]))
        path = os.path.join(workdir, "agent.err")
        if os.path.exists(path):
            with open(path, encoding="utf-8") as handle:
                lines = [l for l in handle.read().splitlines() if l.startswith("excavator-agent")]
            print("  --- agent ---\n" + "\n".join("    " + l for l in lines[-20:]))
        text = ""
        if os.path.exists(log):
            with open(log, encoding="utf-8") as handle:
                text = handle.read()
        print("\n".join("    " + l for l in text.splitlines() if not l.startswith("state ")))
        if args.keep:
            os.makedirs(args.keep, exist_ok=True)
            for name in ("agent.err", "plant.err", "steps.log"):
                if os.path.exists(os.path.join(workdir, name)):
                    shutil.copy(os.path.join(workdir, name), args.keep)
        rc, out = hil_test.uml_steps(text)
        check(result.returncode == 0, f"uml run exit status 0 ({result.returncode})")
        check(rc("ready") == 0, "the installed firmware, started by the agent, reported READY")
        if args.full:
            for name, reason in (("corrupted", "bad signature"), ("unsigned", "bad signature"),
                                 ("other_key", "bad signature"), ("foreign", "wrong target")):
                check(rc(f"refuse_{name}") == 1 and reason in out(f"refuse_{name}"),
                      f"{name.replace('_', ' ')} image refused over vcan0 ('{reason}')")
            check(rc("refused_nothing_stored") == 0,
                  "nothing stored in slot b by the refused images")
            check(out("link_refused").strip() == "a", "slot a still current after the refusals")
            check(rc("torn") == 124 and rc("torn_no_part") == 0,
                  f"a transfer interrupted after 10 s (SIGINT to the tool) leaves no part file "
                  f"({rc('torn')}, {rc('torn_no_part')})")
            # Still running, not necessarily READY: in user-mode Linux the transfer's frames
            # overflow the 10 Hz firmware's socket and it latches heartbeat_lost (docs/deploy.md
            # section 11).
            check(out("link_torn").strip() == "a" and rc("alive_torn") == 0,
                  "and the old firmware still current and running (it answers 2F00h)")
            check(rc("flash_good") == 0 and "software id 2" in out("flash_good"),
                  "a new build is flashed over vcan0, started and READY (software id 2)")
            check(out("link_good").strip() == "b", "it runs from slot b")
            check(rc("ready_good") == 0, "the controller reports READY")
        check(rc("flash_failing") == 1 and "rolled back" in out("flash_failing"),
              "a build that fails is rolled back")
        check(out("link_back").strip() == previous,
              f"slot {previous} (the previous build) is current again")
        check(rc("ready_back") == 0, "and READY again")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--agent", required=True)
    parser.add_argument("--image-tool", required=True)
    parser.add_argument("--canopen", required=True)
    parser.add_argument("--fw", required=True)
    parser.add_argument("--port-base", type=int, default=47400)
    parser.add_argument("--uml-run")
    parser.add_argument("--plant")
    parser.add_argument("--full", action="store_true",
                        help="uml: refusals, a torn transfer and a new build first (by hand)")
    parser.add_argument("--keep", metavar="DIR",
                        help="uml: copy the agent's, the plant's and the steps' logs into DIR")
    args = parser.parse_args()
    if args.uml_run:
        scenario_uml(args)
    else:
        scenario_host(args)
    if hil_test.FAILURES:
        print(f"FAILED: {len(hil_test.FAILURES)} checks")
        return 1
    print("PASSED")
    return 0


if __name__ == "__main__":
    sys.exit(main())
