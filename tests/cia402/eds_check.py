#!/usr/bin/env python3
"""The EDS (hal/protocol/cia402_drive.eds, CiA 306) lists exactly the objects of the emulated drive's
dictionary, with the same data type, access, PDO mapping and default value.

usage: eds_check.py EDS NODE_ID DUMP_COMMAND...
DUMP_COMMAND prints the dictionary of the drive with that node id (ObjectDictionary::dump(): tab-separated
index, subindex, DataType, access, pdo, default, name, object name), e.g. `wmr-emulator --dump-od`.
The EDS is read with Python's configparser (an independent INI reader); CiA 306 structure is checked too:
object lists (SupportedObjects = count), SubNumber = number of sub sections, $NODEID defaults, NrOfRXPDO/
NrOfTXPDO against the PDO communication objects present. Exit 0 when they agree, 1 with every difference.
"""
import configparser
import subprocess
import sys


def fail(msgs):
    for m in msgs:
        print("FAIL:", m)
    sys.exit(1)


def parse_int(s, node_id):
    s = s.strip()
    if "$NODEID" in s.upper():
        rest = s.upper().replace("$NODEID", "").strip()
        base = 0
        if rest:
            if not rest.startswith("+"):
                raise ValueError(s)
            base = int(rest[1:], 0)
        return node_id + base
    return int(s, 0)


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    eds_path, node_id, cmd = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    dump = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    od = {}
    for line in dump.splitlines():
        f = line.split("\t")
        if len(f) != 8:
            fail([f"dump line not 8 fields: {line!r}"])
        idx, sub = int(f[0], 16), int(f[1])
        od[(idx, sub)] = dict(dtype=int(f[2], 16), access=f[3], pdo=int(f[4]), default=int(f[5]), name=f[6],
                              object=f[7])
    if len(od) < 10:
        fail([f"the dictionary dump has only {len(od)} entries"])

    cp = configparser.ConfigParser(strict=True, interpolation=None, comment_prefixes=(";",))
    cp.optionxform = str  # keys are case-sensitive in our comparison
    with open(eds_path, encoding="ascii") as fh:
        cp.read_file(fh)
    errs = []
    for sec, keys in {"FileInfo": ["FileName", "EDSVersion", "CreatedBy"],
                      "DeviceInfo": ["VendorName", "VendorNumber", "ProductNumber", "RevisionNumber",
                                     "NrOfRXPDO", "NrOfTXPDO", "BaudRate_500", "Granularity"]}.items():
        for k in keys:
            if not cp.has_option(sec, k):
                errs.append(f"[{sec}] lacks {k}")
    listed = []
    for sec in ("MandatoryObjects", "OptionalObjects", "ManufacturerObjects"):
        n = int(cp.get(sec, "SupportedObjects"), 0)
        items = [int(cp.get(sec, str(i)), 0) for i in range(1, n + 1)]
        extra = [k for k in cp.options(sec) if k not in ["SupportedObjects"] + [str(i) for i in range(1, n + 1)]]
        if extra:
            errs.append(f"[{sec}] has keys beyond SupportedObjects={n}: {extra}")
        listed += items
    for m in (0x1000, 0x1001, 0x1018):
        if m not in [int(cp.get("MandatoryObjects", str(i)), 0)
                     for i in range(1, int(cp.get("MandatoryObjects", "SupportedObjects")) + 1)]:
            errs.append(f"mandatory object 0x{m:04X} not in [MandatoryObjects]")
    if len(set(listed)) != len(listed):
        errs.append("an object is listed twice")

    eds = {}
    for idx in listed:
        sec = f"{idx:04X}"
        if not cp.has_section(sec):
            errs.append(f"object 0x{idx:04X} listed but no [{sec}] section")
            continue
        ot = int(cp.get(sec, "ObjectType", fallback="0x7"), 0)
        if ot == 0x7:
            eds[(idx, 0)] = (sec, cp[sec])
        elif ot in (0x8, 0x9):
            subs = [s for s in cp.sections() if s.upper().startswith(sec + "SUB")]
            if int(cp.get(sec, "SubNumber"), 0) != len(subs):
                errs.append(f"[{sec}] SubNumber={cp.get(sec, 'SubNumber')} but {len(subs)} sub sections")
            for s in subs:
                eds[(idx, int(s[len(sec) + 3:], 16))] = (s, cp[s])
        else:
            errs.append(f"[{sec}] ObjectType {ot:#x} unsupported")
    for s in cp.sections():
        if s[:4].isalnum() and len(s) >= 4 and all(c in "0123456789ABCDEFabcdef" for c in s[:4]):
            if int(s[:4], 16) not in listed:
                errs.append(f"section [{s}] is not in any object list")

    for key in sorted(set(od) | set(eds)):
        label = f"0x{key[0]:04X}:{key[1]}"
        if key not in eds:
            errs.append(f"{label} ({od[key]['name']}) is in the emulator's dictionary but not in the EDS")
            continue
        if key not in od:
            errs.append(f"{label} is in the EDS but not in the emulator's dictionary")
            continue
        sec, e = eds[key]
        o = od[key]
        try:
            dtype = int(e.get("DataType"), 0)
            access = e.get("AccessType").strip().lower()
            pdo = int(e.get("PDOMapping", "0"), 0)
            default = parse_int(e.get("DefaultValue", "0"), node_id)
        except (TypeError, ValueError) as ex:
            errs.append(f"[{sec}]: unreadable field ({ex})")
            continue
        if dtype != o["dtype"]:
            errs.append(f"{label}: DataType EDS 0x{dtype:04X}, emulator 0x{o['dtype']:04X}")
        if access != o["access"]:
            errs.append(f"{label}: AccessType EDS {access}, emulator {o['access']}")
        if pdo != o["pdo"]:
            errs.append(f"{label}: PDOMapping EDS {pdo}, emulator {o['pdo']}")
        if default != o["default"]:
            errs.append(f"{label}: DefaultValue EDS {default} ({e.get('DefaultValue')}), emulator {o['default']}")
        if e.get("ParameterName") != o["name"]:
            errs.append(f"{label}: ParameterName EDS {e.get('ParameterName')!r}, emulator {o['name']!r}")
    nr_rx = int(cp.get("DeviceInfo", "NrOfRXPDO"), 0)
    nr_tx = int(cp.get("DeviceInfo", "NrOfTXPDO"), 0)
    if nr_rx != len([i for i in listed if 0x1400 <= i <= 0x15FF]):
        errs.append(f"NrOfRXPDO={nr_rx} but {len([i for i in listed if 0x1400 <= i <= 0x15FF])} RPDO objects")
    if nr_tx != len([i for i in listed if 0x1800 <= i <= 0x19FF]):
        errs.append(f"NrOfTXPDO={nr_tx} but {len([i for i in listed if 0x1800 <= i <= 0x19FF])} TPDO objects")
    if errs:
        fail(errs)
    print(f"ok: the EDS and the dictionary of node {node_id} agree on {len(od)} entries "
          f"({len(listed)} objects)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
