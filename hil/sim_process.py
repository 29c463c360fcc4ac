"""Builds, starts and steps the `sim` firmware program (src/sim, docs/sim.md).

The sim program is the motor-controller firmware (and the IMU-node role) built
for the host. It exposes the real link on a pty or a loopback TCP port and gets
its hardware readings from a plant process over the STEP INTERFACE: fixed-size
little-endian records on a Unix-domain stream socket that the plant side (this
module) listens on and the sim connects to.

    plant -> sim  STEP  56 bytes: u32 magic "STEP", u32 seq, u16 adc_raw[5], u16 flags (0),
                                  f32 accel_g[3][3]
    sim -> plant  OUTP  32 bytes: u32 magic "OUTP", u32 seq (echo), u32 tick, u8 duty[5],
                                  u8 dir[5], u8 state, u8 pad, u32 fault_flags, u32 pad2

Lock-step: one tick per STEP record, answered by the OUTP record of the same
seq. Real time: the sim ticks at 100 Hz from CLOCK_MONOTONIC using the latest
STEP record and sends an OUTP record every tick.

`python -m hil.sim_process bench` prints the sim's figures as `name value unit` lines.
"""
from __future__ import annotations

import argparse
import fcntl
import math
import os
import re
import select
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import numpy.typing as npt

from host_tools.session import TICK_US   # the controller's tick, us (device timestamps are us)

TOP = Path(__file__).resolve().parent.parent
MOTORS = 5
IMUS = 3
ADC_MAX = 4095
STEP_MAGIC = 0x50455453  # "STEP"
OUTP_MAGIC = 0x5054554F  # "OUTP"
STEP = struct.Struct("<II5HH9f")
OUTP = struct.Struct("<III5s5sBBII")
assert STEP.size == 56 and OUTP.size == 32, "record sizes are part of the interface (docs/sim.md)"
TICK_S = TICK_US / 1e6
OUTP_TIMEOUT_S = 5.0                  # a sim that does not answer a STEP record within this is stuck
# What the sim prints on stderr: `SIM STATS mode=... ticks=N late_p50_us=.. late_p99_us=.. late_max_us=..`.
STATS_LINE = re.compile(r"^SIM STATS (.*)$")


def resistive_adc(out: "Outputs", k_pwm_a_per_step: float = 0.2606, sensitivity_v_per_a: float = 0.040,
                  supply_v: float = 3.3) -> npt.NDArray[np.int64]:
    """The simplest plant the firmware can close its loops on: current = duty x K_PWM in the drive
    direction, read by an ideal 12-bit ADC through the 40 mV/A Hall sensor. For the sim's own tests
    and benchmark only; the virtual rig's plant is hil/plant (deliberately independent, with mismatch)."""
    amps = out.duty.astype(np.float64) * k_pwm_a_per_step * np.where(out.dir == 1, 1.0, -1.0)
    volts = supply_v / 2 + sensitivity_v_per_a * amps
    return np.clip(np.round(volts / supply_v * ADC_MAX), 0, ADC_MAX).astype(np.int64)


class SimError(RuntimeError):
    """The sim program could not be built or started, or broke the step interface."""


@dataclass(frozen=True)
class Outputs:
    """One OUTP record: what the firmware drives after one tick."""

    seq: int
    tick: int
    duty: npt.NDArray[np.uint8]  # 0..254 per motor (read-only: a view of the record)
    dir: npt.NDArray[np.uint8]  # 1 = reel in / forward, 0 = reverse / pay out (read-only)
    state: int  # mc_core's state code
    fault_flags: int  # mc_core's fault bits


def encode_step(seq: int, adc_raw: Sequence[int] | npt.NDArray[np.integer],
                accel_g: Sequence[Sequence[float]] | npt.NDArray[np.floating]) -> bytes:
    """Packs a STEP record; raises ValueError on a reading the ADC cannot produce or a bad accel array."""
    # Checked on Python lists: numpy's any/all cost more than the rest of a lock-step tick's packing.
    adc = np.asarray(adc_raw).tolist()
    acc = np.asarray(accel_g, dtype=np.float32)
    if not isinstance(adc, list) or len(adc) != MOTORS or min(adc) < 0 or max(adc) > ADC_MAX:
        raise ValueError(f"adc_raw must be {MOTORS} counts in 0..{ADC_MAX}, got {adc_raw!r}")
    flat = acc.reshape(-1).tolist()
    # float32 values: their sum is finite exactly when each is (no overflow below 9 x 3.4e38).
    if acc.shape != (IMUS, 3) or not math.isfinite(sum(flat)):
        raise ValueError(f"accel_g must be {IMUS}x3 finite values in g, got shape {acc.shape}")
    return STEP.pack(STEP_MAGIC, seq & 0xFFFFFFFF, *map(int, adc), 0, *flat)


