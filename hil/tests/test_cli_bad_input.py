"""Bad input to `python -m hil` and `python -m host_tools`: one line on stderr, exit 2, no traceback.

Each case runs the command as a user does (a subprocess) and checks the line names
what is wrong (the option, the file, the key or the value).
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from hil.tests._serve_helpers import TOP

RIG = TOP / "host_tools" / "rigs" / "full_scale.toml"
KEY = "00112233445566778899aabbccddeeff"


def _rig_with(tmp: Path, name: str, old: str, new: str) -> Path:
    text = RIG.read_text()
    assert old in text
    p = tmp / name
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    tmp = tmp_path_factory.mktemp("bad")
    (tmp / "notkey").write_text("not hex at all\n")
    (tmp / "key").write_text(KEY + "\n")
    (tmp / "truth.jsonl").write_text('{"truth_log": 1, "every_ticks": 10}\n')
    return {"tmp": str(tmp),
            "bad_key_value": str(_rig_with(tmp, "bad1.toml", "min_n = 500.0 ", 'min_n = "lots" ')),
            "bad_plant_value": str(_rig_with(tmp, "bad2.toml", "substeps = 2 ", "substeps = 0 ")),
            "unknown_key": str(_rig_with(tmp, "bad3.toml", "[winch]", "[winch]\nturbo = true"))}


@pytest.fixture(scope="module")
def listener() -> str:
    """A loopback port that accepts connections (and never answers): reachable, not a rig."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    yield f"tcp:127.0.0.1:{s.getsockname()[1]}"
    s.close()


@pytest.fixture(scope="module")
def busy_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    yield s.getsockname()[1]
    s.close()


