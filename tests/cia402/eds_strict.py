#!/usr/bin/env python3
"""A strict CiA 306 reader for the EDS of the emulated drive (hal/protocol/cia402_drive.eds).

usage: eds_strict.py EDS [--self-test]

Written from CiA 306 (electronic data sheet specification, v1.3) as its rules are commonly implemented by
strict readers (lely-core's co_dev_parse_ini / dcf tools, CANopenNode's editor):
  - sections [FileInfo], [DeviceInfo], [MandatoryObjects], [OptionalObjects], [ManufacturerObjects]; every
    object index a hexadecimal section [IIII], every sub-index [IIIIsubS]; no duplicate section or key;
  - object lists: SupportedObjects=N and exactly the keys 1..N, each a hexadecimal index; 0x1000, 0x1001,
    0x1018 in [MandatoryObjects]; 0x2000-0x5FFF only in [ManufacturerObjects]; every object section listed;
  - an object: ParameterName; ObjectType 0x7 (VAR), 0x8 (ARRAY) or 0x9 (RECORD); a VAR has DataType (a
    basic type 0x0001-0x0007 here), AccessType (ro, wo, rw, rwr, rww, const), PDOMapping 0/1 and a
    DefaultValue that fits its type; an ARRAY/RECORD has SubNumber = its sub sections, sub 0 UNSIGNED8;
  - numbers: decimal, 0x hexadecimal or 0 octal; a node-id dependent value only as the formula
    `$NODEID+<number>` (CiA 306: the node id plus an offset). `$NODEID` alone is refused, as lely's parser
    refuses it (the reason the formula is kept with its offset);
  - [DeviceInfo]: BaudRate_* 0/1, NrOfRXPDO / NrOfTXPDO = the RPDO / TPDO communication objects present,
    Granularity 0..64;
  - what a drive that consumes SYNC and sends EMCY must describe (CiA 301): 0x1005 COB-ID SYNC and 0x1014
    COB-ID EMCY, and 0x1019 when it takes a SYNC counter.
--self-test: the EDS must pass, and each of several corrupted copies (bare $NODEID, a wrong SubNumber, an
unlisted object, a value out of range, a missing 0x1005) must be refused. Exit 0 ok, 1 refused / self-test failed.
"""
import re
import sys

SECTION = re.compile(r"^\[([^\]]+)\]$")
NUMBER = re.compile(r"^(0[xX][0-9A-Fa-f]+|0[0-7]*|[1-9][0-9]*|-[1-9][0-9]*)$")
NODEID = re.compile(r"^\$NODEID\+(0[xX][0-9A-Fa-f]+|0[0-7]*|[1-9][0-9]*)$", re.IGNORECASE)
RANGES = {0x0001: (0, 1), 0x0002: (-128, 127), 0x0003: (-32768, 32767), 0x0004: (-(1 << 31), (1 << 31) - 1),
          0x0005: (0, 0xFF), 0x0006: (0, 0xFFFF), 0x0007: (0, 0xFFFFFFFF)}
ACCESS = {"ro", "wo", "rw", "rwr", "rww", "const"}


def number(s):
    if not NUMBER.match(s):
        raise ValueError(f"'{s}' is not a CiA 306 number")
    return int(s, 0) if not (len(s) > 1 and s.startswith("0") and s[1] not in "xX") else int(s, 8)


def read(text):
    """Sections in order, refusing duplicates (sections and keys, case-insensitive as CiA 306 says)."""
    sections, errs, cur = {}, [], None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith(";"):
            continue
        m = SECTION.match(line)
        if m:
            cur = m.group(1).upper()
            if cur in sections:
                errs.append(f"line {n}: section [{m.group(1)}] twice")
            sections[cur] = {}
            continue
        if cur is None or "=" not in line:
            errs.append(f"line {n}: not 'key=value' inside a section: {raw!r}")
            continue
        k, v = (x.strip() for x in line.split("=", 1))
        if k.upper() in sections[cur]:
            errs.append(f"line {n}: key {k} twice in [{cur}]")
        sections[cur][k.upper()] = v
    return sections, errs