def decode_outp(buf: bytes) -> Outputs:
    """Unpacks an OUTP record; raises SimError on a wrong size or magic."""
    if len(buf) != OUTP.size:
        raise SimError(f"OUTP record must be {OUTP.size} bytes, got {len(buf)}")
    magic, seq, tick, duty, dirs, state, _pad, faults, _pad2 = OUTP.unpack(buf)
    if magic != OUTP_MAGIC:
        raise SimError(f"bad OUTP magic 0x{magic:08x}")
    return Outputs(seq, tick, np.frombuffer(duty, np.uint8), np.frombuffer(dirs, np.uint8), state, faults)


def _build_dir() -> Path:
    return Path(os.environ.get("PLATFORMIO_BUILD_DIR", TOP / ".pio" / "build"))


def program_path() -> Path:
    """Where `pio run -e sim` puts the sim program (honours PLATFORMIO_BUILD_DIR)."""
    return _build_dir() / "sim" / "program"


def library_path() -> Path:
    """Where `pio run -e sim_lib` puts the sim as a shared library (SimLibrary)."""
    return _build_dir() / "sim_lib" / "libsim.so"


def _newest_source_mtime() -> float:
    files = [TOP / "platformio.ini", TOP / "tools" / "platformio" / "shared_library.py", *TOP.glob("src/sim/*"),
             *TOP.glob("lib/*/src/*")]
    return max(f.stat().st_mtime for f in files if f.is_file())


