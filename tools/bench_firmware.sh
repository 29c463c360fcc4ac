#!/usr/bin/env bash
# Firmware cost figures (a bench producer for tools/bench.py):
#   firmware.tick_instructions           callgrind, one 5-motor mc_core_tick (x86-64, gcc -O2), tension
#   firmware.tick_payout_instructions    the same with all five paying out (the speed loop)
#   firmware.batch_publish_instructions  callgrind, one 100-point mc_core_submit_batch
#   firmware.text_bytes_cortex_m4        text of all of lib/ for the Cortex-M4F  } portability gate
#   firmware.text_bytes_rv32             text of all of lib/ for RV32IMC         } builds (-Os),
#   firmware.text_bytes_xtensa           text of all of lib/ for the ESP32       } where built
# Only `name value unit` lines go to stdout.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
out="$top/build/bench_firmware"
mkdir -p "$out"
incs=()
for d in "$top"/lib/*/src; do incs+=(-I "$d"); done
srcs=()
for lib in mc_core pi_ctrl moving_avg adc_lut crc32 current_sensor motor_model force_buffer; do
    srcs+=("$top"/lib/$lib/src/*.c)
done
gcc -std=c99 -O2 -g -Wall -Wextra -Werror -Wdouble-promotion "${incs[@]}" \
    "$top/tools/bench_firmware/bench_core.c" "${srcs[@]}" -o "$out/bench_core" -lm

count=2000
measure() { # mode -> instructions per call
    local mode=$1 file="$out/callgrind.$1.out"
    valgrind --tool=callgrind --collect-atstart=no --callgrind-out-file="$file" \
        "$out/bench_core" "$mode" "$count" 2>"$out/valgrind.$mode.log" \
        || { cat "$out/valgrind.$mode.log" >&2; exit 1; }
    awk -v n="$count" '/^(summary|totals):/ { s = $2 } END { if (s == "") exit 1; printf "%.0f\n", s / n }' "$file"
}
tick=$(measure tick)
payout=$(measure payout)
publish=$(measure publish)
echo "firmware.tick_instructions $tick instructions"
echo "firmware.tick_payout_instructions $payout instructions"
echo "firmware.batch_publish_instructions $publish instructions"

bash "$top/tools/portability_gate.sh" >"$out/portability_gate.log" 2>&1 \
    || { cat "$out/portability_gate.log" >&2; exit 1; }
total_text() { "$1" -t "$2" | awk '/\(TOTALS\)/ { print $1 }'; }
echo "firmware.text_bytes_cortex_m4 $(total_text arm-none-eabi-size "$top/build/arm/libcore.a") bytes"
echo "firmware.text_bytes_rv32 $(total_text riscv64-unknown-elf-size "$top/build/rv32/libcore.a") bytes"
# The Xtensa build is skipped (with its reason in the log) where clang-22 is missing.
if [ -f "$top/build/xtensa/libcore.a" ]; then
    echo "firmware.text_bytes_xtensa $(total_text llvm-size-22 "$top/build/xtensa/libcore.a") bytes"
else
    grep -m1 SKIPPED "$out/portability_gate.log" >&2 || true
fi
