"""`python -m hil serve` as a subprocess for tests: the bench path, exactly as a user starts it."""
from __future__ import annotations

import contextlib
import os
import secrets
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

TOP = Path(__file__).resolve().parents[2]


@dataclass
class Served:
    address: str
    key_hex: str
    truth: Path
    proc: subprocess.Popen[str]

    def env(self) -> dict[str, str]:
        """The environment a host command needs to reach this bench."""
        return dict(os.environ, WALLBOT_LINK_KEY=self.key_hex, PYTHONPATH=str(TOP))


def children(pid: int) -> list[int]:
    """Direct child processes of pid (Linux /proc)."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            out += [int(c) for c in (task / "children").read_text().split()]
    return out


@contextlib.contextmanager
def served(tmp_path: Path, speed: float = 1.0, link: str = "tcp:127.0.0.1:0", seed: int = 1,
           rig_config: Path | None = None, start_timeout_s: float = 120.0) -> Iterator[Served]:
    """Starts `hil serve` with a fresh key file and a truth log; stops it with SIGTERM on exit.
    (start_timeout_s allows for the first build of the sim program.)"""
    key = secrets.token_hex(32)
    key_file = tmp_path / "link.key"
    key_file.write_text(key + "\n")
    truth = tmp_path / "truth.jsonl"
    cmd = [sys.executable, "-m", "hil", "serve", "--link", link, "--key-file", str(key_file),
           "--speed", f"{speed:g}", "--truth", str(truth), "--seed", str(seed)]
    if rig_config is not None:
        cmd += ["--rig-config", str(rig_config)]
    proc = subprocess.Popen(cmd, cwd=TOP, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(TOP)))
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + start_timeout_s
        line = ""
        while not line and time.monotonic() < deadline and proc.poll() is None:
            if select.select([proc.stdout], [], [], 0.5)[0]:
                line = proc.stdout.readline().strip()
        assert line.startswith("serving "), (line, proc.poll(), proc.stderr.read() if proc.poll() is not None else "")
        yield Served(line.split(" ", 1)[1], key, truth, proc)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for f in (proc.stdout, proc.stderr):
            if f is not None:
                f.close()
