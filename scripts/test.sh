#!/usr/bin/env bash
# Builds everything and runs every test suite: the command the README gives and CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
cmake --preset release
cmake --build --preset release
ctest --preset release
