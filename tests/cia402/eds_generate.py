#!/usr/bin/env python3
"""Writes the CiA 306 EDS of the emulated CiA 402 drive (hal/protocol/cia402_drive.eds) from its dictionary.

usage: eds_generate.py OD_DUMP_PROGRAM OUT.eds
OD_DUMP_PROGRAM N prints the dictionary of the drive with node id N (tests/cia402/od_dump.cpp). Values that
differ between two node ids by the node-id difference are node-id dependent and written `$NODEID+<value>`
(CiA 306: the node-id formula, always with its offset, so strict readers such as lely's take it).
Run it after a change of sim/drivers/cia402_drive.cpp's dictionary; eds_check.py and eds_strict.py check it.
"""
import subprocess
import sys

HEADER = """; CiA 306 electronic data sheet of the emulated CiA 402 drive (sim/drivers/cia402_drive.cpp), written by
; tests/cia402/eds_generate.py from its dictionary. tests/cia402/eds_check.py fails if this file and the
; emulator's dictionary (wmr-emulator --dump-od) differ; tests/cia402/eds_strict.py checks CiA 306's rules.
; What the drive has: NMT slave, heartbeat producer (0x1017) and one consumer (0x1016), SYNC consumer (0x1005,
; 0x1019 = 0: SYNC without counter until written), EMCY producer (0x1014), expedited SDO server only, RPDO1-4
; and TPDO1-4 enabled by default with the CiA 402 predefined mappings, CiA 402 cyclic synchronous torque
; (0x6060 = 10) only.
"""


def dump(prog, node):
    out = subprocess.run([prog, str(node)], check=True, capture_output=True, text=True).stdout
    rows = {}
    for line in out.splitlines():
        f = line.split("\t")
        rows[(int(f[0], 16), int(f[1]))] = dict(dtype=int(f[2], 16), access=f[3], pdo=int(f[4]),
                                                default=int(f[5]), name=f[6], object=f[7])
    return rows


def fmt(v, dtype):
    if dtype in (0x0002, 0x0003, 0x0004):  # signed: decimal
        return str(v)
    return str(v) if v < 10 else f"0x{v:X}"


def main():
    prog, out_path = sys.argv[1], sys.argv[2]
    a, b = dump(prog, 1), dump(prog, 2)
    objects = {}
    for (idx, sub), r in sorted(a.items()):
        objects.setdefault(idx, []).append((sub, r))
    lines = [HEADER, "[FileInfo]", "FileName=cia402_drive.eds", "FileVersion=2", "FileRevision=0", "EDSVersion=4.0",
             "Description=wmr-sofbc emulated CiA 402 servo drive (cyclic synchronous torque)",
             "CreationTime=12:00PM", "CreationDate=12-16-2026", "CreatedBy=wmr-sofbc",
             "ModificationTime=12:00PM", "ModificationDate=12-22-2026", "ModifiedBy=wmr-sofbc", "",
             "[DeviceInfo]", "VendorName=wmr-sofbc emulator", "VendorNumber=0x00000571",
             "ProductName=wmr-emulator CiA 402 drive", "ProductNumber=0x0000402A", "RevisionNumber=0x00010000",
             "OrderCode=none"]
    for rate, on in ((10, 0), (20, 0), (50, 0), (125, 1), (250, 1), (500, 1), (800, 0), (1000, 1)):
        lines.append(f"BaudRate_{rate}={on}")
    nr_rx = len([i for i in objects if 0x1400 <= i <= 0x15FF])
    nr_tx = len([i for i in objects if 0x1800 <= i <= 0x19FF])
    lines += ["SimpleBootUpMaster=0", "SimpleBootUpSlave=1", "Granularity=8", "DynamicChannelsSupported=0",
              "GroupMessaging=0", f"NrOfRXPDO={nr_rx}", f"NrOfTXPDO={nr_tx}", "LSS_Supported=0", "",
              "[DummyUsage]"] + [f"Dummy000{i}=0" for i in range(1, 8)] + [""]
    mandatory = [i for i in objects if i in (0x1000, 0x1001, 0x1018)]
    manufacturer = [i for i in objects if 0x2000 <= i <= 0x5FFF]
    optional = [i for i in objects if i not in mandatory and i not in manufacturer]
    for name, items in (("MandatoryObjects", mandatory), ("OptionalObjects", optional),
                        ("ManufacturerObjects", manufacturer)):
        lines.append(f"[{name}]")
        lines.append(f"SupportedObjects={len(items)}")
        lines += [f"{n}=0x{i:04X}" for n, i in enumerate(items, 1)]
        lines.append("")

    def var(section, key, r):
        d = b[key]["default"] - r["default"]
        value = f"$NODEID+0x{r['default'] - 1:X}" if d == 1 else fmt(r["default"], r["dtype"])
        return [f"[{section}]", f"ParameterName={r['name']}", "ObjectType=0x7", f"DataType=0x{r['dtype']:04X}",
                f"AccessType={r['access']}", f"DefaultValue={value}", f"PDOMapping={r['pdo']}", ""]

    for idx, subs in objects.items():
        if len(subs) == 1 and subs[0][0] == 0 and not subs[0][1]["object"]:
            lines += var(f"{idx:04X}", (idx, 0), subs[0][1])
            continue
        entries_of_one_type = len({r["dtype"] for s, r in subs if s > 0}) == 1
        object_type = "0x8" if entries_of_one_type and idx not in (0x1018,) and not (0x1400 <= idx <= 0x1BFF) else "0x9"
        lines += [f"[{idx:04X}]", f"ParameterName={subs[0][1]['object'] or subs[0][1]['name']}",
                  f"ObjectType={object_type}", f"SubNumber={len(subs)}", ""]
        for s, r in subs:
            lines += var(f"{idx:04X}sub{s:X}", (idx, s), r)
    with open(out_path, "w", encoding="ascii", newline="\n") as fh:
        fh.write("\n".join(lines).rstrip("\n") + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
