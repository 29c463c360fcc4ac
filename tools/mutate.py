"""`make mutate`: mutation testing of the C libraries (universalmutator) and
the host_tools modules (mutmut). Not part of `make test`: it takes long.

C: every library in lib/ is a target (lib/link's CAN transport, link_can.[ch],
is its own). Each mutant of one of its files (.c and .h: the inline step
functions live in headers) is built with the system compiler against the
Unity stand-in (tools/csuite.py: the native env's flags, no PlatformIO per
mutant) into every suite that links the library, its own suite first, and is
killed as soon as one suite fails, crashes or times out; the suites'
verdict is the mutant's verdict.
  Mutants that do not compile under the strict flags are stillborn (not
counted). A mutant whose -O1 object code (of every source it touches, for a
header all that include it) equals the original's is equivalent by construction (trivial compiler
equivalence: comments, dead stores, `x + 0`; a mutant whose preprocessed sources are the original's,
a comment's change, is that without compiling); one identical to an earlier
mutant is redundant (not run twice). Any other equivalent mutant must be
listed, with a one-line reason, in test/mutation-equivalents.txt.

Python: mutmut runs each module's own tests (PY_TESTS) in a scratch copy
(build/mutate/py-<target>); listed equivalents are mutmut's mutant names.

Per target: killed, survived, equivalent, score = killed / (killed + survived)
into build/mutation.json, a `mutation.<target>.score X ratio` line, and the
survivors (file, line, was/now) in build/mutate/<target>.survivors.txt.

    MUTATE_TARGETS="pi_ctrl tension" python tools/mutate.py   # a subset
    MUTATE_MAX=200 ...  # C: at most 200 mutants per target, evenly spread (a quick estimate, marked sampled)
    MUTATE_JOBS=2 ...   # C: judge 2 mutants at a time (each worker its own tree copy); default 1
    MUTATE_RESUME=1 ... # Python: go on with the last run's scratch copy (survivors judged again)

The verdicts and counts do not depend on MUTATE_JOBS: each worker judges its
mutants as a serial run would, and a mutant whose object code equals an
earlier one's (in the mutants' order) is redundant whichever worker ran it.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import csuite  # noqa: E402

TOP = csuite.TOP
BUILD = TOP / "build" / "mutate"
EQUIVALENTS = TOP / "test" / "mutation-equivalents.txt"
PY_TARGETS = {
    "tension": "host_tools/tension.py",
    "estimation": "host_tools/estimation.py",
    "trajectory": "host_tools/trajectory.py",
    "controller": "host_tools/controller.py",
    "codec": "host_tools/link/codec.py",
}
# Each module's own tests (the whole host_tools suite per mutant is too slow on a shared machine).
PY_TESTS = {
    "tension": "host_tools/tests/test_tension.py",
    "estimation": "host_tools/tests/test_estimation.py host_tools/tests/test_estimation_edges.py host_tools/tests/test_estimation_exact.py",
    "trajectory": "host_tools/tests/test_trajectory.py",
    "controller": "host_tools/tests/test_controller.py host_tools/tests/test_controller_edges.py",
    "codec": "host_tools/tests/test_link_codec.py host_tools/tests/test_link_codec_edges.py host_tools/tests/test_link_vectors.py",
}


def c_targets() -> dict[str, list[Path]]:
    """target -> its source files (relative to TOP)."""
    out: dict[str, list[Path]] = {}
    for d in sorted(p for p in (TOP / "lib").iterdir() if (p / "src").is_dir()):
        for f in sorted((d / "src").glob("*.[ch]")):
            name = "link_can" if f.stem == "link_can" else d.name
            out.setdefault(name, []).append(f.relative_to(TOP))
    return out


@dataclass
class Score:
    target: str
    killed: int = 0
    survived: int = 0
    equivalent: int = 0          # listed + trivially equivalent (same object code)
    listed_equivalent: int = 0
    stillborn: int = 0           # did not compile (C)
    redundant: int = 0           # same object code as an earlier mutant (C)
    generated: int = 0
    sampled: bool = False
    earlier_seconds: float = 0.0  # Python, MUTATE_RESUME: wall time of the runs this one went on from
    survivors: list[str] = field(default_factory=list)

    @property
    def score(self) -> float:
        n = self.killed + self.survived
        return self.killed / n if n else 1.0


def progress(msg: str) -> None:
    print(f"mutate: {msg}", file=sys.stderr, flush=True)


# ---- equivalents file --------------------------------------------------------------------------
def load_equivalents() -> dict[tuple[str, ...], str]:
    """C: (path, was, now) -> reason; Python: (target, mutant name) -> reason. Bad lines stop the run."""
    eq: dict[tuple[str, ...], str] = {}
    if not EQUIVALENTS.exists():
        return eq
    for n, line in enumerate(EQUIVALENTS.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split("\t")
        if len(parts) == 4 and parts[0].startswith("lib/"):
            key: tuple[str, ...] = (parts[0], parts[1].strip(), parts[2].strip())
        elif len(parts) == 3 and parts[0] in PY_TARGETS:
            key = (parts[0], parts[1].strip())
        else:
            raise SystemExit(f"mutate: {EQUIVALENTS.relative_to(TOP)}:{n}: expected `path<TAB>was<TAB>now<TAB>reason` "
                             f"or `target<TAB>mutant<TAB>reason`, got {line!r}")
        if not parts[-1].strip():
            raise SystemExit(f"mutate: {EQUIVALENTS.relative_to(TOP)}:{n}: an equivalent needs its one-line reason")
        eq[key] = parts[-1].strip()
    return eq


# ---- C -----------------------------------------------------------------------------------------
def _changed_line(orig: list[str], mut: list[str]) -> tuple[int, str, str]:
    for i, (a, b) in enumerate(zip(orig, mut)):
        if a != b:
            return i + 1, a.strip(), b.strip()
    i = min(len(orig), len(mut))
    return i + 1, (orig[i].strip() if i < len(orig) else ""), (mut[i].strip() if i < len(mut) else "")


class CBuild:
    """Objects of every source the target's suites compile (tree copy at root, -O1, the
    native env's strict flags), so a mutant costs one compile per source it touches and
    one link per suite it reaches."""

    def __init__(self, root: Path, suites: list[str], obj_dir: Path) -> None:
        self.root, self.suites, self.obj_dir = root, suites, obj_dir
        self.inc = [f"-I{root / 'test' / 'unity_standin'}"] + sorted(
            f"-I{root / 'lib' / d.name / 'src'}" for d in (TOP / "lib").iterdir() if (d / "src").is_dir())
        self.sources: dict[str, list[Path]] = {
            s: sorted((root / "test" / s).glob("*.c")) + [root / p.relative_to(TOP) for p in csuite.lib_sources(s)]
            for s in suites}
        self.all_sources = sorted({src for v in self.sources.values() for src in v})
        self.deps: dict[Path, set[Path]] = {}
        self.base_obj: dict[Path, Path] = {}
        self.base_pp: dict[Path, bytes] = {src: self.preprocess(src) for src in self.all_sources}
        for src in self.all_sources:
            obj = self._obj(src, "base")
            err = self.compile(src, obj)
            if err:
                raise SystemExit(f"mutate: {src.relative_to(root)} does not compile unmutated: {err}")
            self.base_obj[src] = obj
            mm = subprocess.run(["cc", *self.inc, "-MM", str(src)], capture_output=True, text=True, check=True)
            self.deps[src] = {Path(t) for t in mm.stdout.replace("\\\n", " ").split()[1:] if t.endswith(".h")}

    def _obj(self, src: Path, tag: str) -> Path:
        return self.obj_dir / f"{src.parent.name}.{src.stem}.{tag}.o"

    def compile(self, src: Path, obj: Path) -> str:
        proc = subprocess.run(["cc", *csuite.strict_flags(), *self.inc, "-O1", "-g0", "-c", str(src), "-o", str(obj)],
                              capture_output=True, text=True)
        return "" if proc.returncode == 0 else (proc.stderr.strip().splitlines() or ["compile failed"])[0]

    def preprocess(self, src: Path) -> bytes:
        """What the compiler proper reads (comments gone, line markers kept)."""
        return subprocess.run(["cc", *csuite.strict_flags(), *self.inc, "-E", str(src)],
                              capture_output=True).stdout

    def syntax_ok(self, src: Path) -> bool:
        """The front end alone (-fsyntax-only: no code generation, ~1/5 of a compile): a mutant
        it refuses would fail the full compile too, so it is stillborn at a fifth of the cost."""
        return subprocess.run(["cc", *csuite.strict_flags(), *self.inc, "-fsyntax-only", str(src)],
                              capture_output=True).returncode == 0

    def touched_by(self, path: Path) -> list[Path]:
        """Sources whose object a change to path changes."""
        if path.suffix == ".c":
            return [path]
        return [src for src in self.all_sources if path in self.deps[src] or path.resolve() in self.deps[src]]

    def link(self, suite: str, objs: dict[Path, Path], exe: Path) -> str:
        files = [str(objs.get(src, self.base_obj[src])) for src in self.sources[suite]]
        proc = subprocess.run(["cc", "-o", str(exe), *files, "-lm", "-lmbedcrypto"], capture_output=True, text=True)
        return "" if proc.returncode == 0 else (proc.stderr.strip().splitlines() or ["link failed"])[0]


def _suites_for(files: list[Path], own: str) -> list[str]:
    wanted = {TOP / f for f in files}
    users = [s for s in csuite.suites() if wanted & set(csuite.suite_files(s))]
    return sorted(users, key=lambda s: (s != f"test_{own}", s))


def _digest(root: Path, objs: dict[Path, Path]) -> str:
    """Of the objects and their sources' paths below root (every worker has its own tree
    copy; -g0 objects do not name it)."""
    h = hashlib.sha256()
    for src in sorted(objs):
        h.update(str(src.relative_to(root)).encode())
        h.update(objs[src].read_bytes())
    return h.hexdigest()


def _judge(cb: CBuild, suites: list[str], path: Path, orig_path: Path, base: str, seen: set[str],
           timeouts: dict[str, float], listed: bool) -> tuple[str, str | None]:
    """Verdict for the mutant now on disk at path, and the digest of all the objects it
    touches when they were all built (None otherwise: it takes no part in redundancy).
    Compiles lazily, suite by suite (own suite first), so a mutant the first suite kills
    costs only that suite's sources. seen: the digests this process judged before."""
    digest: str | None = None
    touched = set(cb.touched_by(path))
    objs: dict[Path, Path] = {}
    # Equivalent by construction, without compiling: every touched source preprocesses to the
    # original's bytes (a comment's change), so every object is the original's.
    if all(cb.preprocess(src) == cb.base_pp[src] for src in sorted(touched)):
        return "equivalent", None
    if touched and not cb.syntax_ok(path if path.suffix == ".c" else min(touched)):
        return "stillborn", None
    for s in suites:
        need = [src for src in cb.sources[s] if src in touched and src not in objs]
        for src in need:
            obj = cb._obj(src, "mut." + src.parent.name)
            if cb.compile(src, obj):
                return "stillborn", None
            objs[src] = obj
        if s == suites[0]:
            # the rest of the touched sources, only to tell equivalent/redundant from the rest when
            # the first suite's own objects are unchanged (otherwise the mutant is real: run it)
            own = {src: objs[src] for src in objs}
            if _digest(cb.root, own) == _digest(cb.root, {src: cb.base_obj[src] for src in own}):
                for src in sorted(touched - set(objs)):
                    obj = cb._obj(src, "mut." + src.parent.name)
                    if cb.compile(src, obj):
                        return "stillborn", None
                    objs[src] = obj
                if _digest(cb.root, objs) == base:
                    return "equivalent", None
            if len(objs) == len(touched):
                digest = _digest(cb.root, objs)
                if digest in seen:
                    return "redundant", digest
                seen.add(digest)
            if listed:
                return "listed", digest
        exe = cb.obj_dir / "suite"
        if cb.link(s, objs, exe) or not csuite.run(s, exe, timeout_s=timeouts[s]).passed:
            return "killed", digest
    # A survivor of the fast build gets the suites' real verdict: `pio test -e native` builds them
    # with ASan/UBSan, which kill an out-of-bounds write or an overflow the plain build runs through.
    exe = cb.obj_dir / "suite.san"
    for s in suites:
        if (csuite.build(s, exe, src_root=cb.root, sanitize=True)
                or not csuite.run(s, exe, timeout_s=3 * timeouts[s]).passed):
            return "killed", digest
    return "survived", digest


