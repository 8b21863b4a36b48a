#!/usr/bin/env bash
# The one prepared check for a machine with a real GPU (an NVIDIA H100 or H200 lent for a few
# minutes): the whole test suite with the GPU tests required on that GPU's Vulkan adapter, then
# the full benchmark, its table written to a file to bring back.
#
#   scripts/gpu-check.sh [OUT_DIR]     (default: $OUT if set, else ./gpu-check-out)
#
# Environment: GPU_CHECK_ADAPTERS (default `vulkan:nvidia`): the adapters the GPU tests must
# run on, as --adapter filters, comma-separated (e.g. `vulkan:nvidia,gl:nvidia` to require the
# GL one too). Software adapters present beside the GPU are not required there.
# Writes OUT_DIR/adapters.txt, OUT_DIR/tests.log, OUT_DIR/bench.txt and OUT_DIR/times.txt (each
# step's seconds). Meant to end within 8 minutes on 16 cores with a warm cargo cache, 12 cold:
# not yet measured on such a machine (none was lent when it was written).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-${OUT:-gpu-check-out}}"
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
export GRIDMAP_REQUIRE_GPU=1
export GRIDMAP_GPU_ADAPTERS="${GPU_CHECK_ADAPTERS:-vulkan:nvidia}"
# The peer tests need python3 with numpy and scipy, which such a machine may lack: a skip there.
unset GRIDMAP_REQUIRE_PEER
step() {
  local name=$1
  shift
  local t0=$SECONDS
  local rc=0
  "$@" || rc=$?
  echo "$name: $((SECONDS - t0)) s, exit $rc" | tee -a "$out/times.txt"
  return $rc
}
: >"$out/times.txt"
# wgpu loads the Vulkan loader (and libEGL for GL) at run time; without it no adapter opens.
if ! ldconfig -p | grep -q 'libvulkan\.so'; then
  echo "gpu-check: no libvulkan.so.1 here: install libvulkan1 (or unpack it) first" | tee -a "$out/times.txt"
fi
step build cargo build --release --bin gridmap
./target/release/gridmap adapters >"$out/adapters.txt" 2>&1 || true
cat "$out/adapters.txt"
tests_rc=0
step tests bash -c "cargo test 2>&1 | tee '$out/tests.log'; exit \${PIPESTATUS[0]}" || tests_rc=$?
step bench bash -c "./target/release/gridmap bench --suite all 2>&1 | tee '$out/bench.txt'; exit \${PIPESTATUS[0]}"
exit "$tests_rc"
