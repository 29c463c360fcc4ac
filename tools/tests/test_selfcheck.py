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


STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wshadow", "-Wstrict-prototypes"]


def _compile_and_run(tmp_path: Path, source: Path, *defines: str) -> str:
    exe = tmp_path / source.stem
    subprocess.run(["cc", *STRICT, *defines, f"-I{TOP / 'test' / 'unity_standin'}", "-o", str(exe), str(source), "-lm"],
                   check=True, capture_output=True, text=True)
    return subprocess.run([str(exe)], capture_output=True, text=True, timeout=60).stdout


def test_each_failure_prints_unitys_line(tmp_path: Path) -> None:
    """Every must_fail case fails once, with the detail Unity 2.6.1 prints
    (its `unity:` comment), and the failing tearDown assertion after a failed
    test is a no-op as in Unity: this pins each strictness rule of the
    stand-in (64-bit integers, no narrowing, NOT_EQUAL on the own types, the
    float and array rules) so that it cannot drift looser again."""
    source = TOP / "test" / "selfcheck" / "must_fail.c"
    text = source.read_text()
    expected: dict[str, str] = {}
    for m in re.finditer(r"static void (fail_\w+)\(void\)(.*?)(?=static void|\Z)", text, re.S):
        detail = re.search(r"unity: (.*?) \*/", m.group(2))
        assert detail, f"must_fail.c: {m.group(1)} has no `unity:` comment"
        expected[m.group(1)] = detail.group(1)
    out = _compile_and_run(tmp_path, source)
    got: dict[str, list[str]] = {}
    for line in out.splitlines():
        m = re.match(r"[^:]+:\d+:(\w+):FAIL(?:: (.*))?$", line)
        if m:
            got.setdefault(m.group(1), []).append(m.group(2) or "")
    assert set(got) == set(expected), out
    for name, detail in expected.items():
        assert got[name] == [detail], f"{name}: {got[name]} != [{detail!r}]"
    assert re.search(r"^pass_after_failures:PASS$|:pass_after_failures:PASS$", out, re.M), out
    assert f"{len(expected) + 1} Tests {len(expected)} Failures 0 Ignored" in out, out


def test_reverse_order_catches_a_test_that_needs_an_earlier_one(tmp_path: Path) -> None:
    """UNITY_STANDIN_REVERSE (the order check of `make test`) runs RUN_TEST
    entries last-first: a suite whose second test relies on state the first
    left passes forward and must fail reversed."""
    suite = tmp_path / "order.c"
    suite.write_text(
        '#include "unity.h"\n'
        "static int loaded;\n"
        "void setUp(void) {}\nvoid tearDown(void) {}\n"
        "static void test_loads(void) { loaded = 1; TEST_ASSERT_TRUE(loaded); }\n"
        "static void test_uses(void) { TEST_ASSERT_EQUAL_INT(1, loaded); }\n"
        "int main(void) { UNITY_BEGIN(); RUN_TEST(test_loads); RUN_TEST(test_uses); return UNITY_END(); }\n")
    forward = _compile_and_run(tmp_path, suite)
    assert "2 Tests 0 Failures" in forward, forward
    reverse = _compile_and_run(tmp_path, suite, "-DUNITY_STANDIN_REVERSE")
    assert "2 Tests 1 Failures" in reverse and ":test_uses:FAIL" in reverse, reverse
    assert reverse.index("test_uses") < reverse.index("test_loads"), reverse
