"""Build and run the Unity suites of test/ with the system C compiler directly.

`pio test -e native` is the suites' verdict in `make test`; this is the same
compile (the stand-in, platformio.ini's strict flags, the lib/ sources a suite
reaches through its #includes) without PlatformIO's per-run overhead, for two
jobs that build many variants: the order check (every suite run with its
RUN_TEST entries in reverse, UNITY_STANDIN_REVERSE) and `make mutate` (every
mutant against the suites that link the mutated library).

    python tools/csuite.py --reverse [SUITE ...]   # the order check

The verdict of a run is the stand-in's: a suite passes iff it exits 0, prints
its `N Tests 0 Failures` summary and no line ends in `:FAIL...`.
"""
from __future__ import annotations

import argparse
import configparser
import os
import re
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
LIB = TOP / "lib"
TEST = TOP / "test"
INCLUDE_RE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
SUMMARY_RE = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.M)


def strict_flags() -> list[str]:
    """platformio.ini's [common] c_flags_strict: one place for the flags."""
    ini = configparser.ConfigParser(interpolation=None)
    ini.read(TOP / "platformio.ini")
    return shlex.split(ini["common"]["c_flags_strict"])


def suites() -> list[str]:
    return sorted(p.name for p in TEST.iterdir() if p.is_dir() and p.name.startswith("test_"))


def _header_index() -> dict[str, Path]:
    """header file name -> lib/<lib>/src/<header>"""
    return {h.name: h for h in LIB.glob("*/src/*.h")}


def _includes(path: Path) -> list[str]:
    return INCLUDE_RE.findall(path.read_text(errors="replace"))


def lib_sources(suite: str) -> list[Path]:
    """The lib/ .c files a suite links: those beside every lib header its
    sources reach, transitively (as PlatformIO's deep+ dependency finder)."""
    headers = _header_index()
    seen_dirs: set[Path] = set()
    todo = list((TEST / suite).glob("*.c"))
    done: set[Path] = set()
    while todo:
        f = todo.pop()
        if f in done:
            continue
        done.add(f)
        for inc in _includes(f):
            h = headers.get(Path(inc).name)
            if h is None:
                continue
            todo.append(h)
            if h.parent not in seen_dirs:
                seen_dirs.add(h.parent)
                todo.extend(h.parent.glob("*.c"))
    return sorted(p for d in seen_dirs for p in d.glob("*.c"))


def suite_files(suite: str) -> list[Path]:
    """Every file (test sources, lib sources and headers) a suite's build reads."""
    headers = _header_index()
    files = set((TEST / suite).glob("*.c")) | set(lib_sources(suite))
    for c in list(files):
        for inc in _includes(c):
            if Path(inc).name in headers:
                files.add(headers[Path(inc).name])
    for d in {p.parent for p in lib_sources(suite)}:
        files |= set(d.glob("*.h"))
    return sorted(files)


@dataclass
class Result:
    suite: str
    passed: bool
    detail: str  # "" when passed; else the first failing line or the build/run error


def build(suite: str, exe: Path, *, src_root: Path = TOP, reverse: bool = False,
          sanitize: bool = False, extra: tuple[str, ...] = ()) -> str:
    """Compiles one suite into exe from the tree at src_root (a copy of lib/
    and test/ for mutants). Returns "" or the compiler's complaint."""
    lib_src = [src_root / p.relative_to(TOP) for p in lib_sources(suite)]
    inc = sorted({f"-I{src_root / 'lib' / d.name / 'src'}" for d in LIB.iterdir() if (d / "src").is_dir()})
    cmd = ["cc", *strict_flags(), f"-I{src_root / 'test' / 'unity_standin'}", *inc, "-O0", "-g0",
           *(["-DUNITY_STANDIN_REVERSE"] if reverse else []),
           *(["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined"] if sanitize else []),
           *extra, "-o", str(exe),
           *map(str, sorted((src_root / "test" / suite).glob("*.c"))), *map(str, lib_src),
           "-lm", "-lmbedcrypto"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    return "" if proc.returncode == 0 else (proc.stderr.strip().splitlines() or ["compile failed"])[0]


def run(suite: str, exe: Path, timeout_s: float = 60.0) -> Result:
    """Runs a built suite from the project folder (vectors are found from there)."""
    try:
        proc = subprocess.run([str(exe)], capture_output=True, text=True, errors="replace", cwd=TOP,
                              timeout=timeout_s, env=dict(os.environ, ASAN_OPTIONS="detect_leaks=0"))
    except subprocess.TimeoutExpired:
        return Result(suite, False, f"timed out after {timeout_s:g} s")
    out = proc.stdout
    fails = [ln for ln in out.splitlines() if re.search(r":FAIL(:|$)", ln)]
    m = SUMMARY_RE.search(out)
    if proc.returncode != 0:
        return Result(suite, False, f"exit {proc.returncode}" + (f": {fails[0]}" if fails else ""))
    if fails or not m or m.group(2) != "0":
        return Result(suite, False, fails[0] if fails else "no summary line")
    return Result(suite, True, "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("suites", nargs="*", help="suite folders (default: every test/test_*)")
    ap.add_argument("--reverse", action="store_true", help="run each suite's tests in reverse order")
    ap.add_argument("--sanitize", action="store_true", help="build with ASan/UBSan as the native env does")
    args = ap.parse_args(argv)
    names = args.suites or suites()
    unknown = [s for s in names if s not in suites()]
    if unknown:
        print(f"csuite: no suite test/{unknown[0]}", file=sys.stderr)
        return 2
    bad = 0
    with tempfile.TemporaryDirectory(prefix="csuite-") as tmp:
        for s in names:
            exe = Path(tmp) / s
            err = build(s, exe, reverse=args.reverse, sanitize=args.sanitize)
            r = Result(s, False, f"build: {err}") if err else run(s, exe)
            order = "reverse" if args.reverse else "forward"
            print(f"{s} ({order}): {'PASSED' if r.passed else 'FAILED ' + r.detail}", flush=True)
            bad += not r.passed
    print(f"{len(names) - bad} passed, {bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
