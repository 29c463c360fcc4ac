#!/usr/bin/env bash
# Firmware cost figures (a bench producer for tools/bench.py):
#   firmware.tick_instructions           callgrind, one 5-motor mc_core_tick (x86-64, gcc -O2)
#   firmware.batch_publish_instructions  callgrind, one 100-point mc_core_submit_batch
#   firmware.text_bytes_cortex_m4        arm-none-eabi-size text of all of lib/ (portability gate build)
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
publish=$(measure publish)
echo "firmware.tick_instructions $tick instructions"
echo "firmware.batch_publish_instructions $publish instructions"

bash "$top/tools/portability_gate.sh" >"$out/portability_gate.log" 2>&1 \
    || { cat "$out/portability_gate.log" >&2; exit 1; }
text=$(arm-none-eabi-size -t "$top/build/arm/libcore.a" | awk '/\(TOTALS\)/ { print $1 }')
echo "firmware.text_bytes_cortex_m4 $text bytes"
