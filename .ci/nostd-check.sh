#!/usr/bin/env bash
# The no_std link check (firmware-sim/nostd-check/README.md): build a #![no_std] host binary that links
# sesync-core with only `core`, and run it. Fails if anything in the core's tree needs std or alloc.
# Usage: bash .ci/nostd-check.sh   (from anywhere; uses the default rustup toolchain)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CRATE="$ROOT/firmware-sim/nostd-check"

# rustc loads only the dependencies that code names, so the check crate names each of the core's
# direct dependencies itself; make sure none is missing from its Cargo.toml.
deps=$(cd "$ROOT" && cargo tree -p sesync-core -e normal --depth 1 --prefix none \
    | awk 'NR > 1 { print $1 }' | sort -u)
missing=()
for dep in $deps; do
    grep -qE "^${dep}[[:space:]]*=" "$CRATE/Cargo.toml" || missing+=("$dep")
done
if ((${#missing[@]})); then
    echo "nostd-check: sesync-core depends on ${missing[*]}, not named in firmware-sim/nostd-check/Cargo.toml" >&2
    echo "nostd-check: add each there (default-features = false) and as 'extern crate NAME as _;' in src/main.rs" >&2
    exit 1
fi

cd "$CRATE"
cargo fmt -- --check
cargo clippy --release -- -D warnings
cargo build --release
status=0
./target/release/sesync-nostd-check || status=$?
if ((status != 0)); then
    echo "nostd-check: sesync-nostd-check exited with status $status (10.. = failed step, 101 = panic)" >&2
    exit 1
fi
