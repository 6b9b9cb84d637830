#!/usr/bin/python3
"""Compare two runs of the same scenario (host vs target): CSV logs (decimal or C99 hex floats) or JSON
metrics. Passes when every value agrees to --rtol relative; reports how many values are bit-identical.

  compare_runs.py [--rtol 1e-9] [--require-identical] HOST_FILE TARGET_FILE

Relative difference of a value pair: |a - b| / max(|a|, |b|, floor), where floor = 1e-9 * (largest |value|
of that column) keeps signals that cross zero (tracking errors) from dividing by ~0.
"""
import argparse
import csv
import json
import math
import struct
import sys


def num(text):
    t = text.strip()
    if 'x' in t.lower() and 'p' in t.lower():
        return float.fromhex(t)
    return float(t)


def read_table(path):
    if path.endswith('.json'):
        with open(path) as f:
            data = json.load(f)
        header, row = [], []

        def walk(prefix, v):
            if isinstance(v, dict):
                for k in sorted(v):
                    walk(f'{prefix}{k}.', v[k])
            elif isinstance(v, list):
                for i, x in enumerate(v):
                    walk(f'{prefix}{i}.', x)
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                header.append(prefix.rstrip('.'))
                row.append(float(v))
        walk('', data)
        return header, [row]
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if not rows:
        raise SystemExit(f'{path}: empty')
    return rows[0], [[num(x) for x in r] for r in rows[1:] if r]


def bits(x):
    return struct.unpack('<q', struct.pack('<d', x))[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--rtol', type=float, default=1e-9)
    ap.add_argument('--require-identical', action='store_true')
    ap.add_argument('host')
    ap.add_argument('target')
    a = ap.parse_args()
    h_head, h_rows = read_table(a.host)
    t_head, t_rows = read_table(a.target)
    if h_head != t_head:
        print(f'FAIL: different columns:\n  {h_head}\n  {t_head}')
        return 1
    if len(h_rows) != len(t_rows):
        print(f'FAIL: {len(h_rows)} rows on the host, {len(t_rows)} on the target')
        return 1
    ncol = len(h_head)
    scale = [0.0] * ncol
    for rows in (h_rows, t_rows):
        for r in rows:
            if len(r) != ncol:
                print('FAIL: ragged row')
                return 1
            for j, x in enumerate(r):
                if math.isfinite(x):
                    scale[j] = max(scale[j], abs(x))
    total = identical = 0
    worst = (0.0, None, None, 0.0, 0.0)
    max_ulp = 0
    for i, (hr, tr) in enumerate(zip(h_rows, t_rows)):
        for j, (x, y) in enumerate(zip(hr, tr)):
            total += 1
            if bits(x) == bits(y) or (math.isnan(x) and math.isnan(y)):
                identical += 1
                continue
            if not (math.isfinite(x) and math.isfinite(y)):
                rel = math.inf
            else:
                rel = abs(x - y) / max(abs(x), abs(y), 1e-9 * scale[j], 1e-300)
                if (x > 0) == (y > 0):
                    max_ulp = max(max_ulp, abs(bits(x) - bits(y)))
            if rel > worst[0]:
                worst = (rel, i, h_head[j], x, y)
    print(f'{a.host} vs {a.target}: {len(h_rows)} rows x {ncol} columns, '
          f'{identical}/{total} values bit-identical, max relative difference {worst[0]:.3g}'
          + (f' (row {worst[1]}, {worst[2]}: {worst[3]!r} vs {worst[4]!r}, max {max_ulp} ulp)' if worst[1] is not None else ''))
    if worst[0] > a.rtol:
        print(f'FAIL: relative difference {worst[0]:.3g} > {a.rtol:g}')
        return 1
    if a.require_identical and identical != total:
        print('FAIL: not bit-identical')
        return 1
    print('ok' + (' (bit-identical)' if identical == total else ''))
    return 0


if __name__ == '__main__':
    sys.exit(main())
