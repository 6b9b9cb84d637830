#!/usr/bin/python3
"""Size and stack report of the firmware (the code built under the firmware rules), see cmake/SizeReport.cmake.

  size_report.py --size SIZE_TOOL --inputs MANIFEST [--arch A] [--build-type T] [--max-frame BYTES]
                 [--max-static-ram TARGET=BYTES]... [--top N] [--no-stack | --ram-only] (--out PREFIX | --check-only)

MANIFEST lines (tab-separated): TYPE  TARGET  FILE  OBJECT...   (written by CMake at generate time).
Reports:
  * .text/.data/.bss of every firmware library (sum over its objects) and executable (binutils `size`,
    Berkeley format: text = code + read-only data (.rodata, .eh_frame, relocation tables); data = every
    allocated writable section with contents (.data, .data.rel.ro: constant data with load-time pointer
    relocations in a position-independent executable, .got, .dynamic, .init_array); bss);
  * the static RAM of every executable, data + bss, with its writable sections (`size -A`), checked against
    --max-static-ram TARGET=BYTES (e.g. wmr-firmware=65536);
  * the largest stack frames from the .su files (-fstack-usage) next to the objects;
  * the worst call chains from the .ci files (-fcallgraph-info=su): the largest sum of frames along a call
    path inside the firmware code (calls into the C/C++ libraries are listed, their frames are not known).
Exit status 1 when a frame exceeds --max-frame or is unbounded (dynamic: VLA/alloca), a chain is recursive,
or an executable's static RAM exceeds its --max-static-ram (--ram-only: only the static RAM is checked).
The executables are measured when the script runs (the CMake target re-runs it whenever a firmware target
was rebuilt; the CTests run it at test time), never from an earlier report.
"""
import argparse
import json
import os
import re
import struct
import subprocess
import sys


def run_size(tool, path):
    """Totals (text, data, bss) of a file; for an archive the sum over its members."""
    out = subprocess.run([tool, '-t', path], check=True, capture_output=True, text=True).stdout
    lines = [l for l in out.splitlines() if l.strip()]
    # Berkeley format: text data bss dec hex filename; with -t the last line is the total
    f = lines[-1].split()
    return int(f[0]), int(f[1]), int(f[2])


def has_interp(path):
    """True when the ELF file asks for a program interpreter (PT_INTERP): dynamically linked."""
    with open(path, 'rb') as f:
        ident = f.read(64)
        if ident[:4] != b'\x7fELF' or ident[4] != 2:  # 64-bit ELF only (x86_64, aarch64)
            return False
        end = '<' if ident[5] == 1 else '>'
        phoff, = struct.unpack_from(end + 'Q', ident, 32)
        phentsize, phnum = struct.unpack_from(end + 'HH', ident, 54)
        f.seek(phoff)
        table = f.read(phentsize * phnum)
    return any(struct.unpack_from(end + 'I', table, i * phentsize)[0] == 3 for i in range(phnum))  # PT_INTERP


RAM_SECTION_PREFIXES = ('.data', '.got', '.dynamic', '.init_array', '.fini_array', '.preinit_array', '.tdata',
                        '.tbss', '.bss')


