#!/usr/bin/python3
"""clang-tidy over the robot code's translation units, skipping those already found clean.

Usage: tidy_cached.py BUILD_DIR SOURCE_ROOT [-j N]

Runs clang-tidy (the tree's .clang-tidy, every warning an error) on each entry of
BUILD_DIR/compile_commands.json under SOURCE_ROOT/firmware or SOURCE_ROOT/hal, with the header filter
SOURCE_ROOT/(firmware|hal)/. A translation unit that came out clean is remembered by a hash of
everything its result depends on: clang-tidy's version, .clang-tidy, the header filter, the compile
command and the preprocessed source without the build tree's generated headers (so an edit to any
header of the tree it includes runs it again). The cache
is $WMR_LINT_CACHE (default ~/.cache/wmr-lint/tidy); WMR_LINT_CACHE=off runs every unit.
Exit 0 when every unit is clean, 1 otherwise (the findings are printed), 2 on a usage error.
"""
import concurrent.futures
import hashlib
import json
import os
import pathlib
import re
import shlex
import subprocess
import sys
import time


def preprocess_args(args):
    """The compile command with -c/-o replaced by -E to stdout."""
    out = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a == "-o":
            skip = True
            continue
        if a == "-c":
            continue
        out.append(a)
    return out + ["-E", "-o", "-"]


def source_text(preprocessed, build):
    """The preprocessed output without the lines of headers generated or copied into the build tree (the
    build identity hal/util/version_info.hpp changes with every commit; nettle's and inih's headers are
    outside the checks): a new commit does not run the units that include them again."""
    marker = re.compile(rb'^# \d+ "([^"]*)"')
    prefix = str(build).encode() + b"/"
    keep = []
    generated = False
    for line in preprocessed.splitlines():
        m = marker.match(line)
        if m:
            generated = m.group(1).startswith(prefix)
        if not generated:
            keep.append(line)
    return b"\n".join(keep)


def main():
    argv = sys.argv[1:]
    jobs = 2
    if "-j" in argv:
        i = argv.index("-j")
        try:
            jobs = int(argv[i + 1], 10)
        except (IndexError, ValueError):
            print("tidy_cached: -j needs a whole number", file=sys.stderr)
            return 2
        if jobs < 1:
            print("tidy_cached: -j needs a whole number >= 1", file=sys.stderr)
            return 2
        del argv[i:i + 2]
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    build, root = pathlib.Path(argv[0]).resolve(), pathlib.Path(argv[1]).resolve()
    db = json.loads((build / "compile_commands.json").read_text())
    unit_re = re.compile("^" + re.escape(str(root)) + "/(firmware|hal)/")
    header_filter = "^" + re.escape(str(root)) + "/(firmware|hal)/"
    units = [e for e in db if unit_re.match(e["file"])]
    if not units:
        print(f"tidy_cached: no firmware/ or hal/ unit in {build}/compile_commands.json", file=sys.stderr)
        return 1
    version = subprocess.run(["clang-tidy", "--version"], capture_output=True, text=True, check=True).stdout
    config = (root / ".clang-tidy").read_bytes()
    cache_env = os.environ.get("WMR_LINT_CACHE", str(pathlib.Path.home() / ".cache/wmr-lint/tidy"))
    cache = None if cache_env == "off" else pathlib.Path(cache_env)
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)

    def check(entry):
        args = entry["arguments"] if "arguments" in entry else shlex.split(entry["command"])
        h = hashlib.sha256()
        for part in (version.encode(), config, header_filter.encode(), json.dumps(args).encode()):
            h.update(part)
            h.update(b"\0")
        cacheable = cache is not None
        if cacheable:
            pre = subprocess.run(preprocess_args(args), cwd=entry["directory"], capture_output=True)
            cacheable = pre.returncode == 0  # else clang-tidy runs and reports the error
            h.update(source_text(pre.stdout, build))
        key = h.hexdigest()
        if cacheable and (cache / key).exists():
            return entry["file"], True, "", True
        r = subprocess.run(["clang-tidy", "-p", str(build), "--quiet", f"--header-filter={header_filter}",
                            entry["file"]], capture_output=True, text=True)
        text = "\n".join(l for l in (r.stdout + r.stderr).splitlines()
                         if l and not re.match(r"^\d+ warnings? (and \d+ errors? )?generated\.$", l)
                         and not l.startswith("Suppressed ") and not l.startswith("Use -header-filter")
                         and not l.startswith("Use -system-headers"))
        clean = r.returncode == 0 and "warning:" not in text and "error:" not in text
        if clean and cacheable:
            (cache / key).touch()
        return entry["file"], clean, text, False

    t0 = time.monotonic()
    failed = 0
    cached = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        for path, clean, text, hit in pool.map(check, units):
            cached += hit
            if not clean:
                failed += 1
                print(f"tidy_cached: {os.path.relpath(path, root)}:\n{text}")
    print(f"tidy_cached: {len(units)} units ({cached} unchanged since a clean run), {failed} with findings, "
          f"{time.monotonic() - t0:.0f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
