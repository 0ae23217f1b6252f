#!/usr/bin/env python3
"""Checks the EDS and DCF files excavator-eds writes against the object dictionary tables.

The files are read with Python's configparser, independently of the C++ writer and reader; the
tables come from `excavator-eds --tables` (the constexpr tables dumped field by field, raw, not
in EDS notation). For every table entry the object section must exist with the right
ParameterName, ObjectType, DataType, AccessType, PDOMapping, DefaultValue, LowLimit/HighLimit
(and ParameterValue in a DCF); ARRAY/RECORD objects need SubNumber = their number of sub-indices;
[MandatoryObjects]/[OptionalObjects]/[ManufacturerObjects] must list exactly the objects of their
ranges; no object section may exist that the table does not have.

  check_eds.py --tool excavator-eds [--committed DIR] [--self-test] [-- EMULATOR ARGS...]

--self-test also applies one mutation at a time to a generated file (a wrong DataType, access,
default, limit, ParameterValue, SubNumber, a missing or extra object, a wrong object list) and
fails unless the check catches every one: the check can fail.

With --committed, the generated files must also equal the ones checked in under DIR
(docs/canopen/): regenerate them with `excavator-eds --machine docs/canopen`.
"""
import argparse
import configparser
import filecmp
import json
import pathlib
import struct
import subprocess
import sys
import tempfile

SIGNED = {0x2: 1, 0x3: 2, 0x4: 4}
UNSIGNED = {0x1: 1, 0x5: 1, 0x6: 2, 0x7: 4}
REAL32 = 0x8
VISIBLE_STRING = 0x9
ACCESS = {"ro", "wo", "rw", "const"}

NODES = [("controller", 0x01, "controller"), ("encoder", 0x11, "encoder_boom"),
         ("encoder", 0x12, "encoder_stick"), ("encoder", 0x13, "encoder_bucket"),
         ("valve", 0x21, "valve_boom"), ("valve", 0x22, "valve_stick"),
         ("valve", 0x23, "valve_bucket")]
EDS_FILES = {"encoder": "cia406_encoder.eds", "valve": "cia408_valve.eds",
             "controller": "controller.eds", "agent": "program_agent.eds"}


def cia306_number(text, node_id):
    """A CiA 306 number: decimal, 0x hex, 0 octal, terms joined by '+', $NODEID."""
    total = 0
    for term in text.split("+"):
        term = term.strip()
        if term.upper() == "$NODEID":
            if node_id is None:
                raise ValueError("$NODEID without a node id")
            total += node_id
            continue
        sign = -1 if term.startswith("-") else 1
        term = term.lstrip("+-")
        if term.lower().startswith("0x"):
            value = int(term, 16)
        elif len(term) > 1 and term.startswith("0"):
            value = int(term, 8)
        else:
            value = int(term, 10)
        total += sign * value
    return total


def float32(value):
    return struct.unpack("<f", struct.pack("<f", value))[0]


def decode_value(entry):
    """The entry's current value from its raw bytes (little-endian)."""
    raw = bytes.fromhex(entry["value_hex"])
    t = entry["data_type"]
    if t in SIGNED:
        return int.from_bytes(raw, "little", signed=True)
    if t in UNSIGNED:
        return int.from_bytes(raw, "little", signed=False)
    if t == REAL32:
        return struct.unpack("<f", raw)[0]
    if t == VISIBLE_STRING:
        return raw.decode("ascii")
    return raw


