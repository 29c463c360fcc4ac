"""Offline test runner for the `native` env.

PlatformIO's own Unity runner would add `throwtheswitch/Unity` from the
registry, which these machines cannot reach. This runner keeps its parser
(it reads the same `FILE:LINE:name:PASS|FAIL` lines and summary) but adds no
library: the tests compile against test/unity_standin/unity.h, put on the
include path by the env's build_flags.
"""
from platformio.test.runners.unity import UnityTestRunner


class CustomTestRunner(UnityTestRunner):
    EXTRA_LIB_DEPS = None

    def configure_build_env(self, env):
        # No unity_config.h/.c generation: the stand-in prints with stdio.
        return env
