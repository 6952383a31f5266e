#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 600), all targets at once, with the seed corpora
# in fuzz/corpus/. Needs a nightly toolchain (fuzzing only; never the build or the tests) and
# cargo-fuzz:  rustup toolchain install nightly && cargo install cargo-fuzz
# Prints, per target, the seconds, executions and whether it crashed; crash inputs are left in
# fuzz/artifacts/<target>/ and logs in fuzz/logs/.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
secs="${1:-600}"
targets=(scene_toml scene_json obj image gltf)
cargo +nightly fuzz build >/dev/null
mkdir -p logs
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  ( cargo +nightly fuzz run "$t" "corpus/$t" -- -max_total_time="$secs" -rss_limit_mb=4096 -timeout=10 \
      >"logs/$t.log" 2>&1; echo $? >"logs/$t.rc" ) &
done
wait
for t in "${targets[@]}"; do
  rc=$(cat "logs/$t.rc")
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "logs/$t.log" | grep -Eo '[0-9]+$' | tail -1 || true)
  [ -n "$execs" ] || execs=$(grep -Eo '^#[0-9]+' "logs/$t.log" | tail -1 | tr -d '#' || true)
  if [ "$rc" = 0 ]; then status="no crash"; else status="CRASH (rc $rc, see fuzz/artifacts/$t)"; fi
  echo "$t: ${secs}s, ${execs:-?} executions, corpus $(ls "corpus/$t" | wc -l) files, $status"
done