class Checker:
    def __init__(self):
        self.failures = []

    def expect(self, condition, message):
        if not condition:
            self.failures.append(message)

    def value_matches(self, entry, text, expected, node_id, where):
        t = entry["data_type"]
        try:
            if t in SIGNED or t in UNSIGNED:
                self.expect(cia306_number(text, node_id) == expected,
                            f"{where}: {text!r} != {expected}")
            elif t == REAL32:
                self.expect(float32(float(text)) == float32(expected),
                            f"{where}: {text!r} != {expected}")
            elif t == VISIBLE_STRING:
                self.expect(text == expected, f"{where}: {text!r} != {expected!r}")
            else:
                self.expect(bytes.fromhex(text) == expected, f"{where}: {text!r} != {expected!r}")
        except ValueError as error:
            self.failures.append(f"{where}: {text!r} unreadable ({error})")

    def check(self, path, table, dcf_node_id=None):
        parser = configparser.ConfigParser(interpolation=None, strict=True,
                                           comment_prefixes=(";",), inline_comment_prefixes=None)
        parser.optionxform = str.lower  # CiA 306 keys are case-insensitive
        with open(path, encoding="ascii") as handle:
            parser.read_file(handle)
        sections = {name.upper(): parser[name] for name in parser.sections()}
        name = pathlib.Path(path).name
        entries = table["entries"]
        by_index = {}
        for e in entries:
            by_index.setdefault(e["index"], []).append(e)

        for index, subs in by_index.items():
            head = f"{index:04X}"
            self.expect(head in sections, f"{name}: [{head}] missing")
            if head not in sections:
                continue
            code = subs[0]["object_code"]
            obj = sections[head]
            if code == 7:
                self.expect(len(subs) == 1 and subs[0]["subindex"] == 0,
                            f"{name}: VAR {head} with sub-indices")
                self.check_entry(name, head, obj, subs[0], dcf_node_id)
            else:
                self.expect(cia306_number(obj.get("objecttype", "0"), None) == code,
                            f"{name}: [{head}] ObjectType != {code}")
                self.expect(obj.get("parametername") == subs[0]["object_name"],
                            f"{name}: [{head}] ParameterName")
                self.expect(int(obj.get("subnumber", "-1")) == len(subs),
                            f"{name}: [{head}] SubNumber {obj.get('subnumber')} != {len(subs)}")
                for e in subs:
                    section = f"{index:04X}SUB{e['subindex']:X}"
                    self.expect(section in sections, f"{name}: [{section}] missing")
                    if section in sections:
                        self.check_entry(name, section, sections[section], e, dcf_node_id)

        # No object the table does not have.
        for section in sections:
            if len(section) >= 4 and all(c in "0123456789ABCDEF" for c in section[:4]) and (
                    len(section) == 4 or section[4:7] == "SUB"):
                index = int(section[:4], 16)
                self.expect(index in by_index, f"{name}: [{section}] is not in the table")
                if len(section) > 4 and index in by_index:
                    sub = int(section[7:], 16)
                    self.expect(any(e["subindex"] == sub for e in by_index[index]),
                                f"{name}: [{section}] is not in the table")

        # The three object lists partition the objects by range (CiA 306 4.5.2).
        expected = {"MANDATORYOBJECTS": [], "OPTIONALOBJECTS": [], "MANUFACTUREROBJECTS": []}
        for index in sorted(by_index):
            if index in (0x1000, 0x1001, 0x1018):
                expected["MANDATORYOBJECTS"].append(index)
            elif 0x2000 <= index < 0x6000:
                expected["MANUFACTUREROBJECTS"].append(index)
            else:
                expected["OPTIONALOBJECTS"].append(index)
        for list_name, indices in expected.items():
            self.expect(list_name in sections, f"{name}: [{list_name}] missing")
            if list_name not in sections:
                continue
            listed = sections[list_name]
            count = int(listed.get("supportedobjects", "-1"))
            self.expect(count == len(indices), f"{name}: [{list_name}] SupportedObjects {count}")
            got = [cia306_number(listed[str(i)], None) for i in range(1, count + 1)
                   if str(i) in listed]
            self.expect(sorted(got) == indices, f"{name}: [{list_name}] lists {got}")
            self.expect(len(listed) == count + 1, f"{name}: [{list_name}] extra keys")

        info = sections.get("DEVICEINFO")
        self.expect(info is not None, f"{name}: [DeviceInfo] missing")
        if info is not None:
            vendor = [e for e in entries if e["index"] == 0x1018 and e["subindex"] == 1][0]
            self.expect(cia306_number(info["vendornumber"], None) == vendor["default_integer"],
                        f"{name}: VendorNumber")
            self.expect(int(info["nrofrxpdo"]) == len([i for i in by_index if 0x1400 <= i < 0x1600]),
                        f"{name}: NrOfRXPDO")
            self.expect(int(info["nroftxpdo"]) == len([i for i in by_index if 0x1800 <= i < 0x1A00]),
                        f"{name}: NrOfTXPDO")
        if dcf_node_id is not None:
            commissioning = sections.get("DEVICECOMISSIONING")
            self.expect(commissioning is not None, f"{name}: [DeviceComissioning] missing")
            if commissioning is not None:
                self.expect(cia306_number(commissioning["nodeid"], None) == dcf_node_id,
                            f"{name}: NodeID")
        return len(entries)

    def check_entry(self, name, section, keys, e, dcf_node_id):
        where = f"{name}: [{section}]"
        self.expect(keys.get("parametername") == e["name"], f"{where} ParameterName")
        self.expect(cia306_number(keys.get("objecttype", "0x7"), None) == 7, f"{where} ObjectType")
        self.expect(cia306_number(keys.get("datatype", "0"), None) == e["data_type"],
                    f"{where} DataType {keys.get('datatype')} != {e['data_type']}")
        access = keys.get("accesstype", "")
        self.expect(access in ACCESS and access == e["access"], f"{where} AccessType {access}")
        self.expect(keys.get("pdomapping") == ("1" if e["pdo_mappable"] else "0"),
                    f"{where} PDOMapping")
        default = keys.get("defaultvalue")
        self.expect(default is not None, f"{where} DefaultValue missing")
        t = e["data_type"]
        if default is not None:
            if t in SIGNED or t in UNSIGNED:
                if e["default_plus_node_id"]:
                    self.expect("$NODEID" in default.upper(), f"{where} DefaultValue without $NODEID")
                    self.value_matches(e, default, e["default_integer"] + 7, 7, where + " DefaultValue")
                else:
                    self.value_matches(e, default, e["default_integer"], None, where + " DefaultValue")
            elif t == REAL32:
                self.value_matches(e, default, e["default_real"], None, where + " DefaultValue")
            elif t == VISIBLE_STRING:
                self.value_matches(e, default, e["default_text"], None, where + " DefaultValue")
            else:
                self.value_matches(e, default, e["default_text"].encode("ascii"), None,
                                   where + " DefaultValue")
        if e["has_limits"]:
            low, high = keys.get("lowlimit"), keys.get("highlimit")
            self.expect(low is not None and high is not None, f"{where} limits missing")
            if low is not None and high is not None:
                if t == REAL32:
                    self.value_matches(e, low, e["low_real"], None, where + " LowLimit")
                    self.value_matches(e, high, e["high_real"], None, where + " HighLimit")
                else:
                    self.value_matches(e, low, e["low"], None, where + " LowLimit")
                    self.value_matches(e, high, e["high"], None, where + " HighLimit")
        else:
            self.expect("lowlimit" not in keys and "highlimit" not in keys, f"{where} stray limits")
        if dcf_node_id is not None:
            value = keys.get("parametervalue")
            self.expect(value is not None, f"{where} ParameterValue missing")
            if value is not None:
                self.value_matches(e, value, decode_value(e), dcf_node_id, where + " ParameterValue")
        else:
            self.expect("parametervalue" not in keys, f"{where} ParameterValue in an EDS")


