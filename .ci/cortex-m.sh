#!/usr/bin/env bash
# Cross-build sesync-core for Cortex-M7 (thumbv7em-none-eabihf, 32-bit usize, double-precision FPU)
# with Debian's rustc and -Zbuild-std=core, then run the ci-cortex-m firmware under QEMU (mps2-an500).
# Needs the apt packages in .ci/apt-packages (bash .ci/run installs them).
# Usage: bash .ci/cortex-m.sh   (from anywhere)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CRATE="$ROOT/ci-cortex-m"
TARGET=thumbv7em-none-eabihf
ELF="$CRATE/target/$TARGET/release/ci-cortex-m"

# Debian's toolchain, whatever rustup would pick (ci-cortex-m/rust-toolchain.toml says the same).
export RUSTC=/usr/bin/rustc
CARGO=/usr/bin/cargo
# build-std is unstable; this must be a real environment variable (cargo's [env] does not reach cargo).
export RUSTC_BOOTSTRAP=1

for f in "$RUSTC" "$CARGO" /usr/bin/cargo-clippy /usr/bin/rust-lld /usr/lib/rustlib/src/rust/library/core/Cargo.toml \
    "$(command -v qemu-system-arm || echo qemu-system-arm)" \
    "$(command -v arm-none-eabi-nm || echo arm-none-eabi-nm)"; do
    if [[ ! -e "$f" ]]; then
        echo "cortex-m: $f is missing; install: apt-get install $(grep -v '^#' "$ROOT/.ci/apt-packages" | xargs)" >&2
        exit 1
    fi
done
# rust-lld is a symlink into lld-22: check that it resolves.
/usr/bin/rust-lld -flavor gnu --version >/dev/null

cd "$CRATE"
# Formatting with rustup's rustfmt (Debian's Rust has none); src/main.rs and the shared exercise.
if command -v rustup >/dev/null; then
    cargo +stable fmt -- --check
fi

# Lint the firmware with Debian's clippy (rust-web-clippy); with the core's optional defmt support on,
# which so is checked to compile for the target too.
"$CARGO" clippy --release --features defmt -- -D warnings
"$CARGO" build --release

# With -C target-cpu=cortex-m7, f64 arithmetic must use the FPU: no soft-float double routines.
soft=$(arm-none-eabi-nm "$ELF" | awk '{ print $NF }' \
    | grep -E '^(__aeabi_(dadd|dsub|drsub|dmul|ddiv|dcmp[a-z]*)|__(add|sub|mul|div)df3)$' || true)
if [[ -n "$soft" ]]; then
    echo "cortex-m: soft-float f64 routines linked (is -C target-cpu=cortex-m7 in effect?):" $soft >&2
    exit 1
fi
echo "cortex-m: $(arm-none-eabi-objdump -d "$ELF" | grep -c '\.f64') f64 FPU instructions, no soft-float f64 arithmetic"
arm-none-eabi-size "$ELF"

status=0
timeout 60 qemu-system-arm -cpu cortex-m7 -machine mps2-an500 -nographic \
    -semihosting-config enable=on,target=native -kernel "$ELF" </dev/null || status=$?
if ((status != 0)); then
    echo "cortex-m: firmware exited with status $status (1 = failed step or panic, 124 = timeout: hang or HardFault)" >&2
    exit 1
fi
