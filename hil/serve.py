"""`python -m hil serve`: the virtual rig as a black-box bench.

    python -m hil serve [--rig-config FILE] [--seed N] [--link tcp:HOST:PORT|pty] [--key-file FILE]
                        [--speed X] [--truth FILE.jsonl]

The sim firmware program and the plant run on their own clock (hil.virtual_rig's
real-time mode, `--speed X` times the wall clock: the firmware's clock and the
plant run that much faster, 10 ms per tick still, and a host cannot tell). The
host reaches it only through the link, exactly as it reaches the boards: an
authenticated link with the key in --key-file (the host holds the same key in
WALLBOT_LINK_KEY), no truth, no lock-step handshakes. When it is ready it prints
one line, `serving ADDRESS` (tcp:127.0.0.1:PORT, the real port when 0 was asked
for; serial:/dev/pts/N for a pty), and runs until SIGINT or SIGTERM.

--truth FILE.jsonl: the plant's truth every 10 ticks (10 Hz of rig time), one
JSON object a line, flushed as written. The first line describes the run
(`{"truth_log": 1, "rig", "seed", "speed", ...}`); every other line is
`{"tick", "t_s", "wall_s", "pose": [x_m, y_m, rotation_rad], "tension_n": [5],
"wire_length_m": [5]}` (tick = the controller tick just run, as telemetry numbers
it; wire length = straight attachment-to-anchor distance). `python -m hil run
--truth FILE` reads it (hil/truth.py).

Exit status: 0 stopped by a signal, 1 the rig failed while serving, 2 bad input.
"""
from __future__ import annotations

import argparse
import ipaddress
import json
import math
import os
import resource
import secrets
import signal
import sys
import tempfile
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

from host_tools.cli import BadInput
from hil.sim_process import TICK_S, SimError

TRUTH_EVERY_TICKS = 10          # 10 Hz of rig time
STATUS_EVERY_S = 30.0           # a status line on stderr this often (wall clock)
BEHIND_WARN_S = 0.5             # warn when the rig falls this far behind its --speed (controller time)
SPEED_RANGE = (0.1, 100.0)      # what the sim program accepts (src/sim/main.c --speed)


def parse_link(text: str) -> str:
    """The sim program's --link value for `pty` or `tcp:HOST:PORT` (HOST on loopback: the sim
    listens on 127.0.0.1 only, never on a real network)."""
    if text == "pty":
        return "pty"
    kind, _, rest = text.partition(":")
    host, _, port = rest.rpartition(":")
    if kind != "tcp" or not host or not port.isdigit() or int(port) > 65535:
        raise BadInput(f"--link {text!r}: use pty or tcp:HOST:PORT (PORT 0..65535, 0 picks a free one)")
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host) == ipaddress.ip_address("127.0.0.1")
    except ValueError:
        loopback = False
    if not loopback:
        raise BadInput(f"--link {text!r}: the virtual rig listens on 127.0.0.1 only (tcp:127.0.0.1:PORT)")
    return f"tcp:{int(port)}"


def read_key_file(path: Path) -> bytes:
    """The link key from a file of hex text (surrounding whitespace ignored)."""
    try:
        text = path.read_text().strip()
    except OSError as exc:
        raise BadInput(f"--key-file {path}: cannot read: {exc.strerror}") from None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise BadInput(f"--key-file {path}: not a hex key") from None
    if not key:
        raise BadInput(f"--key-file {path}: empty")
    return key


class RigMonitor:
    """Runs after every plant tick (in the plant's thread): measures how far the rig is behind its
    --speed schedule and, given a file, writes the truth every TRUTH_EVERY_TICKS ticks."""

    def __init__(self, out: IO[str] | None, speed: float) -> None:
        self.out = out
        self.speed = speed
        self.t0 = time.monotonic()
        self.first: tuple[float, int] | None = None   # (wall, tick) of the first plant tick
        self.max_behind_s = 0.0                       # rig behind its --speed schedule, controller s

    def on_tick(self, vrig: Any) -> None:
        """After each plant tick (vrig: the VirtualRig)."""
        out = vrig.last_outputs
        assert out is not None
        now = time.monotonic()
        if self.first is None:
            self.first = (now, out.tick)
        # Each firmware tick waits for the plant's answer (--wait-plant): a machine that cannot
        # keep up makes the ticks late, so the rig falls behind its schedule: measured here.
        behind = (now - self.first[0]) * self.speed - (out.tick - self.first[1]) * TICK_S
        self.max_behind_s = max(self.max_behind_s, behind)
        if self.out is None or out.tick % TRUTH_EVERY_TICKS:
            return
        plant = vrig.plant
        pose = plant.origin()
        lengths = plant.wire_geometry()[0]
        self.out.write(json.dumps({
            "tick": int(out.tick), "t_s": round(out.tick * TICK_S, 6), "wall_s": round(now - self.t0, 4),
            "pose": [float(pose[0]), float(pose[1]), float(pose[2])],
            "tension_n": [round(float(t), 3) for t in plant.tensions()],
            "wire_length_m": [float(v) for v in lengths]}) + "\n")
        self.out.flush()


def _sim_message(exc: SimError) -> str:
    """The sim program's own complaint (its `sim: ...` stderr line), else the error."""
    lines = [ln for ln in str(exc).split("'") if ln.startswith("sim: ")]
    return lines[-1] if lines else str(exc).splitlines()[0]


