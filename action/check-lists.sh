#!/usr/bin/env bash
# The steps of the composite action in action.yml, also run by tests/cli.rs: build neighbench
# from the action's own checkout (the Rust toolchain of the runner; nothing else is needed,
# since `check --lists` runs no GPU finder), then judge the lists. Inputs come as environment
# variables: NEIGHBENCH_POINTS, NEIGHBENCH_LISTS, NEIGHBENCH_RADIUS, NEIGHBENCH_PRECISION
# (f32 or f64, default f64), NEIGHBENCH_REPORT (default neighbench-check.json) and
# NEIGHBENCH_ACTION_PATH (the checkout; default: the folder above this script).
# NEIGHBENCH_BIN names a neighbench already built, which skips the build (the tests use it:
# `cargo test` builds the binary with the dev-dependencies' features, and a second build here
# would relink it under the running tests). The exit code is check's: 0 identical or
# boundary, 1 different, 2 bad input.
set -euo pipefail
: "${NEIGHBENCH_POINTS:?the action needs points}"
: "${NEIGHBENCH_LISTS:?the action needs lists}"
: "${NEIGHBENCH_RADIUS:?the action needs a radius}"
root="${NEIGHBENCH_ACTION_PATH:-$(cd "$(dirname "$0")/.." && pwd)}"
report="${NEIGHBENCH_REPORT:-neighbench-check.json}"
bin="${NEIGHBENCH_BIN:-}"
if [ -z "$bin" ]; then
  cargo build --release --locked --quiet --manifest-path "$root/Cargo.toml" \
    --target-dir "$root/target" --bin neighbench
  bin="$root/target/release/neighbench"
fi
if [ -n "${GITHUB_OUTPUT:-}" ]; then
  echo "report=$report" >>"$GITHUB_OUTPUT"
fi
exec "$bin" check \
  --points "$NEIGHBENCH_POINTS" \
  --radius "$NEIGHBENCH_RADIUS" \
  --lists "$NEIGHBENCH_LISTS" \
  --precision "${NEIGHBENCH_PRECISION:-f64}" \
  --report "$report"
