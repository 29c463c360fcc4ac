#!/usr/bin/env bash
# Portability gate: every lib/ source must compile for a Cortex-M4F (single-
# precision FPU, like the ESP32's) with no warnings, double promotion included.
# Prints the size of each object and of the whole core.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
out="$top/build/arm"
rm -rf "$out" && mkdir -p "$out"
CC=arm-none-eabi-gcc
CFLAGS=(-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
        -std=c99 -Os -ffunction-sections -fdata-sections
        -Wall -Wextra -Werror -Wdouble-promotion -Wshadow -Wstrict-prototypes)
incs=()
for d in "$top"/lib/*/src "$top"/lib/*/include; do [ -d "$d" ] && incs+=(-I "$d"); done
# Third-party headers that lib/ may use (mbedTLS is pure C and portable);
# only their own folder goes on the path, never the host's libc headers.
if [ -d /usr/include/mbedtls ]; then
    mkdir -p "$out/sysinc" && ln -sfn /usr/include/mbedtls "$out/sysinc/mbedtls"
    incs+=(-isystem "$out/sysinc")
fi
mapfile -t srcs < <(find "$top/lib" -name '*.c' | sort)
if [ ${#srcs[@]} -eq 0 ]; then
    echo "portability gate: no sources under lib/" >&2
    exit 1
fi
objs=()
for s in "${srcs[@]}"; do
    rel=${s#"$top/"}
    o="$out/$(echo "$rel" | tr '/' '_').o"
    "$CC" "${CFLAGS[@]}" "${incs[@]}" -c "$s" -o "$o"
    objs+=("$o")
done
arm-none-eabi-ar rcs "$out/libcore.a" "${objs[@]}"
echo "portability gate: ${#srcs[@]} lib/ sources built for cortex-m4f with -Wdouble-promotion -Werror"
arm-none-eabi-size -t "${objs[@]}" | sed "s#$out/##"
