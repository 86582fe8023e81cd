#!/usr/bin/env bash
# A bounded libFuzzer run of both cargo-fuzz targets (needs a nightly toolchain and
# `cargo install cargo-fuzz`). Usage: tools/cargo_fuzz.sh [SECONDS_PER_TARGET] (default 60).
# Seeds come from scenes/ and scenes/assets; crashes land in fuzz/artifacts/ and each one
# becomes a case in tests/scene_errors.rs or tests/fuzz.rs.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
mkdir -p fuzz/corpus/scene fuzz/corpus/obj
cp scenes/*.toml fuzz/corpus/scene/
printf 'mtllib m.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nnewmtl red\nKd 0.8 0.1 0.1\n' > fuzz/corpus/obj/seed
for target in scene obj; do
  cargo +nightly fuzz run -O "$target" "fuzz/corpus/$target" -- -max_total_time="$seconds" -rss_limit_mb=4096
done
