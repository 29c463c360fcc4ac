"""The stand-in's -DUNITY_STANDIN_FAILFAST (tools/mutate.py's mutant builds) keeps the verdict."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / "tools"))
import csuite  # noqa: E402

SUITE = r"""
#include "unity.h"
void setUp(void) {}
void tearDown(void) {}
static void test_passes(void) { TEST_ASSERT_EQUAL_INT(1, 1); }
static void test_fails_first(void) { TEST_ASSERT_EQUAL_INT(1, 2); }
static void test_fails_second(void) { TEST_ASSERT_EQUAL_INT(3, 4); }
int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_passes);
    RUN_TEST(test_fails_first);
    RUN_TEST(test_fails_second);
    return UNITY_END();
}
"""


def _build(tmp_path: Path, *flags: str) -> Path:
    src, exe = tmp_path / "suite.c", tmp_path / ("suite" + "".join(f.strip("-") for f in flags))
    src.write_text(SUITE)
    subprocess.run(["cc", *csuite.strict_flags(), f"-I{TOP / 'test' / 'unity_standin'}", *flags, "-o", str(exe),
                    str(src), "-lm"], check=True)
    return exe


def test_failfast_stops_at_the_first_failure_with_the_same_verdict(tmp_path):
    # Invariant: a fail-fast build ends at the first failing test (the second never runs), exits
    # non-zero and is judged failed by csuite.run, as the full run is: a mutant's verdict
    # ("some test fails") does not depend on the option, only its cost does.
    full = subprocess.run([str(_build(tmp_path))], capture_output=True, text=True)
    fast = subprocess.run([str(_build(tmp_path, "-DUNITY_STANDIN_FAILFAST"))], capture_output=True, text=True)
    assert "test_fails_second:FAIL" in full.stdout and "2 Failures" in full.stdout
    assert "test_fails_first:FAIL" in fast.stdout and "test_fails_second" not in fast.stdout
    assert fast.returncode != 0 and full.returncode != 0
    assert not csuite.run("failfast", _build(tmp_path, "-DUNITY_STANDIN_FAILFAST")).passed
