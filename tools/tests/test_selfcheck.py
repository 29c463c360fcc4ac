"""The test tooling must be able to fail.

A scratch copy of the build (platformio.ini, our native platform, the Unity
stand-in, lib/ and test/test_unity_standin) gets the deliberately failing suite
test/selfcheck/must_fail.c. `make test-native` (the step `make test` runs)
must then exit non-zero, report every `fail_*` case FAILED, and still pass the
untouched suite and the passing case after the failures.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]


def _scratch_project(dst: Path) -> None:
    for name in ("platformio.ini", "Makefile"):
        shutil.copy2(TOP / name, dst / name)
    shutil.copytree(TOP / "tools" / "platformio", dst / "tools" / "platformio")
    shutil.copytree(TOP / "lib", dst / "lib")
    (dst / "src").mkdir()
    test = dst / "test"
    test.mkdir()
    shutil.copy2(TOP / "test" / "test_custom_runner.py", test)
    shutil.copytree(TOP / "test" / "unity_standin", test / "unity_standin")
    shutil.copytree(TOP / "test" / "test_unity_standin", test / "test_unity_standin")
    (test / "test_must_fail").mkdir()
    shutil.copy2(TOP / "test" / "selfcheck" / "must_fail.c", test / "test_must_fail" / "test_main.c")


def test_failing_assertion_turns_native_tests_red(tmp_path: Path) -> None:
    _scratch_project(tmp_path)
    pio = Path(sys.executable).with_name("pio")
    env = dict(os.environ, PLATFORMIO_SETTING_ENABLE_TELEMETRY="no")
    proc = subprocess.run(
        ["make", "--no-print-directory", "-C", str(tmp_path), "test-native", f"PIO={pio}",
         "PIOFLAGS=-f test_must_fail -f test_unity_standin"],
        capture_output=True, text=True, env=env, timeout=600,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    source = (TOP / "test" / "selfcheck" / "must_fail.c").read_text()
    expected_failures = set(re.findall(r"RUN_TEST\((fail_\w+)\)", source))
    reported_failed = set(re.findall(r":\s+(fail_\w+).*\[FAILED\]", out))
    assert expected_failures and reported_failed == expected_failures, out
    assert re.search(r"pass_after_failures\s+\[PASSED\]", out), out
    assert re.search(r"native\s+test_unity_standin\s+PASSED", out), out
    assert re.search(r"native\s+test_must_fail\s+FAILED", out), out