class _Judge:
    """Judges mutants one at a time in its own tree copy (a mutant is written into the tree,
    judged, and the original put back): one per worker process."""

    def __init__(self, work: Path, name: str, suites: list[str], files: list[Path],
                 equivalents: dict[tuple[str, ...], str], timeouts: dict[str, float]) -> None:
        self.root = work / name
        if not self.root.exists():
            for part in ("lib", "test"):
                shutil.copytree(TOP / part, self.root / part)
        (work / f"obj-{name}").mkdir(exist_ok=True)
        self.cb = CBuild(self.root, suites, work / f"obj-{name}")
        self.suites, self.equivalents, self.timeouts = suites, equivalents, timeouts
        self.originals = {f: (TOP / f).read_text() for f in files}
        self.base_digest = {f: _digest(self.root, {src: self.cb.base_obj[src] for src in self.cb.touched_by(self.root / f)})
                            for f in files}
        self.seen: set[str] = set()

    def __call__(self, job: tuple[Path, Path]) -> tuple[str, str | None, int, str, str]:
        """(verdict, digest, line, was, now) of one mutant (file, mutant text path)."""
        f, mpath = job
        text = mpath.read_text()
        line, was, now = _changed_line(self.originals[f].splitlines(), text.splitlines())
        dst = self.root / f
        dst.write_text(text)
        try:
            verdict, digest = _judge(self.cb, self.suites, dst, dst, self.base_digest[f], self.seen, self.timeouts,
                                     (str(f), was, now) in self.equivalents)
        finally:
            dst.write_text(self.originals[f])
        return verdict, digest, line, was, now


