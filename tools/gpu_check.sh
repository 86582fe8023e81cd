#!/usr/bin/env bash
# One prepared check of prism on a GPU: everything it measures lands in one folder.
#
#   tools/gpu_check.sh [--quick] OUT
#
# Steps, each under a timeout inside one overall deadline (8 minutes; --quick: 2), each
# logged to OUT/STEP.log with its status in OUT/steps.tsv:
#   build        cargo build --release (skipped when $PRISM names a built binary)
#   info         prism info: the adapters, limits, features and the tuning chosen
#   gpu_tests    the GPU test binary (cargo test --release --test gpu; $PRISM_GPU_TESTS
#                names a prebuilt one, from `cargo test --release --test gpu --no-run`)
#   trace        prism bench trace: bunny and the 1M mesh, trace workgroups 32..256
#   suite        prism bench suite at 1024² (the generated 1M mesh included)
#   specialise   prism bench specialisation at 1024²
#   showcase     the showcase at 1920×1080, 64 spp
#   workgroups   the showcase at 1920×1080, 16 spp, with render workgroups 8x8 8x4 16x8 16x16
#   headline     bunny and the 1M mesh at 1080p (camera + shadow rays), and the time to
#                RMSE 0.002 on the soft-shadow and glass scenes
# then OUT/summary.json and OUT/summary.md (tools/gpu_summary.py). --quick runs every step
# small (for lavapipe and CI: a handful of GPU tests, 64² benchmarks, the bunny only).
# Exit status: 0 when every step passed, 1 when one failed or timed out (the others still
# run and the summary says which), 2 for bad arguments. GPU_CHECK_SCALE=K multiplies every
# timeout and the deadline by K (a whole number), for a machine busy with other work.
set -uo pipefail

quick=0
if [ "${1:-}" = "--quick" ]; then
  quick=1
  shift
fi
if [ $# -ne 1 ] || [ "${1:0:1}" = "-" ]; then
  echo "usage: tools/gpu_check.sh [--quick] OUT" >&2
  exit 2
fi
out=$1
mkdir -p "$out" || exit 2
out=$(cd "$out" && pwd)
cd "$(dirname "$0")/.." || exit 2

scale=${GPU_CHECK_SCALE:-1}
case $scale in '' | *[!0-9]* | 0) echo "GPU_CHECK_SCALE must be a whole number >= 1" >&2; exit 2 ;; esac
if [ $quick = 1 ]; then total=120; else total=480; fi
deadline=$(($(date +%s) + total * scale))
: >"$out/steps.tsv"
failed=0

# run_step NAME SECONDS CMD...: runs CMD with its output in OUT/NAME.log, stopped after
# SECONDS or at the overall deadline, whichever comes first.
run_step() {
  local name=$1 limit=$(($2 * scale))
  shift 2
  local left=$((deadline - $(date +%s)))
  if [ "$left" -lt "$limit" ]; then limit=$left; fi
  if [ "$limit" -le 0 ]; then
    printf '%s\tskipped\t0\t0\n' "$name" >>"$out/steps.tsv"
    echo "gpu_check: $name skipped (out of time)" >&2
    failed=1
    return
  fi
  echo "gpu_check: $name (at most ${limit} s)" >&2
  local start status
  start=$(date +%s.%N)
  timeout --kill-after=5 "$limit" "$@" >"$out/$name.log" 2>&1
  status=$?
  local seconds
  seconds=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  local verdict=passed
  if [ $status -eq 124 ] || [ $status -eq 137 ]; then
    verdict=timeout
  elif [ $status -ne 0 ]; then
    verdict=failed
  fi
  [ $verdict = passed ] || failed=1
  printf '%s\t%s\t%s\t%s\n' "$name" "$verdict" "$status" "$seconds" >>"$out/steps.tsv"
  echo "gpu_check: $name $verdict in $seconds s" >&2
}

if [ -n "${PRISM:-}" ]; then
  prism=$PRISM
  printf 'build\tskipped\t0\t0\n' >>"$out/steps.tsv"