def serve(args: argparse.Namespace) -> int:
    from host_tools.config import RigConfigError, load_rig_config
    from hil.plant import PlantConfigError, load_plant_params
    from hil.virtual_rig import VirtualRig, VirtualRigError

    if not (math.isfinite(args.speed) and SPEED_RANGE[0] <= args.speed <= SPEED_RANGE[1]):
        raise BadInput(f"--speed must be {SPEED_RANGE[0]:g}..{SPEED_RANGE[1]:g}"
                       f" (controller s per wall s), got {args.speed}")
    link = parse_link(args.link)
    try:
        cfg = load_rig_config(args.rig_config)
        load_plant_params(args.rig_config, seed=args.seed)
    except (RigConfigError, PlantConfigError) as exc:
        raise BadInput(str(exc)) from None
    key = read_key_file(Path(args.key_file)) if args.key_file else secrets.token_bytes(32)
    truth_file: IO[str] | None = None
    if args.truth:
        try:
            truth_file = open(args.truth, "w", encoding="utf-8")
        except OSError as exc:
            raise BadInput(f"--truth {args.truth}: cannot write: {exc.strerror}") from None
    tmp: tempfile.TemporaryDirectory[str] | None = None
    if not args.key_file:                     # the host needs a way to the fresh key: a private file
        tmp = tempfile.TemporaryDirectory(prefix="wallbot-serve-")
        key_path = Path(tmp.name) / "link.key"
        key_path.write_text(key.hex() + "\n")
        os.chmod(key_path, 0o600)
    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        stop.set()
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    monitor = RigMonitor(truth_file, args.speed)
    t_start = time.monotonic()
    vrig = None
    try:
        if truth_file is not None:
            truth_file.write(json.dumps({
                "truth_log": 1, "rig": cfg.name, "rig_config": str(args.rig_config), "seed": args.seed,
                "speed": args.speed, "tick_s": TICK_S, "every_ticks": TRUTH_EVERY_TICKS,
                "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}) + "\n")
            truth_file.flush()
        try:
            vrig = VirtualRig(args.rig_config, seed=args.seed, mode="realtime", link=link, speed=args.speed,
                              wait_plant=True, key=key, keep_trace=False, on_tick=monitor.on_tick)
        except SimError as exc:
            message = _sim_message(exc)
            if "--link" in message or "key" in message or "listen" in message:
                raise BadInput(message) from None
            raise
        print(f"serving {vrig.link_address}", flush=True)
        if tmp is not None:
            print(f"hil serve: no --key-file: a fresh link key is in {key_path} (removed at stop);"
                  f" the host needs it in WALLBOT_LINK_KEY", file=sys.stderr, flush=True)
        print(f"hil serve: {cfg.name} frame, seed {args.seed}, {args.speed:g}x real time;"
              f" stop with Ctrl-C or SIGTERM", file=sys.stderr, flush=True)
        next_status = time.monotonic() + STATUS_EVERY_S
        while not stop.wait(0.2):
            # Ctrl-C in a terminal reaches the sim too: its end is then a stop, not a failure.
            if vrig.failure is not None and not stop.wait(0.5):
                print(f"hil serve: the virtual rig stopped: {vrig.failure}", file=sys.stderr)
                return 1
            if time.monotonic() >= next_status:
                next_status += STATUS_EVERY_S
                st = vrig.stats()
                print(f"hil serve: tick {vrig.next_tick - 1} ({(vrig.next_tick - 1) * TICK_S:.0f} s of rig time),"
                      f" behind schedule up to {monitor.max_behind_s * 1000:.0f} ms, sim tick late p99 {st.get('late_p99_us', '?')} us, overruns {st.get('overruns', '?')}",
                      file=sys.stderr, flush=True)
                if monitor.max_behind_s > BEHIND_WARN_S:
                    print(f"hil serve: WARNING: this machine keeps the rig up to {monitor.max_behind_s:.1f} s"
                          f" (rig time) behind --speed {args.speed:g}: lower it", file=sys.stderr, flush=True)
        return 0
    except (VirtualRigError, SimError) as exc:
        print(f"hil serve: {exc}".splitlines()[0], file=sys.stderr)
        return 1
    finally:
        if vrig is not None:
            ticks = vrig.next_tick
            vrig.close()
            cpu = sum(getattr(resource.getrusage(who), f) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
                      for f in ("ru_utime", "ru_stime"))
            print(f"hil serve: stopped after {ticks * TICK_S:.1f} s of rig time in {time.monotonic() - t_start:.1f} s"
                  f" wall, {cpu:.1f} s CPU (plant and firmware)", file=sys.stderr, flush=True)
        if truth_file is not None:
            truth_file.close()
        if tmp is not None:
            tmp.cleanup()
        for s, h in old.items():
            signal.signal(s, h)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link", default="tcp:127.0.0.1:0", help="tcp:127.0.0.1:PORT (0: a free port) or pty")
    p.add_argument("--key-file", help="the link key as hex text (default: a fresh key, path on stderr)")
    p.add_argument("--speed", type=float, default=1.0, help="controller seconds per wall second (default 1)")
    p.add_argument("--truth", help="write the plant's truth here, JSONL at 10 Hz of rig time")