def ram_sections(tool, path):
    """The writable sections (data + bss) of a file as [(name, bytes)], from `size -A` (System V format)."""
    try:
        out = subprocess.run([tool, '-A', path], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    secs = []
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith(RAM_SECTION_PREFIXES) and f[1].isdigit() and int(f[1]) > 0:
            secs.append((f[0], int(f[1])))
    return secs


def largest_objects(size_tool, path, n=12):
    """The n largest data/bss objects of an executable (nm next to the size tool)."""
    nm = re.sub(r'size$', 'nm', size_tool)
    try:
        out = subprocess.run([nm, '-C', '-S', '--size-sort', path], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    objs = []
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in 'bBdDrR':
            objs.append({'bytes': int(parts[1], 16), 'section': {'b': 'bss', 'd': 'data', 'r': 'rodata'}[parts[2].lower()],
                         'symbol': parts[3]})
    objs.sort(key=lambda o: -o['bytes'])
    return objs[:n]


def read_manifest(path):
    items = []
    with open(path) as f:
        for line in f:
            line = line.rstrip('\n')
            if not line:
                continue
            parts = line.split('\t')
            kind, target, file_ = parts[0], parts[1], parts[2]
            objects = [p for p in parts[3:] if p]
            items.append({'kind': kind, 'target': target, 'file': file_, 'objects': objects})
    return items


SU_RE = re.compile(r'^(?P<loc>.*?):(?P<line>\d+):(?P<col>\d+):(?P<func>.*)\t(?P<bytes>\d+)\t(?P<qual>[a-z,]+)$')


def aux_file(obj, ext):
    base = obj[:-2] if obj.endswith('.o') else obj
    return base + ext


def read_su(objects):
    frames = []
    for obj in objects:
        su = aux_file(obj, '.su')
        if not os.path.exists(su):
            continue
        with open(su) as f:
            for line in f:
                m = SU_RE.match(line.rstrip('\n'))
                if m:
                    frames.append({'function': m['func'], 'bytes': int(m['bytes']), 'qualifier': m['qual'],
                                   'location': f"{os.path.relpath(m['loc']) if os.path.isabs(m['loc']) else m['loc']}:{m['line']}"})
    return frames


NODE_RE = re.compile(r'node: \{ title: "(?P<title>[^"]*)" label: "(?P<label>[^"]*)"')
EDGE_RE = re.compile(r'edge: \{ sourcename: "(?P<src>[^"]*)" targetname: "(?P<dst>[^"]*)"')
STACK_RE = re.compile(r'\\n(\d+) bytes \(([a-z,]+)\)')


def read_ci(objects):
    """Call graph over all objects: nodes {asm name: (pretty name, bytes or None)}, edges {src: set(dst)}."""
    nodes, edges = {}, {}
    for obj in objects:
        ci = aux_file(obj, '.ci')
        if not os.path.exists(ci):
            continue
        with open(ci) as f:
            text = f.read()
        for m in NODE_RE.finditer(text):
            label = m['label']
            pretty = label.split('\\n')[0]
            if pretty.strip() in ('', ')'):  # GCC prints variadic declarations as ")": use the symbol
                pretty = m['title']
            s = STACK_RE.search(label)
            prev = nodes.get(m['title'])
            if s is not None or prev is None:
                nodes[m['title']] = (pretty, int(s.group(1)) if s else None)
        for m in EDGE_RE.finditer(text):
            edges.setdefault(m['src'], set()).add(m['dst'])
    return nodes, edges


def worst_chains(nodes, edges):
    """For every defined function: the largest sum of frames down any call path, with the path."""
    memo, recursive = {}, set()
    state = {}

    def visit(n):
        if n in memo:
            return memo[n]
        if state.get(n) == 'busy':
            recursive.add(n)
            return (0, [], set())
        state[n] = 'busy'
        pretty, own = nodes.get(n, (n, None))
        best = (0, [], set())
        externals = set()
        for d in sorted(edges.get(n, ())):
            if d == '__indirect_call':
                externals.add('(indirect calls: virtual bus methods, callbacks; not followed)')
                continue
            if d not in nodes or nodes[d][1] is None:
                externals.add(nodes.get(d, (d, None))[0])
                continue
            sub = visit(d)
            externals |= sub[2]
            if sub[0] > best[0]:
                best = sub
        res = ((own or 0) + best[0], [pretty] + best[1], externals)
        state[n] = 'done'
        memo[n] = res
        return res

    out = []
    for n, (pretty, own) in nodes.items():
        if own is None:
            continue
        total, path, ext = visit(n)
        out.append({'root': pretty, 'bytes': total, 'path': path, 'external_calls': sorted(ext)})
    out.sort(key=lambda c: -c['bytes'])
    return out, sorted(nodes.get(r, (r, None))[0] for r in recursive)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--size', required=True)
    ap.add_argument('--inputs', required=True)
    ap.add_argument('--arch', default='')
    ap.add_argument('--build-type', default='')
    ap.add_argument('--max-frame', type=int, default=4096)
    ap.add_argument('--top', type=int, default=15)
    ap.add_argument('--out')
    ap.add_argument('--check-only', action='store_true')
    ap.add_argument('--no-stack', action='store_true', help='built without -fstack-usage: sizes only')
    ap.add_argument('--ram-only', action='store_true', help='check the static RAM limits only (no stack frames)')
    ap.add_argument('--build-step', action='store_true',
                    help='with --out: print one summary line and exit 0 (the CTests are the check)')
    ap.add_argument('--max-static-ram', action='append', default=[], metavar='TARGET=BYTES',
                    help='largest data + bss of an executable target')
    a = ap.parse_args()
    ram_limits = {}
    for spec in a.max_static_ram:
        name, eq, val = spec.partition('=')
        if not eq or not name or not val.isdigit():
            ap.error(f'--max-static-ram {spec!r}: expected TARGET=BYTES')
        ram_limits[name] = int(val)
    if a.ram_only:
        a.no_stack = True
    items = read_manifest(a.inputs)

    libs, exes, all_objects = [], [], []
    for it in items:
        all_objects += it['objects']
        if it['kind'] == 'STATIC_LIBRARY' and os.path.exists(it['file']):
            t, d, b = run_size(a.size, it['file'])
            libs.append({'target': it['target'], 'file': os.path.basename(it['file']), 'text': t, 'data': d, 'bss': b})
        elif it['kind'] == 'EXECUTABLE' and os.path.exists(it['file']):
            t, d, b = run_size(a.size, it['file'])
            linkage = 'dynamic' if has_interp(it['file']) else 'static'
            exes.append({'target': it['target'], 'file': os.path.basename(it['file']), 'text': t, 'data': d, 'bss': b,
                         'static_ram': d + b, 'static_ram_limit': ram_limits.get(it['target']),
                         'ram_sections': [{'section': n, 'bytes': v} for n, v in ram_sections(a.size, it['file'])],
                         'linkage': linkage, 'file_bytes': os.path.getsize(it['file']),
                         'largest_objects': largest_objects(a.size, it['file'])})
    if a.ram_only:
        frames, chains, recursive = [], [], []
    else:
        frames = read_su(all_objects)
        frames.sort(key=lambda f: -f['bytes'])
        nodes, edges = read_ci(all_objects)
        chains, recursive = worst_chains(nodes, edges)

    problems = []
    measured = {e['target'] for e in exes}
    for name, limit in sorted(ram_limits.items()):
        if name not in measured:
            problems.append(f'--max-static-ram {name}: no such firmware executable (built?)')
    for e in exes:
        if e['static_ram_limit'] is not None and e['static_ram'] > e['static_ram_limit']:
            problems.append(f"static RAM of {e['target']}: {e['static_ram']} bytes (data {e['data']} + bss {e['bss']}) "
                            f"> {e['static_ram_limit']}")
    for f in frames:
        if f['bytes'] > a.max_frame:
            problems.append(f"frame of {f['bytes']} bytes > {a.max_frame}: {f['function']} ({f['location']})")
        if 'dynamic' in f['qualifier'] and 'bounded' not in f['qualifier']:
            problems.append(f"unbounded dynamic stack frame: {f['function']} ({f['location']})")
    for r in recursive:
        problems.append(f'recursion (stack depth not bounded statically): {r}')
    if not frames and not a.no_stack:
        problems.append('no .su files found: configure with -DWMR_STACK_USAGE=ON and build the firmware')

    lines = []
    lines.append(f"Firmware size and stack report ({a.arch or 'host'}, {a.build_type or 'default build type'})")
    lines.append('')
    lines.append('Static footprint, binutils size (bytes):')
    lines.append(f"  {'target':<28}{'text':>10}{'data':>10}{'bss':>10}")
    tot = [0, 0, 0]
    for l in libs:
        lines.append(f"  {l['target']:<28}{l['text']:>10}{l['data']:>10}{l['bss']:>10}")
        tot = [tot[0] + l['text'], tot[1] + l['data'], tot[2] + l['bss']]
    lines.append(f"  {'all firmware libraries':<28}{tot[0]:>10}{tot[1]:>10}{tot[2]:>10}")
    for e in exes:
        lines.append(f"  {e['target'] + ' (' + e['linkage'] + ')':<28}{e['text']:>10}{e['data']:>10}{e['bss']:>10}"
                     f"   file {e['file_bytes']} bytes")
    lines.append('')
    lines.append('Static RAM of the executables (data + bss; data includes .data.rel.ro, .got, .dynamic):')
    for e in exes:
        limit = e['static_ram_limit']
        verdict = '' if limit is None else (f", limit {limit}: {'ok' if e['static_ram'] <= limit else 'OVER'}"
                                            f" ({limit - e['static_ram']:+d})")
        lines.append(f"  {e['target']:<28}{e['static_ram']:>10} bytes{verdict}")
        if e['ram_sections']:
            lines.append('    ' + ', '.join(f"{s['section']} {s['bytes']}" for s in e['ram_sections']))
    for e in exes:
        if e['largest_objects']:
            lines.append(f"  largest static objects of {e['target']}:")
            for o in e['largest_objects']:
                lines.append(f"    {o['bytes']:>8}  {o['section']:<7} {o['symbol']}")
    lines.append('')
    if a.ram_only:
        lines.append('Stack frames: not checked (--ram-only)')
    elif a.no_stack:
        lines.append('Stack frames: not measured (configure with -DWMR_STACK_USAGE=ON)')
    lines.append(f'Largest stack frames (-fstack-usage), {len(frames)} functions, limit {a.max_frame} bytes:')
    for f in frames[:a.top]:
        lines.append(f"  {f['bytes']:>6}  {f['qualifier']:<15} {f['function']}  [{f['location']}]")
    lines.append('')
    lines.append('Worst call chains inside the firmware code (-fcallgraph-info=su; sum of frames, library calls excluded):')
    seen = 0
    for c in chains:
        if seen >= 5:
            break
        seen += 1
        lines.append(f"  {c['bytes']:>6}  {' -> '.join(c['path'])}")
        if c['external_calls']:
            lines.append(f"          library calls below: {', '.join(c['external_calls'][:12])}"
                         + (' ...' if len(c['external_calls']) > 12 else ''))
    lines.append('')
    lines.append('Problems: ' + ('none' if not problems else ''))
    lines += ['  ' + p for p in problems]
    text = '\n'.join(lines) + '\n'

    if not a.check_only:
        with open(a.out + '.txt', 'w') as f:
            f.write(text)
        with open(a.out + '.json', 'w') as f:
            json.dump({'arch': a.arch, 'build_type': a.build_type, 'libraries': libs, 'executables': exes,
                       'total_libraries': dict(zip(('text', 'data', 'bss'), tot)),
                       'stack_frames': frames[:50], 'call_chains': chains[:20], 'problems': problems}, f, indent=2,
                      allow_nan=False)  # valid JSON or a ValueError, never NaN/Infinity
    if a.build_step and not a.check_only:
        ram = ', '.join(f"{e['target']} static RAM {e['static_ram']} B" +
                        ('' if e['static_ram_limit'] is None else f" (limit {e['static_ram_limit']})") for e in exes)
        print(f"size-report: {ram}; {len(problems)} problem(s); {a.out}.txt")
        return 0
    sys.stdout.write(text)
    return 1 if problems else 0


if __name__ == '__main__':
    sys.exit(main())
