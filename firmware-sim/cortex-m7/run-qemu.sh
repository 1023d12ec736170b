#!/usr/bin/env bash
# Build the Cortex-M7 image (thumbv7em-none-eabihf, 32-bit usize, double-precision FPU) with Debian's
# rustc and -Zbuild-std=core, and run it under QEMU (mps2-an500, 512 KiB of RAM in memory.x).
# Installs the Debian packages it needs (skipping those already there), exits with the image's status.
# Usage: bash firmware-sim/cortex-m7/run-qemu.sh   (from anywhere; as root, or with sudo available)
set -euo pipefail
CRATE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
TARGET=thumbv7em-none-eabihf
ELF="$CRATE/target/$TARGET/release/sesync-cortex-m7"

# Debian's Rust 1.96 with library sources (rustup's toolchains here are x86_64 only), its clippy,
# rust-lld (a symlink into lld-22), QEMU, and binutils to check the FPU use.
PACKAGES=(rustc-web cargo-web rust-web-src rust-web-clippy rust-web-llvm lld-22 qemu-system-arm binutils-arm-none-eabi)
missing=()
for pkg in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}\n' "$pkg" 2>/dev/null | grep -q '^install ok installed$' || missing+=("$pkg")
done
if ((${#missing[@]})); then
    SUDO=""
    if (($(id -u) != 0)); then SUDO="sudo"; fi
    echo "cortex-m7: installing ${missing[*]}"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Debian's toolchain, whatever rustup would pick (rust-toolchain.toml says the same).
export RUSTC=/usr/bin/rustc
CARGO=/usr/bin/cargo
# build-std is unstable; this must be a real environment variable (cargo's [env] does not reach cargo).
export RUSTC_BOOTSTRAP=1
# rust-lld is a symlink into lld-22: check that it resolves.
/usr/bin/rust-lld -flavor gnu --version >/dev/null

cd "$CRATE"
# Formatting with rustup's rustfmt (Debian's Rust has none).
if command -v rustup >/dev/null; then
    cargo +stable fmt -- --check
fi

# Lint with Debian's clippy; with the core's optional defmt support on, so that it is checked to
# compile for the target too.
"$CARGO" clippy --release --features defmt -- -D warnings
"$CARGO" build --release

# With -C target-cpu=cortex-m7, f64 arithmetic must use the FPU: no soft-float double routines.
# (nm runs on its own so that a failing nm fails the script instead of passing as "none found".)
symbols=$(arm-none-eabi-nm "$ELF")
soft=$(awk '{ print $NF }' <<<"$symbols" \
    | grep -E '^(__aeabi_(dadd|dsub|drsub|dmul|ddiv|dcmp[a-z]*)|__(add|sub|mul|div)df3)$' || true)
if [[ -n "$soft" ]]; then
    echo "cortex-m7: soft-float f64 routines linked (is -C target-cpu=cortex-m7 in effect?):" $soft >&2
    exit 1
fi
echo "cortex-m7: $(arm-none-eabi-objdump -d "$ELF" | grep -c '\.f64') f64 FPU instructions, no soft-float f64 arithmetic"
arm-none-eabi-size "$ELF"

LOG="$CRATE/target/qemu.log"
status=0
timeout 300 qemu-system-arm -cpu cortex-m7 -machine mps2-an500 -nographic \
    -semihosting-config enable=on,target=native -kernel "$ELF" </dev/null | tee "$LOG" || status=$?
if ((status != 0)); then
    echo "cortex-m7: image exited with status $status (1 = failed step, panic or HardFault; 124 = timeout)" >&2
    exit "$status"
fi

# Host == target: the same graphs solved on the host print the same lines (status, cost to the
# last bit, RAM). Built with rustup's toolchain, not Debian's.
if command -v rustup >/dev/null; then
    host=$(cd "$CRATE/../.." && env -u RUSTC -u RUSTC_BOOTSTRAP cargo +stable run -q --release -p firmware-sim -- image)
    if ! diff <(grep '^graph ' "$LOG") <(grep '^graph ' <<<"$host"); then
        echo "cortex-m7: the image's results differ from the host's (above)" >&2
        exit 1
    fi
    echo "cortex-m7: host == target for $(grep -c '^graph ' "$LOG") graphs (status, cost bit for bit, RAM)"
    # The image's arena and buffers are the plan's, exactly.
    need=$(grep '^# arena_words=' <<<"$host")
    have="# arena_words=$(sed -n 's/^pub const ARENA_WORDS: usize = \([0-9_]*\);/\1/p' "$CRATE/src/main.rs" | tr -d _)"
    have+=" max_n=$(sed -n 's/^const MAX_N: usize = \([0-9_]*\);/\1/p' "$CRATE/src/main.rs" | tr -d _)"
    have+=" max_m=$(sed -n 's/^const MAX_M: usize = \([0-9_]*\);/\1/p' "$CRATE/src/main.rs" | tr -d _)"
    if [[ "$need" != "$have" ]]; then
        echo "cortex-m7: src/main.rs reserves '$have' but the plan needs '$need'" >&2
        exit 1
    fi
    echo "cortex-m7: arena and graph buffers = the plan ($need)"
fi
# The defmt build: the same run logged as defmt frames over semihosting, decoded on the host by
# defmt-print, as a firmware developer would see it from a probe.
if ! command -v defmt-print >/dev/null; then
    env -u RUSTC -u RUSTC_BOOTSTRAP cargo +stable install defmt-print --locked
fi
DEFMT_TARGET="$CRATE/target/defmt"
RUSTFLAGS="-C link-arg=-Tlink.x -C link-arg=-Tdefmt.x -C target-cpu=cortex-m7" \
    "$CARGO" build --release --features defmt --target-dir "$DEFMT_TARGET"
DEFMT_ELF="$DEFMT_TARGET/$TARGET/release/sesync-cortex-m7"
DEFMT_LOG="$CRATE/target/qemu-defmt.log"
dstatus=0
timeout 300 qemu-system-arm -cpu cortex-m7 -machine mps2-an500 -nographic \
    -semihosting-config enable=on,target=native -kernel "$DEFMT_ELF" </dev/null \
    | defmt-print -e "$DEFMT_ELF" | tee "$DEFMT_LOG" || dstatus=$?
if ((dstatus != 0)); then
    echo "cortex-m7: the defmt image failed (status $dstatus)" >&2
    exit 1
fi
if ! diff <(grep -o 'graph .*' "$LOG") <(grep -o 'graph .*' "$DEFMT_LOG"); then
    echo "cortex-m7: the decoded defmt log differs from the text log (above)" >&2
    exit 1
fi
echo "cortex-m7: defmt log decoded by defmt-print, same lines as the text log"

ram=$(sed -n 's/^ram total=\([0-9]*\) .*/\1/p' "$LOG")
if [[ -z "$ram" ]] || ((ram > 524288)); then
    echo "cortex-m7: total RAM ${ram:-?} bytes is over 512 KiB" >&2
    exit 1
fi
