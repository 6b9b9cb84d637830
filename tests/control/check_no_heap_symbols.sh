#!/usr/bin/env bash
# Fails if a firmware library (or object file) needs heap or exception machinery: inspects its undefined
# symbols. CTest firmware_no_heap_no_exceptions passes every library wmr-firmware links and its objects.
# usage: check_no_heap_symbols.sh NM [--allow MEMBER:SYM[,SYM...]]... LIBRARY_OR_OBJECT...
# --allow: symbols a third-party archive member references on a path we never take, e.g. Debian's inih
# (libinih.a, ini.c.o): malloc/realloc/free of its heap line buffer (ini_use_stack = false), which
# firmware/config never selects; zero heap at run time is proven by the alloc-counter test
# (tests/cross heap_count_test: AllocCounter.LoadingAConfigurationAllocatesNothing).
set -euo pipefail
nm_tool=$1; shift
allowed=()
while [[ $# -gt 0 && $1 == --allow ]]; do
  allowed+=("$2"); shift 2
done
[[ $# -gt 0 ]] || { echo "FAIL: no library given"; exit 1; }
forbidden='operator new|operator delete|\bmalloc\b|\bcalloc\b|\brealloc\b|\bfree\b|__cxa_throw|__cxa_allocate_exception|__cxa_begin_catch|__cxa_end_catch|__cxa_rethrow|__gxx_personality|_Unwind_Resume|typeinfo for|__dynamic_cast|std::__throw_'
status=0
for lib in "$@"; do
  # -A: every line starts with "archive:member:" (or "object:"), so an allowance names its member.
  hits=$("$nm_tool" -A -C -u "$lib" | grep -E "$forbidden" || true)
  allowed_hits=""
  for a in "${allowed[@]}"; do
    member=${a%%:*}; syms=${a#*:}
    for sym in ${syms//,/ }; do
      pattern=":${member}:[[:space:]]+U ${sym}\$"
      allowed_hits+=$(grep -E "$pattern" <<<"$hits" || true)$'\n'
      hits=$(grep -vE "$pattern" <<<"$hits" || true)
    done
  done
  if [[ -n $hits ]]; then
    echo "FAIL: $(basename "$lib") needs heap or exception symbols:"
    echo "$hits" | sed 's/^/  /'
    status=1
  else
    n_allowed=$(grep -c ' U ' <<<"$allowed_hits" || true)
    note=""
    [[ $n_allowed -eq 0 ]] || note=" (allowed by --allow: $(grep -oE 'U [a-z_]+' <<<"$allowed_hits" | cut -c3- | tr '\n' ' '))"
    echo "ok: $(basename "$lib"): $("$nm_tool" -C -u "$lib" | grep -c ' U ' || true) undefined symbols, none of heap/exceptions$note"
  fi
done
exit $status