CASES = [
    # (id, argv with {placeholders}, words the line must hold, key in the environment)
    ("hil unknown scenario", "hil run nosuch --rig sim", ["unknown scenario", "nosuch"], False),
    ("hil unknown address", "hil run streaming --rig bogus:1", ["bad rig address", "bogus:1"], False),
    ("hil unreachable port", "hil run streaming --rig tcp:127.0.0.1:1", ["tcp:127.0.0.1:1", "cannot connect"], True),
    ("hil no key", "hil run streaming --rig tcp:127.0.0.1:1", ["WALLBOT_LINK_KEY"], False),
    ("hil missing rig file", "hil run streaming --rig sim --rig-config {tmp}/none.toml", ["none.toml", "cannot read"], False),
    ("hil invalid rig key", "hil run streaming --rig sim --rig-config {bad_key_value}", ["bad1.toml", "tension.min_n"], False),
    ("hil invalid plant key", "hil run streaming --rig sim --rig-config {bad_plant_value}", ["bad2.toml", "plant.substeps"], False),
    ("hil unknown rig key", "hil run streaming --rig sim --rig-config {unknown_key}", ["bad3.toml", "turbo"], False),
    ("hil negative seed", "hil run streaming --rig sim --seed -1", ["--seed", "-1"], False),
    ("hil seed not a number", "hil run streaming --rig sim --seed x", ["--seed", "'x'"], False),
    ("hil unwritable report", "hil run streaming --rig sim --report /proc/none/r.json", ["--report", "/proc/none/r.json"], False),
    ("hil truth on sim", "hil run streaming --rig sim --truth {tmp}/truth.jsonl", ["--truth", "serve"], False),
    ("hil missing truth", "hil run streaming --rig tcp:127.0.0.1:1 --truth {tmp}/none.jsonl", ["--truth", "none.jsonl"], True),
    ("hil bench seconds 0", "hil bench --seconds 0", ["--seconds", "0"], False),
    ("hil bench seconds negative", "hil bench --seconds -3", ["--seconds", "-3"], False),
    ("hil demo unwritable plot", "hil demo --plot /proc/none/d.png", ["--plot", "/proc/none/d.png"], False),
    ("hil demo negative seed", "hil demo --seed -2", ["--seed", "-2"], False),
    ("serve negative seed", "hil serve --seed -1", ["--seed", "-1"], False),
    ("serve speed 0", "hil serve --speed 0", ["--speed", "0"], False),
    ("serve speed nan", "hil serve --speed nan", ["--speed", "nan"], False),
    ("serve link not loopback", "hil serve --link tcp:10.0.0.1:5000", ["--link", "127.0.0.1"], False),
    ("serve link unknown", "hil serve --link udp:5000", ["--link", "udp:5000"], False),
    ("serve port in use", "hil serve --link tcp:127.0.0.1:{busy_port} --key-file {tmp}/key", ["{busy_port}"], False),
    ("serve missing key file", "hil serve --key-file {tmp}/none.key", ["--key-file", "none.key"], False),
    ("serve key not hex", "hil serve --key-file {tmp}/notkey", ["--key-file", "hex"], False),
    ("serve invalid rig key", "hil serve --rig-config {bad_key_value}", ["bad1.toml", "tension.min_n"], False),
    ("serve invalid plant key", "hil serve --rig-config {bad_plant_value}", ["bad2.toml", "plant.substeps"], False),
    ("serve unwritable truth", "hil serve --truth /proc/none/t.jsonl", ["--truth", "/proc/none/t.jsonl"], False),
    ("host_tools NaN goal", "host_tools plan --from 1.675 2.2 --to nan 2", ["--to", "nan"], False),
    ("host_tools missing option", "host_tools plan --from 1.675 2.2", ["--to"], False),
    ("host_tools missing rig file", "host_tools plan --from 1 2 --to 1 2 --rig-config {tmp}/none.toml", ["none.toml"], False),
    ("host_tools invalid rig key", "host_tools plan --from 1 2 --to 1 2 --rig-config {bad_key_value}", ["bad1.toml", "tension.min_n"], False),
    ("host_tools step 0", "host_tools workspace --out {tmp}/w.png --step 0", ["--step", "0"], False),
    ("host_tools unwritable samples", "host_tools plan --from 1.675 2.2 --to 1.875 2.1 --samples /proc/none/s.csv", ["/proc/none/s.csv"], False),
    ("move NaN goal", "host_tools move --rig {listener} --to nan 2 --start-pose 1.675 2.2 0", ["--to", "nan"], True),
    ("move unreachable port", "host_tools move --rig tcp:127.0.0.1:1 --to 1.8 2.1 --start-pose 1.675 2.2 0", ["tcp:127.0.0.1:1"], True),
    ("move unknown address", "host_tools move --rig bogus:1 --to 1.8 2.1", ["bogus:1"], True),
    ("move no key", "host_tools move --rig {listener} --to 1.8 2.1", ["WALLBOT_LINK_KEY"], False),
    ("calibrate no IMU pose", "host_tools calibrate --rig {listener}", ["--start-pose", "--calibration"], True),
    ("calibrate travel too long", "host_tools calibrate --rig {listener} --start-pose 1.675 2.2 0 --travel 2",
     ["--travel", "2"], True),
    ("calibrate NaN start pose", "host_tools calibrate --rig {listener} --start-pose nan 2.2 0", ["--start-pose", "nan"], True),
    ("calibrate no key", "host_tools calibrate --rig {listener} --start-pose 1.675 2.2 0", ["WALLBOT_LINK_KEY"], False),
    ("move invalid rig key", "host_tools move --rig {listener} --to 1.8 2.1 --rig-config {bad_key_value}", ["bad1.toml", "tension.min_n"], True),
]


@pytest.mark.parametrize("argv, words, with_key", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(argv: str, words: list[str], with_key: bool, files: dict[str, str],
                                          listener: str, busy_port: int) -> None:
    # Invariant: every bad input is refused before anything runs: exit status 2, exactly one
    # line on stderr naming what is wrong, nothing on stdout, never a traceback.
    fill = dict(files, listener=listener, busy_port=busy_port)
    env = {k: v for k, v in os.environ.items() if k != "WALLBOT_LINK_KEY"}
    env["PYTHONPATH"] = str(TOP)
    if with_key:
        env["WALLBOT_LINK_KEY"] = KEY
    proc = subprocess.run([sys.executable, "-m", *argv.format(**fill).split()], cwd=files["tmp"], env=env,
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr and len(lines) == 1, proc.stderr
    assert proc.stdout == "", proc.stdout
    for w in words:
        assert w.format(**fill) in lines[0], (w, lines[0])
