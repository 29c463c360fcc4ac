"""The on-target gates must be able to fail.

Each test builds a scratch copy of just what a gate reads, breaks it on
purpose, and expects the gate to go red for that reason (and, as a control,
green on the unbroken copy where that is cheap):

- the QEMU envs: a failing assertion is reported FAILED on both MCUs (Unity's
  output parsed from semihosting, as on `native`), a stack overflow on the
  Cortex-M4F stops at the MPU guard and the suite is ERRORED;
- the glue check: a 2.x-only call on the 3.x path, and a type error against
  lib/, fail `tools/glue_check.sh`;
- the portability gate: a double promotion in lib/ fails every target.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[2]
PIO = Path(sys.executable).with_name("pio")
ENV = dict(os.environ, PLATFORMIO_SETTING_ENABLE_TELEMETRY="no",
           PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL="3650")


def _copy(dst: Path, *names: str) -> None:
    for name in names:
        src = TOP / name
        (dst / name).parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst / name)
        else:
            shutil.copy2(src, dst / name)


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=ENV, timeout=900)


# ---- QEMU envs ---------------------------------------------------------------------------------

def _qemu_project(dst: Path, suite: str) -> None:
    _copy(dst, "platformio.ini", "tools/platformio", "lib", "test/test_custom_runner.py",
          "test/unity_standin")
    (dst / "src").mkdir()
    (dst / "test" / f"test_{suite}").mkdir(parents=True)
    shutil.copy2(TOP / "test" / "selfcheck" / f"{suite}.c", dst / "test" / f"test_{suite}" / "test_main.c")


@pytest.mark.parametrize("env", ["qemu-m4f", "qemu-rv32"])
def test_failing_assertion_is_reported_failed_on_the_emulated_mcu(tmp_path: Path, env: str) -> None:
    """Invariant: on each MCU every fail_* case of must_fail.c is FAILED, the case after them PASSED."""
    _qemu_project(tmp_path, "must_fail")
    proc = _run([str(PIO), "test", "-e", env, "-f", "test_must_fail"], tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    source = (TOP / "test" / "selfcheck" / "must_fail.c").read_text()
    expected = set(re.findall(r"RUN_TEST\((fail_\w+)\)", source))
    assert expected and set(re.findall(r":\s+(fail_\w+).*\[FAILED\]", out)) == expected, out
    assert re.search(r"pass_after_failures\s+\[PASSED\]", out), out
    assert re.search(rf"{env}\s+test_must_fail\s+FAILED", out), out


def test_stack_overflow_stops_at_the_m4f_guard(tmp_path: Path) -> None:
    """Invariant: a suite that overflows its stack on the M4F is ERRORED with the guard's report,
    not PASSED, hung, or silently corrupting the heap."""
    _qemu_project(tmp_path, "stack_overflow")
    proc = _run([str(PIO), "test", "-v", "-e", "qemu-m4f", "-f", "test_stack_overflow"], tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "m4f runtime: STACK OVERFLOW" in out, out
    assert re.search(r"qemu-m4f\s+test_stack_overflow\s+ERRORED", out), out


# ---- glue check --------------------------------------------------------------------------------

def _glue_project(dst: Path) -> None:
    _copy(dst, "tools/glue_check.sh", "tools/esp32_decls", "lib", "src")


def _glue(dst: Path) -> subprocess.CompletedProcess:
    return _run(["bash", "tools/glue_check.sh"], dst)


def test_glue_check_passes_the_unbroken_glue(tmp_path: Path) -> None:
    """Control for the two tests below: the glue as it is compiles on both core versions."""
    _glue_project(tmp_path)
    proc = _glue(tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_glue_check_fails_on_a_2x_call_on_the_3x_path(tmp_path: Path) -> None:
    """Invariant: the 3.x path sees only 3.x's API (ledcSetup was removed in 3.0)."""
    _glue_project(tmp_path)
    (tmp_path / "src" / "motor_controller" / "broken_pwm.cpp").write_text(
        '#include <Arduino.h>\nvoid broken_pwm(void) { ledcSetup(0, 20000, 8); }\n')
    proc = _glue(tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "FAILED src/motor_controller/broken_pwm.cpp (Arduino-ESP32 3.x path" in out, out
    assert "broken_pwm.cpp (Arduino-ESP32 2.x path" not in out, out


def test_glue_check_fails_on_a_type_error_against_lib(tmp_path: Path) -> None:
    """Invariant: glue that passes lib/ the wrong type fails on both paths."""
    _glue_project(tmp_path)
    (tmp_path / "src" / "common" / "broken_call.cpp").write_text(
        '#include <Arduino.h>\n#include "mc_core.h"\n'
        'void broken_call(mc_core_t &core) { mc_core_run_tick(core); }\n')
    proc = _glue(tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    for major in (2, 3):
        assert f"FAILED src/common/broken_call.cpp (Arduino-ESP32 {major}.x path" in out, out


# ---- portability gate --------------------------------------------------------------------------

TARGETS = ["arm", "rv32"] + (["xtensa"] if shutil.which("clang-22") else [])


@pytest.mark.parametrize("target", TARGETS)
def test_portability_gate_fails_on_a_double_promotion(tmp_path: Path, target: str) -> None:
    """Invariant: a lib/ source that promotes float to double fails the gate on every target."""
    _copy(tmp_path, "tools/portability_gate.sh")
    src = tmp_path / "lib" / "broken" / "src"
    src.mkdir(parents=True)
    (src / "broken.c").write_text("float half(float x);\nfloat half(float x) { return x * 0.5; }\n")
    proc = _run(["bash", "tools/portability_gate.sh", target], tmp_path)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "double-promotion" in out, out


@pytest.mark.skipif(not (shutil.which("clang-22") and shutil.which("llc-22")), reason="needs clang-22 and llc-22")
def test_xtensa_features_make_the_backends_esp32_code(tmp_path: Path) -> None:
    """Invariant: the gate's XTENSA_FEATURES make the same code as LLVM's own `-mcpu=esp32`
    (which the clang driver rejects): lib/ optimised to IR with the features, then compiled by
    llc once with them and once with them stripped and -mcpu=esp32, gives identical assembly.
    Catches a wrong feature that this code exercises (a missing +fp, say); one it never uses
    cannot show."""
    script = (TOP / "tools" / "portability_gate.sh").read_text()
    features = re.search(r"XTENSA_FEATURES=\(([^)]*)\)", script).group(1).split()
    cc = ["clang-22", "--target=xtensa", "-nostdlibinc", "-isystem", "/usr/lib/arm-none-eabi/include", "-Os"]
    for f in features:
        cc += ["-Xclang", "-target-feature", "-Xclang", f"+{f}"]
    for inc in sorted((TOP / "lib").glob("*/src")):
        cc += ["-I", str(inc)]
    for lib in ("mc_core", "pi_ctrl", "adc_lut", "moving_avg"):
        src = TOP / "lib" / lib / "src" / f"{lib}.c"
        ir = tmp_path / f"{lib}.ll"
        subprocess.run(cc + ["-S", "-emit-llvm", str(src), "-o", str(ir)], check=True, capture_output=True, text=True)
        stripped = tmp_path / f"{lib}.nofeat.ll"
        stripped.write_text(re.sub(r'"target-features"="[^"]*"', "", ir.read_text()))
        ours, backends = tmp_path / f"{lib}.a.s", tmp_path / f"{lib}.b.s"
        subprocess.run(["llc-22", "-mtriple=xtensa", "-O2", str(ir), "-o", str(ours)], check=True)
        subprocess.run(["llc-22", "-mtriple=xtensa", "-mcpu=esp32", "-O2", str(stripped), "-o", str(backends)],
                       check=True)
        assert ours.read_text() == backends.read_text(), lib