_WORKER: _Judge | None = None  # in a MUTATE_JOBS worker process


def _worker_init(work: Path, suites: list[str], files: list[Path], equivalents: dict[tuple[str, ...], str],
                 timeouts: dict[str, float]) -> None:
    global _WORKER
    _WORKER = _Judge(work, f"tree-{os.getpid()}", suites, files, equivalents, timeouts)


def _worker_judge(job: tuple[Path, Path]) -> tuple[str, str | None, int, str, str]:
    assert _WORKER is not None
    return _WORKER(job)


def mutate_c(target: str, files: list[Path], equivalents: dict[tuple[str, ...], str], max_mutants: int,
             n_jobs: int = 1) -> Score:
    sc = Score(target)
    work = BUILD / f"c-{target}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    suites = _suites_for(files, target)
    if not suites:
        raise SystemExit(f"mutate: no Unity suite links {target} ({', '.join(map(str, files))})")
    judge = _Judge(work, "tree", suites, files, equivalents, {})
    exe = work / "suite"
    # Baseline: every suite passes unmutated; its time sets the timeout (10x, at least 10 s).
    for s in suites:
        err = judge.cb.link(s, {}, exe)
        t0 = time.monotonic()
        r = csuite.run(s, exe) if not err else csuite.Result(s, False, err)
        if not r.passed:
            raise SystemExit(f"mutate: {s} fails before any mutation: {r.detail}")
        judge.timeouts[s] = max(10.0, 10 * (time.monotonic() - t0))
    mutate_bin = Path(sys.executable).with_name("mutate")
    jobs: list[tuple[Path, Path]] = []
    for f in files:
        mdir = work / "mutants" / f.name
        mdir.mkdir(parents=True)
        subprocess.run([str(mutate_bin), str(TOP / f), "c", "--noCheck", "--mutantDir", str(mdir)],
                       capture_output=True, check=True, cwd=work)
        jobs += [(f, m) for m in sorted(mdir.iterdir(), key=lambda p: int(re.findall(r"\d+", p.name)[-1]))]
    sc.generated = len(jobs)
    if max_mutants and len(jobs) > max_mutants:
        step = len(jobs) / max_mutants
        jobs = [jobs[int(i * step)] for i in range(max_mutants)]
        sc.sampled = True
    pool = None
    if n_jobs > 1:
        # Each worker its own tree; imap hands the mutants out in order and yields their verdicts
        # in order, so a worker's own "redundant" always names a mutant judged before.
        pool = multiprocessing.get_context("fork").Pool(
            n_jobs, _worker_init, (work, suites, files, equivalents, judge.timeouts))
        verdicts = pool.imap(_worker_judge, jobs, chunksize=1)
    else:
        verdicts = map(judge, jobs)
    seen: set[str] = set()
    survivors_txt = []
    t_start = time.monotonic()
    try:
        for n, ((f, _), (verdict, digest, line, was, now)) in enumerate(zip(jobs, verdicts), 1):
            if digest is not None:  # redundant: the same object code as an earlier mutant, in any worker
                if digest in seen:
                    verdict = "redundant"
                seen.add(digest)
            if verdict == "stillborn":
                sc.stillborn += 1
            elif verdict == "equivalent":
                sc.equivalent += 1
            elif verdict == "listed":
                sc.equivalent += 1
                sc.listed_equivalent += 1
            elif verdict == "redundant":
                sc.redundant += 1
            elif verdict == "killed":
                sc.killed += 1
            else:
                sc.survived += 1
                sc.survivors.append(f"{f}:{line}")
                survivors_txt.append(f"{f}:{line}\n  was: {was}\n  now: {now}\n")
            if n % 20 == 0 or n == len(jobs):
                (BUILD / f"{target}.survivors.txt").write_text("".join(survivors_txt))  # so far
                rate = n / max(time.monotonic() - t_start, 1e-9)
                progress(f"{target} {n}/{len(jobs)} killed {sc.killed} survived {sc.survived} "
                         f"equivalent {sc.equivalent} ({rate:.1f} mutants/s, {n_jobs} job{'s' if n_jobs > 1 else ''})")
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    (BUILD / f"{target}.survivors.txt").write_text("".join(survivors_txt))
    shutil.rmtree(work, ignore_errors=True)
    return sc