def build_program(env_name: str = "sim") -> Path:
    """Runs `pio run -e sim` (or `-e sim_lib`: the library) if its output is missing or older than
    its sources; returns its path.

    A lock file keeps parallel test processes from building at the same time.
    """
    prog = library_path() if env_name == "sim_lib" else program_path()
    prog.parent.mkdir(parents=True, exist_ok=True)
    with open(prog.parent / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if prog.exists() and prog.stat().st_mtime >= _newest_source_mtime():
            return prog
        env = dict(os.environ, PLATFORMIO_SETTING_ENABLE_TELEMETRY="no",
                   PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL="3650")
        proc = subprocess.run([sys.executable, "-m", "platformio", "run", "-e", env_name], cwd=TOP, env=env,
                              capture_output=True, text=True)
        if proc.returncode != 0 or not prog.exists():
            raise SimError(f"`pio run -e {env_name}` failed:\n" + (proc.stdout + proc.stderr)[-4000:])
        return prog


class SimProcess:
    """A running sim program and the plant end of its step interface.

    >>> with SimProcess(mode="lockstep") as sim:
    ...     out = sim.step(adc_raw=[2048] * 5, accel_g=[[0, -1, 0]] * 3)
    ...     sim.link_address   # 'serial:/dev/pts/N' or 'tcp:127.0.0.1:PORT'
    """

    def __init__(self, mode: str = "lockstep", link: str = "pty", imu_hz: float = 10.0,
                 extra_args: Sequence[str] = (), start_timeout_s: float = 10.0) -> None:
        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
        self.mode = mode
        self._tmp = tempfile.TemporaryDirectory(prefix="wallbot-sim-")
        self.step_path = os.path.join(self._tmp.name, "step.sock")
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._listener.bind(self.step_path)
        self._listener.listen(1)
        self._seq = 0
        self._rx = b""
        self.stderr_lines: list[str] = []
        args = [str(build_program()), "--step", self.step_path, "--mode", mode, "--link", link,
                "--imu-hz", f"{imu_hz:g}", *extra_args]
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self._stderr_thread = threading.Thread(target=self._pump_stderr, daemon=True)
        self._stderr_thread.start()
        try:
            self.link_address = self._read_link_line(start_timeout_s)
            self._listener.settimeout(start_timeout_s)
            self.sock, _ = self._listener.accept()
        except BaseException:
            self.close()
            raise
        self.sock.setblocking(True)
        # The lock-step wait for an OUTP record is one blocking recv with the kernel's timeout
        # (no select per tick); other timeouts wait in select.
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                             struct.pack("ll", int(OUTP_TIMEOUT_S), int(OUTP_TIMEOUT_S % 1 * 1e6)))

    def _pump_stderr(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.stderr_lines.append(line.rstrip("\n"))

    def _read_link_line(self, timeout_s: float) -> str:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        line = self.proc.stdout.readline().strip() if ready else ""
        m = re.fullmatch(r"LINK (PTY|TCP) (\S+)", line)
        if not m:
            time.sleep(0.1)
            raise SimError(f"sim did not announce its link (got {line!r}); stderr: {self.stderr_lines[-10:]}")
        return ("serial:" if m.group(1) == "PTY" else "tcp:") + m.group(2)

    # ---- step interface -------------------------------------------------------------------
    def send_step(self, adc_raw: Sequence[int] | npt.NDArray[np.integer],
                  accel_g: Sequence[Sequence[float]] | npt.NDArray[np.floating]) -> int:
        """Sends one STEP record; returns its seq."""
        seq = self._seq
        self.sock.sendall(encode_step(seq, adc_raw, accel_g))
        self._seq += 1
        return seq

    def recv_outputs(self, timeout_s: float | None = OUTP_TIMEOUT_S) -> Outputs:
        """Waits for the next OUTP record; raises SimError on a timeout or a closed socket."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while len(self._rx) < OUTP.size:
            if timeout_s != OUTP_TIMEOUT_S:
                left = None if deadline is None else max(0.0, deadline - time.monotonic())
                if not select.select([self.sock], [], [], left)[0]:
                    raise SimError(f"no OUTP record within {timeout_s} s; stderr: {self.stderr_lines[-10:]}")
            try:
                chunk = self.sock.recv(65536)      # readable, or blocks for up to SO_RCVTIMEO
            except BlockingIOError:
                raise SimError(f"no OUTP record within {timeout_s} s; stderr: {self.stderr_lines[-10:]}") from None
            if not chunk:
                raise SimError(f"sim closed the step socket; stderr: {self.stderr_lines[-10:]}")
            self._rx += chunk
        rec, self._rx = self._rx[:OUTP.size], self._rx[OUTP.size:]
        return decode_outp(rec)

    def step(self, adc_raw: Sequence[int] | npt.NDArray[np.integer],
             accel_g: Sequence[Sequence[float]] | npt.NDArray[np.floating]) -> Outputs:
        """Lock-step: sends one STEP record and returns the OUTP record that answers it."""
        seq = self.send_step(adc_raw, accel_g)
        out = self.recv_outputs()
        if out.seq != seq & 0xFFFFFFFF:
            raise SimError(f"OUTP answers seq {out.seq}, expected {seq}")
        return out

    # ---- life cycle -----------------------------------------------------------------------
    def stats(self) -> dict[str, str]:
        """The last `SIM STATS key=value ...` line the sim printed on stderr (empty if none yet)."""
        for line in reversed(self.stderr_lines):
            m = STATS_LINE.match(line)
            if m:
                return dict(kv.split("=", 1) for kv in m.group(1).split())
        return {}

    def close(self, timeout_s: float = 5.0) -> int | None:
        """Stops the sim (SIGTERM: it prints its final stats line) and returns its exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._stderr_thread.join(timeout_s)
        for s in (getattr(self, "sock", None), self._listener):
            if s is not None:
                s.close()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._tmp.cleanup()
        return self.proc.returncode

    def __enter__(self) -> "SimProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SimLibrary:
    """The sim firmware as a shared library in this process, lock-step only: the same sources,
    link and step records as SimProcess (`-DSIM_LIBRARY`, src/sim/main.c), stepped by a call
    instead of a socket round trip (two context switches and four syscalls a tick).

    The firmware reads the host's frames before every tick and whenever the host lets it
    (`service`, which the session calls while it waits for an answer in lock-step), so each
    tick sees what SimProcess's lock-step gives it: the same results, bit for bit. Each instance
    loads its own copy of the library, as each board has its own memory (its state is static).
    """

    mode = "lockstep"

    def __init__(self, link: str = "socketpair", imu_hz: float = 10.0, extra_args: Sequence[str] = ()) -> None:
        """link: "socketpair" (a Unix socket pair: what one end writes the other reads at once, no
        kernel thread between, which a pty or loopback TCP has and a loaded machine delays), or
        the program's "pty" / "tcp:PORT"."""
        import ctypes
        import shutil
        self._host_fd: int | None = None
        if link == "socketpair":
            host, sim = socket.socketpair()
            self._host_fd, link = host.detach(), f"fd:{sim.detach()}"   # the library closes its end
        self._tmp = tempfile.TemporaryDirectory(prefix="wallbot-simlib-")
        copy = Path(self._tmp.name) / "libsim.so"
        shutil.copyfile(build_program("sim_lib"), copy)
        lib = ctypes.CDLL(str(copy), mode=os.RTLD_LOCAL)
        lib.sim_lib_open.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p)]
        lib.sim_lib_link_name.restype = ctypes.c_char_p
        lib.sim_lib_step.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
        lib.sim_lib_dropped_tx_bytes.restype = ctypes.c_uint
        self._lib = lib
        self._ctypes = ctypes
        args = ["sim", "--mode", "lockstep", "--link", link, "--imu-hz", f"{imu_hz:g}", *extra_args]
        argv = (ctypes.c_char_p * len(args))(*(a.encode() for a in args))
        rc = lib.sim_lib_open(len(args), argv)
        if rc != 0:
            self._unload()
            if self._host_fd is not None:
                os.close(self._host_fd)
            raise SimError(f"the sim library refused its arguments (status {rc}; the reason is on stderr): {args}")
        name = lib.sim_lib_link_name().decode()
        self.link_address = (f"fd:{self._host_fd}" if self._host_fd is not None
                             else ("serial:" if link == "pty" else "tcp:") + name)
        self._step = lib.sim_lib_step
        self._serve = lib.sim_lib_service
        self._out = ctypes.create_string_buffer(OUTP.size)
        self._seq = 0
        self.stderr_lines: list[str] = []      # the library writes to this process's stderr

    def step(self, adc_raw: Sequence[int] | npt.NDArray[np.integer],
             accel_g: Sequence[Sequence[float]] | npt.NDArray[np.floating]) -> Outputs:
        """One lock-step tick on these readings; the outputs that answer it (as SimProcess.step)."""
        seq = self._seq
        if self._step(encode_step(seq, adc_raw, accel_g), self._out) != 0:
            raise SimError("the sim library refused a STEP record (or is closed)")
        self._seq += 1
        return decode_outp(self._out.raw)

    def service(self) -> None:
        """Lets the firmware read and answer what the host sent, without a tick."""
        self._serve()

    def step_function(self) -> object:
        """sim_lib_step of this copy as a ctypes function of two raw pointers (STEP record in,
        OUTP record out), for a compiled caller (hil.virtual_rig_kernel); the caller counts the
        ticks it runs into `seq` (the next STEP record's sequence number)."""
        ctypes = self._ctypes
        fn = self._lib["sim_lib_step"]             # a function object of its own: its own argtypes
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        fn.restype = ctypes.c_int
        return fn

    @property
    def seq(self) -> int:
        return self._seq

    @seq.setter
    def seq(self, value: int) -> None:
        self._seq = value

    def stats(self) -> dict[str, str]:
        return {"mode": "lockstep-library", "ticks": str(self._seq),
                "dropped_tx_bytes": str(self._lib.sim_lib_dropped_tx_bytes())}

    def _unload(self) -> None:
        import _ctypes
        _ctypes.dlclose(self._lib._handle)
        self._tmp.cleanup()

    def close(self, timeout_s: float = 5.0) -> int | None:
        if getattr(self, "_lib", None) is not None:
            self._lib.sim_lib_close()
            self._unload()
            self._lib = None                   # type: ignore[assignment]
        if self._host_fd is not None:          # the session's transport holds its own copy
            os.close(self._host_fd)
            self._host_fd = None
        return 0

    def __enter__(self) -> "SimLibrary":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---- benchmark: `python -m hil.sim_process bench` ------------------------------------------------
