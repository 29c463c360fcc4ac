#!/usr/bin/env bash
# Runs a test ELF in QEMU with semihosting (its stdout is the program's, its
# exit code the program's), for test_testing_command in platformio.ini:
#   qemu-run.sh m4f|rv32 FIRMWARE.elf
# A suite that hangs is killed after QEMU_TIMEOUT seconds (exit 124, which
# PlatformIO reports as an errored suite). Files the program opens are
# relative to the working directory: PlatformIO runs this in the project.
set -euo pipefail
target=${1:?usage: qemu-run.sh m4f|rv32 FIRMWARE.elf}
elf=${2:?usage: qemu-run.sh m4f|rv32 FIRMWARE.elf}
[ -f "$elf" ] || { echo "qemu-run.sh: no such ELF: $elf" >&2; exit 2; }
case "$target" in
    m4f)  qemu=(qemu-system-arm -M mps2-an386) ;;
    rv32) qemu=(qemu-system-riscv32 -M virt -bios none) ;;
    *)    echo "qemu-run.sh: unknown target '$target' (m4f or rv32)" >&2; exit 2 ;;
esac
exec timeout "${QEMU_TIMEOUT:-300}" "${qemu[@]}" -display none -nodefaults -nic none \
    -semihosting-config enable=on,target=native -kernel "$elf"
