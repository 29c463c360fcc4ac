# Cross build for a QEMU target with Debian's toolchains: no packages, no network.
# The board's build.target picks the toolchain, the CPU flags and the C runtime.
import os

from SCons.Script import Default, DefaultEnvironment

env = DefaultEnvironment()
platform_dir = env.PioPlatform().get_dir()
target = env.BoardConfig().get("build.target")

TARGETS = {
    # Cortex-M4F, hard float: newlib with semihosted stdio/files/exit (librdimon),
    # our own vector table, stack guard and stack high-water report (runtime/m4f).
    "m4f": dict(
        prefix="arm-none-eabi-",
        cpu=["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
        link=["-nostartfiles", "--specs=rdimon.specs",
              "-T", os.path.join(platform_dir, "runtime", "m4f", "mps2_an386.ld")],
        runtime="m4f",
    ),
    # RV32IMC, soft float (the ESP32-C3's ISA): picolibc with its semihosting
    # crt0 and stdio; code in QEMU virt's RAM at 0x80000000.
    "rv32": dict(
        prefix="riscv64-unknown-elf-",
        cpu=["-march=rv32imc", "-mabi=ilp32", "--specs=picolibc.specs"],  # specs: headers too
        link=["--oslib=semihost", "--crt0=semihost",
              "-Wl,--defsym=__flash=0x80000000", "-Wl,--defsym=__flash_size=0x400000",
              "-Wl,--defsym=__ram=0x80400000", "-Wl,--defsym=__ram_size=0x400000",
              "-Wl,--defsym=__stack_size=0x10000"],
        runtime=None,
    ),
}
if target not in TARGETS:
    raise SystemExit(f"wallbot-qemu: board build.target {target!r} is not one of {sorted(TARGETS)}")
t = TARGETS[target]
p = t["prefix"]

env.Replace(
    AR=p + "ar", AS=p + "gcc", CC=p + "gcc", CXX=p + "g++", GDB=p + "gdb",
    OBJCOPY=p + "objcopy", RANLIB=p + "ranlib", SIZETOOL=p + "size",
    PROGNAME="firmware", PROGSUFFIX=".elf",
)
env.Append(
    ASFLAGS=t["cpu"],
    CCFLAGS=t["cpu"] + ["-ffunction-sections", "-fdata-sections"],
    LINKFLAGS=t["cpu"] + t["link"] + ["-Wl,--gc-sections"],
    LIBS=["m"],
)
if t["runtime"]:
    env.BuildSources(os.path.join("$BUILD_DIR", "qemu_runtime"),
                     os.path.join(platform_dir, "runtime", t["runtime"]))

Default(env.BuildProgram())