LEVEL_G = [[0.0, 1.0, 0.0]] * IMUS


def bench_lockstep(ticks: int = 20000) -> float:
    """Lock-step speed with the resistive stand-in plant in this process: x real time."""
    with SimProcess(mode="lockstep", extra_args=["--unauthenticated"]) as sim:
        out = sim.step([2048] * MOTORS, LEVEL_G)
        t0 = time.perf_counter()
        for _ in range(ticks):
            out = sim.step(resistive_adc(out), LEVEL_G)
        return ticks * TICK_S / (time.perf_counter() - t0)


def bench_realtime(seconds: float = 10.0) -> tuple[dict[str, str], list[float]]:
    """Real-time run: the sim's SIM STATS (tick lateness) and ping round trips (ms) over its pty."""
    from host_tools.link import Decoder, Encoder, LinkError, MsgType, Ping, open_transport
    rtts: list[float] = []
    args = ["--unauthenticated", "--stats-s", str(seconds), "--rt-priority", "10"]  # SCHED_FIFO where permitted
    with SimProcess(mode="realtime", extra_args=args) as sim:
        link = open_transport(sim.link_address)
        enc, dec = Encoder(first_seq=1), Decoder()
        t_end = time.monotonic() + seconds
        next_ping = 0.0
        while time.monotonic() < t_end:
            sim.send_step([2048] * MOTORS, LEVEL_G)
            sim.recv_outputs()  # one per tick: the plant keeps pace with the sim
            if time.monotonic() >= next_ping:  # 5 Hz heartbeat, timed to its PONG
                next_ping = time.monotonic() + 0.2
                t0 = time.perf_counter()
                link.send_frame(enc.encode(Ping(int(t0 * 1e6))))
                while (frame := link.recv_frame(timeout=0.1)) is not None:
                    try:
                        if dec.decode(frame).msg_type == MsgType.PONG:
                            rtts.append((time.perf_counter() - t0) * 1e3)
                            break
                    except LinkError:
                        pass
        link.close()
    return sim.stats(), rtts