# ---- Python ------------------------------------------------------------------------------------
PY_JOBS = 2   # mutmut workers: the machine is shared (mutmut's default is one per core)

# A root conftest.py in the scratch copy: mutmut runs each mutant's tests (those that reach the
# mutated function) with -x, so running them fastest first (durations from mutmut's clean stats
# run) kills most mutants in their cheapest test. Only the order changes: a survivor still runs
# every test that reaches it, and a killed mutant fails whichever test fails first.
_FASTEST_FIRST = '''"""Written by tools/mutate.py: the mutant's tests run fastest first."""
import json
from pathlib import Path


def pytest_collection_modifyitems(items):
    stats = Path("mutmut-stats.json")
    if stats.exists():
        seconds = json.loads(stats.read_text()).get("duration_by_test", {})
        items.sort(key=lambda item: seconds.get(item.nodeid, float("inf")))
'''

def _py_tree(work: Path, module: str, target: str) -> None:
    """The scratch copy mutmut works in: host_tools, the link vectors and their generator, and
    its setup.cfg. Refreshed in place on a resume (mutmut keeps its verdicts in work/mutants)."""
    shutil.copytree(TOP / "host_tools", work / "host_tools", ignore=shutil.ignore_patterns("__pycache__"),
                    dirs_exist_ok=True)
    shutil.copytree(TOP / "test" / "vectors", work / "test" / "vectors", dirs_exist_ok=True)
    (work / "tools").mkdir(exist_ok=True)
    shutil.copy2(TOP / "tools" / "gen_link_vectors.py", work / "tools")  # test_link_vectors regenerates with it
    shutil.copy2(TOP / "pyproject.toml", work)
    (work / "conftest.py").write_text(_FASTEST_FIRST)
    (work / "setup.cfg").write_text(
        "[mutmut]\n"
        f"source_paths = {module}\n"
        "pytest_add_cli_args_test_selection =\n" + "".join(f"    {t}\n" for t in PY_TESTS[target].split()) +
        "also_copy =\n    host_tools\n    test\n    tools\n    conftest.py\n")


