#!/usr/bin/env bash
# Glue compile check: every .cpp of the ESP32 images (src/motor_controller,
# src/force_receiver, src/imu_node, src/common) must compile, with the strict
# warnings as errors, against the declaration-only Arduino-ESP32 / ESP-IDF /
# FreeRTOS headers of tools/esp32_decls, once for each core major version the
# glue supports (2.x: C++11 as its builds use, 3.x: C++2b). Syntax and types
# only: nothing is linked. The real core stays the authority (docs/bench.md).
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
CXX=${CXX:-g++}
FLAGS=(-fsyntax-only -Wall -Wextra -Werror -Wdouble-promotion -Wshadow -Wformat=2)
incs=(-I "$top/tools/esp32_decls")
for d in "$top"/lib/*/src; do incs+=(-I "$d"); done
dirs=()
for d in motor_controller force_receiver imu_node common; do
    [ -d "$top/src/$d" ] || { echo "glue check: missing folder src/$d" >&2; exit 1; }
    dirs+=("$top/src/$d")
done
mapfile -t srcs < <(find "${dirs[@]}" -name '*.cpp' | sort)
[ ${#srcs[@]} -gt 0 ] || { echo "glue check: no .cpp under src/{motor_controller,force_receiver,imu_node,common}" >&2; exit 1; }
failed=0
for major in 2 3; do
    std=gnu++11
    [ "$major" = 3 ] && std=gnu++2b
    for s in "${srcs[@]}"; do
        if ! "$CXX" -std=$std -DWALLBOT_DECLS_ARDUINO_MAJOR=$major "${FLAGS[@]}" "${incs[@]}" "$s"; then
            echo "glue check: FAILED ${s#"$top/"} (Arduino-ESP32 $major.x path, -std=$std)" >&2
            failed=1
        fi
    done
done
[ $failed -eq 0 ] || exit 1
echo "glue check: ${#srcs[@]} sources compile against tools/esp32_decls for Arduino-ESP32 2.x and 3.x (-Werror)"