MUTATIONS = [
    ("DataType of 6004h", "[6004]\nParameterName=Position value\nObjectType=0x7\nDataType=0x0007",
     "[6004]\nParameterName=Position value\nObjectType=0x7\nDataType=0x0004"),
    ("AccessType of 6004h", "DataType=0x0007\nAccessType=ro\nDefaultValue=0x00000000\nPDOMapping=1",
     "DataType=0x0007\nAccessType=rw\nDefaultValue=0x00000000\nPDOMapping=1"),
    ("PDOMapping of 6004h", "AccessType=ro\nDefaultValue=0x00000000\nPDOMapping=1\nLowLimit",
     "AccessType=ro\nDefaultValue=0x00000000\nPDOMapping=0\nLowLimit"),
    ("default of 6001h", "DefaultValue=0x00040000\nPDOMapping=0\nLowLimit=0x00000001",
     "DefaultValue=0x00040001\nPDOMapping=0\nLowLimit=0x00000001"),
    ("high limit of 6004h", "HighLimit=0x0003FFFF", "HighLimit=0x0004FFFF"),
    ("node-relative EMCY COB-ID", "DefaultValue=$NODEID+0x80", "DefaultValue=0x80"),
    ("SubNumber of 1018h", "ParameterName=Identity object\nObjectType=0x9\nSubNumber=5",
     "ParameterName=Identity object\nObjectType=0x9\nSubNumber=4"),
    ("missing sub-index 1018h/4", "[1018sub4]", "[1018subF]"),
    ("an object list", "SupportedObjects=3\n1=0x1000\n2=0x1001\n3=0x1018",
     "SupportedObjects=3\n1=0x1000\n2=0x1001\n3=0x1017"),
    ("extra object", "[Comments]", "[2FFF]\nParameterName=x\nObjectType=0x7\nDataType=0x0005\n"
     "AccessType=ro\nDefaultValue=0\nPDOMapping=0\n\n[Comments]"),
]