def bench_backlog_drain(ticks: int = 600) -> float:
    """Telemetry of `ticks` lock-step ticks queued while the host does not read, then read whole: ms from the
    first read to the last tick's frame (a sim that flushed only on its 100 ms poll timeout takes ~300 ms)."""
    from host_tools.link import Decoder, LinkError, MsgType, open_transport
    with SimProcess(mode="lockstep", imu_hz=0, extra_args=["--unauthenticated"]) as sim:
        link = open_transport(sim.link_address)
        dec = Decoder()
        last = sim.step([2048] * MOTORS, LEVEL_G)
        for _ in range(ticks):
            last = sim.step([2048] * MOTORS, LEVEL_G)
        t0 = time.perf_counter()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            frame = link.recv_frame(timeout=0.05)
            if frame is None:
                continue
            try:
                f = dec.decode(frame)
                if f.msg_type == MsgType.TELEMETRY and f.message().tick == last.tick:
                    break
            except LinkError:
                continue
        took = (time.perf_counter() - t0) * 1e3
        link.close()
    return took


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hil.sim_process", description=__doc__.split("\n")[0])
    ap.add_argument("command", choices=["bench", "build"])
    ap.add_argument("--seconds", type=float, default=10.0, help="real-time run length (bench)")
    args = ap.parse_args(argv)
    if args.command == "build":
        print(build_program())
        return 0
    print(f"sim.lockstep_realtime_factor {bench_lockstep():.1f} x")
    print(f"sim.backlog_drain_ms {bench_backlog_drain():.1f} ms")
    stats, rtts = bench_realtime(args.seconds)
    for key in ("late_p50_us", "late_p99_us", "late_max_us"):
        print(f"sim.rt_tick_{key[:-3]} {int(stats[key])} us")
    print(f"sim.rt_ticks {int(stats['ticks'])} ticks")
    print(f"sim.ping_rtt_median_ms {float(np.median(rtts)):.3f} ms")
    print(f"sim.ping_rtt_max_ms {max(rtts):.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
