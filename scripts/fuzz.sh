#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 600) each, one after the other, with the seed
# corpora in fuzz/corpus/. Needs a nightly toolchain (fuzzing only; never the build or tests)
# and cargo-fuzz:  rustup toolchain install nightly && cargo install cargo-fuzz
# Prints, per target, the executions and any crash; crashes are left in fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
secs="${1:-600}"
targets=(scene_toml scene_json obj image)
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  log="$(mktemp)"
  echo "== $t: ${secs}s"
  if cargo +nightly fuzz run "$t" "corpus/$t" -- -max_total_time="$secs" -rss_limit_mb=4096 -timeout=10 >"$log" 2>&1; then
    status="no crash"
  else
    status="CRASH (see fuzz/artifacts/$t)"
  fi
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' | tail -1 || true)
  [ -n "$execs" ] || execs=$(grep -Eo '^#[0-9]+' "$log" | tail -1 | tr -d '#' || true)
  echo "$t: ${secs}s, ${execs:-?} executions, $status"
  tail -n 3 "$log"
  rm -f "$log"
done