def _mutmut(target: str, work: Path, args: list[str], env: dict[str, str]) -> None:
    """One `mutmut run`, with a progress line every 30 s."""
    proc = subprocess.Popen([str(Path(sys.executable).with_name("mutmut")), "run", "--max-children", str(PY_JOBS),
                             *args], cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    assert proc.stdout is not None
    last = 0.0
    buf = ""
    try:
        while True:
            ch = proc.stdout.read(256)
            if not ch:
                break
            buf = (buf + ch)[-400:]
            if time.monotonic() - last > 30:
                m = re.findall(r"(\d+)/(\d+)\s+🎉 (\d+).*?🙁 (\d+)", buf)
                if m:
                    done, total, k, s = m[-1]
                    progress(f"{target} {done}/{total} killed {k} survived {s}")
                last = time.monotonic()
        if proc.wait() != 0:
            raise SystemExit(f"mutate: mutmut run failed for {target}: {buf[-300:]}")
    finally:
        if proc.poll() is None:       # interrupted (SIGTERM): stop mutmut too
            proc.terminate()
            proc.wait()


def _py_statuses(work: Path, env: dict[str, str]) -> dict[str, str]:
    res = subprocess.run([str(Path(sys.executable).with_name("mutmut")), "results", "--all", "true"], cwd=work,
                         capture_output=True, text=True, env=env)
    return {k: v.strip() for k, v in re.findall(r"^\s*(\S+__mutmut_\d+): (\S[^\n]*)$", res.stdout, re.M)}


def mutate_py(target: str, module: str, equivalents: dict[tuple[str, ...], str], resume: bool = False) -> Score:
    """mutmut on one module. With resume (MUTATE_RESUME=1) an earlier, possibly interrupted run
    in the same scratch copy goes on against the current tree: mutants of functions that changed
    are new, its survivors are judged again first, the ones it did not reach are run, and a kill
    stands (for tests that were only added or strengthened since; anything else needs a fresh run)."""
    sc = Score(target)
    work = BUILD / f"py-{target}"
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    resume = resume and (work / "mutants").is_dir()
    if not resume:
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
    spent = work / "seconds"          # wall time of every run in this scratch copy so far
    sc.earlier_seconds = float(spent.read_text()) if resume and spent.exists() else 0.0
    t0 = time.monotonic()
    _py_tree(work, module, target)
    progress(f"{target}: mutmut {'resumed' if resume else 'run'} on {module} (tests: {PY_TESTS[target]})")
    try:
        if resume:
            again = sorted(n for n, st in _py_statuses(work, env).items() if st in ("survived", "no tests"))
            if again:
                progress(f"{target}: judging {len(again)} survivors of the earlier run again")
                _mutmut(target, work, again, env)
        _mutmut(target, work, [], env)
    finally:
        spent.write_text(f"{sc.earlier_seconds + time.monotonic() - t0:.1f}\n")
    statuses = _py_statuses(work, env)
    sc.generated = len(statuses)
    for name in sorted(statuses):
        status = statuses[name]
        if (target, name) in equivalents:
            sc.equivalent += 1
            sc.listed_equivalent += 1
        elif status in ("killed", "timeout", "segfault", "suspicious"):
            sc.killed += 1
        elif status in ("survived", "no tests"):
            sc.survived += 1
            sc.survivors.append(name)
        else:  # skipped / not checked: mutmut could not judge it; counted against the tests
            sc.survived += 1
            sc.survivors.append(f"{name} ({status})")
    diffs = []
    for name in sc.survivors[:400]:
        d = subprocess.run([str(Path(sys.executable).with_name("mutmut")), "show", name.split()[0]], cwd=work,
                           capture_output=True, text=True, env=env)
        diffs.append(f"{name}\n{d.stdout}\n")
    (BUILD / f"{target}.survivors.txt").write_text("".join(diffs))
    return sc   # the scratch copy stays, for MUTATE_RESUME


def main() -> int:
    # Stopped with SIGTERM (to go on later with MUTATE_RESUME), still record the time spent.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    BUILD.mkdir(parents=True, exist_ok=True)
    wanted = os.environ.get("MUTATE_TARGETS", "").replace(",", " ").split()
    max_mutants = int(os.environ.get("MUTATE_MAX", "0") or 0)
    n_jobs = int(os.environ.get("MUTATE_JOBS", "1") or 1)
    if n_jobs < 1:
        print(f"mutate: MUTATE_JOBS must be at least 1, got {n_jobs}", file=sys.stderr)
        return 2
    ctargets = c_targets()
    known = list(ctargets) + list(PY_TARGETS)
    bad = [t for t in wanted if t not in known]
    if bad:
        print(f"mutate: unknown target {bad[0]!r} in MUTATE_TARGETS (known: {' '.join(known)})", file=sys.stderr)
        return 2
    equivalents = load_equivalents()
    out = TOP / "build" / "mutation.json"
    results: dict[str, dict[str, object]] = json.loads(out.read_text()) if out.exists() and wanted else {}
    for t in (wanted or known):
        t0 = time.monotonic()
        sc = (mutate_c(t, ctargets[t], equivalents, max_mutants, n_jobs) if t in ctargets
              else mutate_py(t, PY_TARGETS[t], equivalents, os.environ.get("MUTATE_RESUME") == "1"))
        d = asdict(sc)
        d["score"] = round(sc.score, 4)
        d["seconds"] = round(time.monotonic() - t0, 1)
        results = json.loads(out.read_text()) if out.exists() and wanted else results  # another run's targets too
        results[t] = d
        out.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
        print(f"mutation.{t}.score {sc.score:.3f} ratio", flush=True)
        progress(f"{t}: killed {sc.killed} survived {sc.survived} equivalent {sc.equivalent} "
                 f"(listed {sc.listed_equivalent}) stillborn {sc.stillborn} redundant {sc.redundant} "
                 f"of {sc.generated}{' (sampled)' if sc.sampled else ''}; survivors: "
                 f"{(BUILD / (t + '.survivors.txt')).relative_to(TOP)}")
    low = [t for t, d in results.items() if float(d["score"]) < 0.85]  # type: ignore[arg-type]
    if low:
        progress(f"below 0.85: {' '.join(low)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
