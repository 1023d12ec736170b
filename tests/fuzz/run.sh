#!/usr/bin/env bash
# Run each fuzz target for a bounded time: tests/fuzz/run.sh SECONDS [TARGET ...]
# (default targets: g2o_reader pipeline). Installs cargo-fuzz if missing; needs the nightly
# toolchain. Starts from the committed corpus (corpus/TARGET), copied to a scratch directory so the
# checkout stays clean; a crash leaves its input in tests/fuzz/artifacts/TARGET/ and fails the run.
# Prints the executions of each target. Environment:
# FUZZ_KEEP_CORPUS=DIR (keep the grown corpus there), CARGO_TARGET_DIR (honoured).
set -euo pipefail

secs="${1:?usage: run.sh SECONDS [TARGET ...]}"
shift
targets=("$@")
if ((${#targets[@]} == 0)); then
    targets=(g2o_reader pipeline)
fi
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
if [[ -d "$HOME/.cargo/bin" ]]; then
    export PATH="$HOME/.cargo/bin:$PATH"
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    echo "run.sh: the nightly toolchain is needed (rustup toolchain install nightly)" >&2
    exit 1
fi

for t in "${targets[@]}"; do cargo +nightly fuzz build --fuzz-dir . -O "$t"; done
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
status=0
for t in "${targets[@]}"; do
    work="${FUZZ_KEEP_CORPUS:-$scratch}/$t"
    mkdir -p "$work" "artifacts/$t"
    if [[ -d "corpus/$t" ]]; then
        cp -n corpus/"$t"/* "$work"/ 2>/dev/null || true
    fi
    log="$scratch/$t.log"
    echo "== fuzz $t for ${secs}s"
    if cargo +nightly fuzz run --fuzz-dir . -O "$t" "$work" -- \
        -max_total_time="$secs" -max_len=4096 \
        -print_final_stats=1 -artifact_prefix="artifacts/$t/" >"$log" 2>&1; then
        result=ok
    else
        result=FAILED
        status=1
    fi
    execs="$(grep -h 'stat::number_of_executed_units' "$log" 2>/dev/null |
        awk '{ s += $2 } END { print s + 0 }')"
    echo "   $t: $result, $execs executions, corpus $(ls "$work" | wc -l) inputs"
    if [[ $result != ok ]]; then
        grep -E 'panicked|ERROR|SUMMARY|artifact' "$log" | head -n 20 || true
        tail -n 30 "$log"
    fi
done
exit "$status"