def check(text):
    s, errs = read(text)
    for req in ("FILEINFO", "DEVICEINFO", "MANDATORYOBJECTS", "OPTIONALOBJECTS", "MANUFACTUREROBJECTS"):
        if req not in s:
            errs.append(f"[{req}] missing")
    if errs:
        return errs
    listed = {}
    for lst in ("MANDATORYOBJECTS", "OPTIONALOBJECTS", "MANUFACTUREROBJECTS"):
        sec = s[lst]
        try:
            n = number(sec.get("SUPPORTEDOBJECTS", ""))
        except ValueError as e:
            errs.append(f"[{lst}] SupportedObjects: {e}")
            continue
        if set(sec) != {"SUPPORTEDOBJECTS"} | {str(i) for i in range(1, n + 1)}:
            errs.append(f"[{lst}] keys are not exactly SupportedObjects and 1..{n}")
        for i in range(1, n + 1):
            try:
                idx = number(sec.get(str(i), ""))
            except ValueError as e:
                errs.append(f"[{lst}] {i}: {e}")
                continue
            if idx in listed:
                errs.append(f"0x{idx:04X} listed twice")
            listed[idx] = lst
            if (0x2000 <= idx <= 0x5FFF) != (lst == "MANUFACTUREROBJECTS"):
                errs.append(f"0x{idx:04X} in the wrong list [{lst}]")
    for m in (0x1000, 0x1001, 0x1018):
        if listed.get(m) != "MANDATORYOBJECTS":
            errs.append(f"mandatory object 0x{m:04X} not in [MandatoryObjects]")
    obj_re = re.compile(r"^([0-9A-F]{4})(SUB([0-9A-F]{1,2}))?$")
    subs_of = {}
    for name in s:
        m = obj_re.match(name)
        if not m:
            if name not in ("FILEINFO", "DEVICEINFO", "DUMMYUSAGE", "MANDATORYOBJECTS", "OPTIONALOBJECTS",
                            "MANUFACTUREROBJECTS", "COMMENTS"):
                errs.append(f"section [{name}] is not a CiA 306 section")
            continue
        idx = int(m.group(1), 16)
        if idx not in listed:
            errs.append(f"[{name}] is not in an object list")
        if m.group(3) is not None:
            subs_of.setdefault(idx, []).append(int(m.group(3), 16))

    def var(name, sec, sub0=False):
        for k in ("PARAMETERNAME", "DATATYPE", "ACCESSTYPE", "DEFAULTVALUE", "PDOMAPPING"):
            if k not in sec:
                errs.append(f"[{name}] lacks {k.title()}")
                return
        try:
            dt = number(sec["DATATYPE"])
        except ValueError as e:
            errs.append(f"[{name}] DataType: {e}")
            return
        if dt not in RANGES:
            errs.append(f"[{name}] DataType 0x{dt:04X} is not a basic integer type")
            return
        if sub0 and dt != 0x0005:
            errs.append(f"[{name}] sub-index 0 must be UNSIGNED8")
        if sec["ACCESSTYPE"].lower() not in ACCESS:
            errs.append(f"[{name}] AccessType {sec['ACCESSTYPE']!r}")
        if sec["PDOMAPPING"] not in ("0", "1"):
            errs.append(f"[{name}] PDOMapping {sec['PDOMAPPING']!r}")
        v = sec["DEFAULTVALUE"]
        if "$NODEID" in v.upper():
            m = NODEID.match(v.replace(" ", ""))
            if not m:
                errs.append(f"[{name}] DefaultValue {v!r}: a node-id value must be $NODEID+<number>")
                return
            lo, hi = number(m.group(1)) + 1, number(m.group(1)) + 127
        else:
            try:
                lo = hi = number(v)
            except ValueError as e:
                errs.append(f"[{name}] DefaultValue: {e}")
                return
        rlo, rhi = RANGES[dt]
        if lo < rlo or hi > rhi:
            errs.append(f"[{name}] DefaultValue {v} outside DataType 0x{dt:04X}")

    for idx in sorted(listed):
        name = f"{idx:04X}"
        if name not in s:
            errs.append(f"0x{idx:04X} listed but no [{name}]")
            continue
        sec = s[name]
        if "PARAMETERNAME" not in sec:
            errs.append(f"[{name}] lacks ParameterName")
        try:
            ot = number(sec.get("OBJECTTYPE", "0x7"))
        except ValueError as e:
            errs.append(f"[{name}] ObjectType: {e}")
            continue
        if ot == 0x7:
            if subs_of.get(idx):
                errs.append(f"[{name}] is a VAR with sub sections")
            var(name, sec)
        elif ot in (0x8, 0x9):
            subs = sorted(subs_of.get(idx, []))
            try:
                sn = number(sec.get("SUBNUMBER", ""))
            except ValueError as e:
                errs.append(f"[{name}] SubNumber: {e}")
                continue
            if sn != len(subs):
                errs.append(f"[{name}] SubNumber={sn} but {len(subs)} sub sections")
            if 0 not in subs:
                errs.append(f"[{name}] has no sub-index 0")
            for sub in subs:
                var(f"{name}sub{sub:X}", s[f"{name}SUB{sub:X}"], sub0=sub == 0)
        else:
            errs.append(f"[{name}] ObjectType 0x{ot:X} not VAR/ARRAY/RECORD")
    di = s["DEVICEINFO"]
    for k, v in di.items():
        if k.startswith("BAUDRATE_") and v not in ("0", "1"):
            errs.append(f"[DeviceInfo] {k}={v}")
    try:
        if not 0 <= number(di.get("GRANULARITY", "")) <= 64:
            errs.append("[DeviceInfo] Granularity outside 0..64")
        if number(di.get("NROFRXPDO", "")) != len([i for i in listed if 0x1400 <= i <= 0x15FF]):
            errs.append("[DeviceInfo] NrOfRXPDO differs from the RPDO communication objects")
        if number(di.get("NROFTXPDO", "")) != len([i for i in listed if 0x1800 <= i <= 0x19FF]):
            errs.append("[DeviceInfo] NrOfTXPDO differs from the TPDO communication objects")
    except ValueError as e:
        errs.append(f"[DeviceInfo]: {e}")
    for need, why in ((0x1005, "COB-ID SYNC: the drive consumes SYNC (its TPDOs are synchronous)"),
                      (0x1014, "COB-ID EMCY: the drive sends EMCY"),
                      (0x1019, "synchronous counter overflow: the drive takes a SYNC counter")):
        if need not in listed:
            errs.append(f"0x{need:04X} missing ({why})")
    return errs


