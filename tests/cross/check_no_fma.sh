#!/usr/bin/env bash
# Fails if a library contains fused multiply-add instructions (aarch64: fmadd/fmsub/fnmadd/fnmsub,
# vector fmla/fmls; x86_64: vfmadd/vfmsub/vfnmadd/vfnmsub): they round differently from a separate
# multiply and add, so host and target logs would stop being bit-identical.
# usage: check_no_fma.sh OBJDUMP LIBRARY...
set -euo pipefail
objdump=$1; shift
pattern='[[:space:]](fmadd|fmsub|fnmadd|fnmsub|fmla|fmls|vfn?m(add|sub)[0-9a-z]*)[[:space:]]'
status=0
for lib in "$@"; do
  hits=$("$objdump" -d -C "$lib" | awk -v pat="$pattern" '/^[0-9a-f]+ <.*>:$/ {fn = $0} $0 ~ pat {print fn " " $0}' || true)
  if [[ -n $hits ]]; then
    echo "FAIL: $(basename "$lib"): $(echo "$hits" | wc -l) fused multiply-add instructions:"
    echo "$hits" | head -20 | sed 's/^/  /'
    status=1
  else
    echo "ok: $(basename "$lib"): no fused multiply-add instructions"
  fi
done
exit $status
