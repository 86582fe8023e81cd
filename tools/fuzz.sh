#!/usr/bin/env bash
# A longer bounded fuzz run of the scene parser and the OBJ/MTL and PLY loaders (see tests/fuzz.rs).
# Usage: tools/fuzz.sh [ITERATIONS]   (default 200000; the test suite runs 3000)
set -euo pipefail
cd "$(dirname "$0")/.."
PRISM_FUZZ_ITERATIONS="${1:-200000}" cargo test --release --test fuzz -- --nocapture