def self_test(tool, out):
    """Every mutation of the encoder EDS must be caught."""
    table_path = out / "self_test.json"
    subprocess.run(tool + ["--device", "encoder", "--tables", str(table_path)], check=True)
    table = json.loads(table_path.read_text())
    original = (out / EDS_FILES["encoder"]).read_text()
    missed = []
    for what, old, new in MUTATIONS:
        if old not in original:
            missed.append(f"{what}: pattern not found (update the self-test)")
            continue
        mutated = out / "mutated.eds"
        mutated.write_text(original.replace(old, new, 1))
        checker = Checker()
        checker.check(mutated, table)
        if not checker.failures:
            missed.append(f"{what}: not detected")
        else:
            print(f"self-test: {what}: detected ({checker.failures[0]})")
    # A DCF whose ParameterValue differs from the node's value.
    node_table = out / "self_test_node.json"
    subprocess.run(tool + ["--device", "encoder", "--tables", str(node_table), "--node-id", "17"],
                   check=True)
    dcf = (out / "encoder_boom_11.dcf").read_text()
    old = "ParameterValue=0x40000191"
    if old in dcf:
        mutated = out / "mutated.dcf"
        mutated.write_text(dcf.replace(old, "ParameterValue=0x40000192", 1))
        checker = Checker()
        checker.check(mutated, json.loads(node_table.read_text()), 0x11)
        if not checker.failures:
            missed.append("DCF ParameterValue: not detected")
        else:
            print(f"self-test: DCF ParameterValue: detected ({checker.failures[0]})")
    else:
        missed.append("DCF ParameterValue: pattern not found")
    return missed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tool", required=True)
    parser.add_argument("--committed")
    parser.add_argument("--self-test", action="store_true")
    argv = sys.argv[1:]
    emulator = []
    if "--" in argv:  # the cross build's emulator command (e.g. qemu-aarch64 -L SYSROOT)
        emulator = [a for a in argv[argv.index("--") + 1:] if a]
        argv = argv[:argv.index("--")]
    args = parser.parse_args(argv)
    tool = emulator + [args.tool]
    checker = Checker()
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp)
        subprocess.run(tool + ["--machine", str(out)], check=True)
        checked = 0
        for device, eds in EDS_FILES.items():
            node = "1" if device == "controller" else "0"
            tables = out / f"{device}.json"
            args_node = ["--node-id", node] if node != "0" else []
            subprocess.run(tool + ["--device", device, "--tables", str(tables)] + args_node,
                           check=True)
            table = json.loads(tables.read_text())
            entries = checker.check(out / eds, table)
            checked += entries
            print(f"{eds}: {entries} sub-indices checked")
        for device, node_id, stem in NODES:
            tables = out / f"{stem}.json"
            subprocess.run(tool + ["--device", device, "--tables", str(tables), "--node-id",
                                   str(node_id)], check=True)
            table = json.loads(tables.read_text())
            dcf = out / f"{stem}_{node_id:02X}.dcf"
            entries = checker.check(dcf, table, node_id)
            checked += entries
            print(f"{dcf.name}: {entries} sub-indices checked")
        if args.committed:
            committed = pathlib.Path(args.committed)
            for generated in sorted(out.glob("*.eds")) + sorted(out.glob("*.dcf")):
                theirs = committed / generated.name
                checker.expect(theirs.exists() and filecmp.cmp(generated, theirs, shallow=False),
                               f"{theirs} differs from what excavator-eds writes now "
                               f"(regenerate: excavator-eds --machine {committed})")
        if args.self_test:
            for miss in self_test(tool, out):
                checker.failures.append("self-test: " + miss)
    for failure in checker.failures:
        print("FAIL:", failure)
    print(f"{checked} sub-indices in {len(EDS_FILES) + len(NODES)} files; "
          f"{len(checker.failures)} failures")
    return 1 if checker.failures else 0


if __name__ == "__main__":
    sys.exit(main())