def self_test(text):
    bad = 0
    if check(text):
        print("FAIL: the EDS itself is refused")
        bad += 1
    cases = {
        "bare $NODEID": re.sub(r"\$NODEID\+0x0\b", "$NODEID", text, count=1),
        "wrong SubNumber": text.replace("SubNumber=2", "SubNumber=3", 1),
        "unlisted object": text + "\n[2100]\nParameterName=x\nObjectType=0x7\nDataType=0x0005\nAccessType=ro\n"
                                  "DefaultValue=0\nPDOMapping=0\n",
        "value out of range": re.sub(r"(\[1001\][^\[]*DefaultValue=)0", r"\g<1>0x100", text, count=1),
        "no 0x1005": text.replace("=0x1005\n", "=0x1006\n", 1),
    }
    for what, t in cases.items():
        if t == text:
            print(f"FAIL: self-test case '{what}' did not change the text")
            bad += 1
        elif not check(t):
            print(f"FAIL: a corrupted EDS ({what}) was accepted")
            bad += 1
        else:
            print(f"ok: refused ({what}): {check(t)[0]}")
    return bad


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    with open(sys.argv[1], encoding="ascii") as fh:
        text = fh.read()
    if "--self-test" in sys.argv[2:]:
        return 1 if self_test(text) else 0
    errs = check(text)
    for e in errs:
        print("FAIL:", e)
    if not errs:
        print(f"ok: {sys.argv[1]} is a strict CiA 306 EDS")
    return 1 if errs else 0


if __name__ == "__main__":
    sys.exit(main())