else
  run_step build 300 cargo build --release
  prism=target/release/prism
fi
if ! [ -x "$prism" ]; then
  echo "gpu_check: no prism binary at $prism" >&2
  exit 1
fi
git rev-parse HEAD >"$out/commit.txt" 2>/dev/null || echo unknown >"$out/commit.txt"

run_step info 30 "$prism" info

# The GPU tests: all of them, or a few quick ones.
if [ $quick = 1 ]; then
  filters=(dispatch::a_tiny render::lambert_plane layout)
else
  filters=()
fi
if [ -n "${PRISM_GPU_TESTS:-}" ]; then
  run_step gpu_tests 200 env CI=true "$PRISM_GPU_TESTS" "${filters[@]}"
else
  run_step gpu_tests 200 env CI=true cargo test --release --test gpu -- "${filters[@]}"
fi

if [ $quick = 1 ]; then
  run_step trace 30 "$prism" bench trace --mesh bunny=scenes/assets/bunny.obj --size 64 \
    --repeats 1 --workgroups 32,64 --json "$out/trace.json"
  run_step suite 40 "$prism" bench suite scenes/bench/bunny.toml --size 64 --spp 1 \
    --repeats 1 --json "$out/suite.json"
  # The full shader's cold compile on lavapipe (Mesa 25.0.7, 2 cores) is about 11 s for
  # minimal.toml (86 s while the scene's records were storage buffers): every feature's
  # code, and three inlined traversals (the bounce, a light's shadow rays, the path
  # integrator's drawn lights). A GPU compiles it in seconds.
  run_step specialise 60 "$prism" bench specialisation scenes/minimal.toml --size 64 \
    --spp 1 --repeats 1 --json "$out/specialisation.json"
  size="--width 192 --height 108"
  showcase_spp=4
  workgroup_spp=2
  error_target=0.01
  error_size="--width 64 --height 64"
else
  run_step trace 90 "$prism" bench trace --workgroups 32,64,128,256 --json "$out/trace.json"
  run_step suite 90 "$prism" bench suite --size 1024 --json "$out/suite.json"
  run_step specialise 60 "$prism" bench specialisation --size 1024 --json "$out/specialisation.json"
  size="--width 1920 --height 1080"
  showcase_spp=64
  workgroup_spp=16
  error_target=0.002
  error_size=""
fi

run_step showcase 60 "$prism" render scenes/showcase.toml $size --spp $showcase_spp \
  -o "$out/showcase.png" --stats "$out/showcase.json"

workgroups_run() {
  for wg in 8x8 8x4 16x8 16x16; do
    "$prism" render scenes/showcase.toml $size --spp "$workgroup_spp" --workgroup "$wg" \
      -o "$out/workgroup_$wg.exr" --stats "$out/workgroup_$wg.json" || return 1
    rm -f "$out/workgroup_$wg.exr"
  done
}

headline_run() {
  "$prism" render scenes/bench/bunny.toml $size --spp 4 -o "$out/bunny.png" \
    --stats "$out/headline_bunny.json" || return 1
  if [ $quick = 0 ]; then
    "$prism" render scenes/bench/bigmesh.toml $size --spp 4 -o "$out/bigmesh.png" \
      --stats "$out/headline_bigmesh.json" || return 1
  fi
  for scene in soft_shadows_r1 glass_sphere; do
    "$prism" render "scenes/$scene.toml" $error_size --target-error $error_target \
      --spp 4096 -o "$out/$scene.png" --stats "$out/error_$scene.json" || return 1
  done
}
export prism out quick size workgroup_spp error_target error_size
export -f workgroups_run headline_run
run_step workgroups 60 bash -c workgroups_run
run_step headline 90 bash -c headline_run

if command -v python3 >/dev/null; then
  python3 tools/gpu_summary.py "$out" || failed=1
else
  echo "gpu_check: no python3, so no summary; the step logs are in $out" >&2
  cp "$out/steps.tsv" "$out/summary.md"
fi
echo "gpu_check: results in $out (summary.md, summary.json)" >&2
exit $failed
