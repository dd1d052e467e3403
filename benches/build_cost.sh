#!/usr/bin/env bash
# What the shipped models add to a clean release build.
#
# Builds `-p furuta-core` and `-p furuta-models` in fresh target directories (so nothing is
# cached) and prints the wall time of each, their difference, and cargo's own per-crate times
# (`--timings`) for the crates of the workspace. A third build sets the build-script/proc-macro
# profile to opt-level 3 (`CARGO_PROFILE_RELEASE_BUILD_OVERRIDE_OPT_LEVEL=3`): the macro then
# expands faster but takes longer to compile.
#
# Usage: benches/build_cost.sh            (from anywhere; needs python3 for the timing tables)
#
#        benches/build_cost.sh chain s1|s2 N...
#
# The second form measures a chain as a new user meets it: a downstream binary crate that
# depends on furuta-core (by path) and declares the chain of `chain_cost source` (N links on
# S¹ or S²); for each N, the wall time and peak memory (of the largest process) of
# `cargo build --release` of that crate alone (its dependencies built once beforehand, in
# `target/chain-build/`; wall time and the CPU time of the build's processes), the mean time of one `forward_dynamics` call (2·10⁵ calls at one
# tangent state) and of one `forward_dynamics_jacobians` call (10⁴ calls). `FURUTA_CORE=<dir>`
# compiles against another checkout's furuta-core (e.g. an older commit, for a comparison).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "${1:-}" = chain ]; then
    shift
    kind=$1
    shift
    per=2
    [ "$kind" = s2 ] && per=3
    root=$(pwd)
    crate="$root/target/chain-build/crate"
    mkdir -p "$crate/src"
    printf '[package]\nname = "chain-user"\nversion = "0.1.0"\nedition = "2021"\n\n[dependencies]\nfuruta-core = { path = "%s" }\n\n[workspace]\n' \
        "${FURUTA_CORE:-$root/furuta-core}" >"$crate/Cargo.toml"
    cp Cargo.lock "$crate/Cargo.lock"
    export CARGO_TARGET_DIR="$root/target/chain-build/target"
    echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
    cargo build --release -q -p furuta-codegen --example chain_cost
    cost="$CARGO_TARGET_DIR/release/examples/chain_cost"
    for n in "$@"; do
        nq=$((per * n))
        {
            "$cost" source "$kind" "$n" | sed "s/pub model Chain[A-Za-z0-9]*/pub model ChainModel/"
            sed -e "s/@NQ@/$nq/g" -e "s/@PER@/$per/g" -e "s/@N@/$n/g" benches/chain_user.rs.in
        } >"$crate/src/main.rs"
        # The dependencies once, untimed (a no-op after the first chain).
        (cd "$crate" && cargo build --release -q -p furuta-core)
        touch "$crate/src/main.rs"
        t0=$(date +%s.%N)
        (cd "$crate" && /usr/bin/time -f "%M %U %S" -o "$crate/rss" cargo build --release -q)
        t1=$(date +%s.%N)
        secs=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
        read -r kb user sys <"$crate/rss"
        rss=$(python3 -c "print(f'{$kb / 1024:.0f} MB, CPU {$user + $sys:.1f} s')")
        # The program is kept (target/chain-build/bin/<tag>-<kind>-<n>, tag from CHAIN_TAG) so
        # that programs of two builds can be timed in turn afterwards.
        mkdir -p "$root/target/chain-build/bin"
        bin="$root/target/chain-build/bin/${CHAIN_TAG:-run}-$kind-$n"
        cp "$CARGO_TARGET_DIR/release/chain-user" "$bin"
        run=$("$bin")
        echo "$kind n=$n: build $secs s, peak RSS $rss, load $(cut -d' ' -f1 /proc/loadavg); $run"
    done
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

units() {
    # Per-crate durations from cargo's timing report.
    python3 - "$1" <<'EOF'
import json, re, sys
html = open(sys.argv[1]).read()
m = re.search(r"const UNIT_DATA = (\[.*?\]);", html, re.S)
if not m:
    print("   (no unit data in the timing report)")
    sys.exit(0)
for u in json.loads(m.group(1)):
    if u["name"].startswith("furuta") or u["name"] == "nalgebra":
        print(f"   {u['name']:<16} {u['duration']:7.2f} s")
EOF
}

build() {
    local name=$1
    shift
    local dir="$tmp/$name"
    local t0 t1
    t0=$(date +%s.%N)
    env "$@" cargo build --release --timings -j "$(nproc)" \
        --target-dir "$dir" -p "${PKG}" >"$tmp/$name.log" 2>&1
    t1=$(date +%s.%N)
    local secs
    secs=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
    echo "$name: $secs s (cargo build --release -p ${PKG}, fresh target dir)"
    units "$dir/cargo-timings/cargo-timing.html"
    eval "T_$name=$secs"
}

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), load $(cut -d' ' -f1-3 /proc/loadavg)"
PKG=furuta-core build core
PKG=furuta-models build models
PKG=furuta-models build models_opt3 CARGO_PROFILE_RELEASE_BUILD_OVERRIDE_OPT_LEVEL=3
python3 -c "print(f'models add: {$T_models - $T_core:.1f} s of wall time to a clean release build of furuta-core')"
