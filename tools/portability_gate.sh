#!/usr/bin/env bash
# Portability gate: every lib/ source must compile with no warnings (double
# promotion included) for each MCU we ship or emulate, and we print each
# object's size and the whole core's:
#   arm     Cortex-M4F, hard float (single-precision FPU, like the ESP32's)
#   rv32    RV32IMC, soft float (the ESP32-C3's ISA)
#   xtensa  the ESP32's Xtensa LX6 (windowed ABI, FPU), with Debian's clang-22;
#           skipped, with the reason printed, where clang-22 is not installed
# Usage: portability_gate.sh [arm|rv32|xtensa ...]   (default: all three)
# Objects and build/<target>/libcore.a land in build/<target>/.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
WARN=(-std=c99 -ffunction-sections -fdata-sections
      -Wall -Wextra -Werror -Wdouble-promotion -Wshadow -Wstrict-prototypes)
mapfile -t srcs < <(find "$top/lib" -name '*.c' | sort)
if [ ${#srcs[@]} -eq 0 ]; then
    echo "portability gate: no sources under lib/" >&2
    exit 1
fi

# Include path for build dir $1: lib/ headers and, from the host, only the
# folder of the third-party headers lib/ may use (mbedTLS is pure C and
# portable), never the host's libc headers.
include_flags() {
    local out=$1 d
    incs=()
    for d in "$top"/lib/*/src "$top"/lib/*/include; do [ -d "$d" ] && incs+=(-I "$d"); done
    if [ -d /usr/include/mbedtls ]; then
        mkdir -p "$out/sysinc" && ln -sfn /usr/include/mbedtls "$out/sysinc/mbedtls"
        incs+=(-isystem "$out/sysinc")
    fi
}

object_of() { # source, build dir -> object path
    local rel=${1#"$top/"}
    echo "$2/$(echo "$rel" | tr '/' '_').o"
}

# gcc targets: name, description, binutils prefix, compiler flags.
gate_gcc() {
    local name=$1 what=$2 prefix=$3; shift 3
    local out="$top/build/$name" objs=() s o
    rm -rf "$out" && mkdir -p "$out"
    include_flags "$out"
    for s in "${srcs[@]}"; do
        o=$(object_of "$s" "$out")
        "${prefix}gcc" "$@" -Os "${WARN[@]}" "${incs[@]}" -c "$s" -o "$o"
        objs+=("$o")
    done
    "${prefix}ar" rcs "$out/libcore.a" "${objs[@]}"
    echo "portability gate: ${#srcs[@]} lib/ sources built for $what with -Wdouble-promotion -Werror"
    "${prefix}size" -t "${objs[@]}" | sed "s#$out/##"
}

# The ESP32's features, as LLVM's Xtensa backend names them: the driver rejects
# -mcpu=esp32, so they go to the front end one by one.
XTENSA_FEATURES=(density fp windowed loop mac16 bool sext nsa mul16 mul32 mul32high div32
                 minmax clamps s32c1i threadptr dfpaccel)
# Optimisation levels tried in turn: the first is the ESP32 toolchains' default;
# the others only when the backend crashes (it does on some float code with
# +fp), and every such file is listed.
XTENSA_LEVELS=(-Os -O2 -O1 -O0)

gate_xtensa() {
    local tool
    for tool in clang-22 llvm-mc-22 llvm-ar-22 llvm-size-22; do
        if ! command -v "$tool" >/dev/null; then
            echo "portability gate: xtensa SKIPPED: $tool not installed (Debian's clang-22/llvm-22 carry the Xtensa backend)"
            return 0
        fi
    done
    local out="$top/build/xtensa" objs=() fallbacks=() s o lvl log built crash
    rm -rf "$out" && mkdir -p "$out"
    include_flags "$out"
    local cc=(clang-22 --target=xtensa -nostdlibinc -isystem /usr/lib/arm-none-eabi/include)
    for f in "${XTENSA_FEATURES[@]}"; do cc+=(-Xclang -target-feature -Xclang "+$f"); done
    for s in "${srcs[@]}"; do
        o=$(object_of "$s" "$out")
        log="${o%.o}.log"
        built=""
        crash=""
        for lvl in "${XTENSA_LEVELS[@]}"; do
            # Straight to an object the integrated assembler misplaces literal
            # pools: go through assembly and llvm-mc for the esp32.
            if "${cc[@]}" "$lvl" "${WARN[@]}" "${incs[@]}" -S "$s" -o "${o%.o}.s" 2>"$log"; then
                built=$lvl
                break
            fi
            # Only a backend crash may fall back; any other error fails the gate.
            if ! grep -qE "error in backend|PLEASE submit a bug report" "$log"; then
                cat "$log" >&2
                echo "portability gate: xtensa: ${s#"$top/"} does not compile" >&2
                return 1
            fi
            [ -n "$crash" ] || crash="$lvl: $(grep -m1 -E 'error in backend|LLVM ERROR|PLEASE submit' "$log" | cut -c1-110)"
        done
        if [ -z "$built" ]; then
            cat "$log" >&2
            echo "portability gate: xtensa: backend crashes on ${s#"$top/"} at every level (${XTENSA_LEVELS[*]})" >&2
            return 1
        fi
        [ -z "$crash" ] || fallbacks+=("${s#"$top/"} at $built (backend crash at $crash)")
        llvm-mc-22 -triple=xtensa -mcpu=esp32 -filetype=obj "${o%.o}.s" -o "$o"
        objs+=("$o")
    done
    llvm-ar-22 rcs "$out/libcore.a" "${objs[@]}"
    echo "portability gate: ${#srcs[@]} lib/ sources built for xtensa-esp32 (clang-22, ${XTENSA_LEVELS[0]}) with -Wdouble-promotion -Werror"
    local f
    for f in "${fallbacks[@]}"; do echo "portability gate: xtensa: built $f"; done
    llvm-size-22 -t "${objs[@]}" | sed "s#$out/##"
}

targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(arm rv32 xtensa)
for t in "${targets[@]}"; do
    case "$t" in
        arm)    gate_gcc arm cortex-m4f arm-none-eabi- -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard ;;
        rv32)   gate_gcc rv32 rv32imc riscv64-unknown-elf- -march=rv32imc -mabi=ilp32 --specs=picolibc.specs ;;
        xtensa) gate_xtensa ;;
        *)      echo "portability gate: unknown target '$t' (arm, rv32 or xtensa)" >&2; exit 2 ;;
    esac
done
