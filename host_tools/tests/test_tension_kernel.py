"""The compiled tension distribution (host_tools.tension_kernel) against its reference, tension.py."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from host_tools import tension, tension_kernel
from host_tools.config import RigConfig
from host_tools.kinematics import required_wrench, structure_matrix

FIELDS = ("tensions", "feasible", "residual", "singular")


def _same(a: np.ndarray, w: np.ndarray, lo: float, hi: float) -> int:
    """Asserts both solvers give the same solution, field by field and bit for bit (NaN where the
    reference has NaN); returns how many rows were feasible."""
    ref = tension.distribute_tensions(a, w, lo, hi)
    got = tension_kernel.distribute_tensions(a, w, lo, hi)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f)
    return int(ref.feasible.sum())


@pytest.mark.parametrize("which", ["rig", "mockup", "wide_wall"])
def test_same_solutions_as_the_reference_over_the_workspace(which: str, request: pytest.FixtureRequest) -> None:
    # Invariant: the planner's compiled solver is the reference algorithm: on random poses and
    # accelerations over each rig's wall (feasible and infeasible rows alike, tight and wide
    # limits) every field equals tension.distribute_tensions' exactly, so switching solvers
    # changes no planned tension and no lock-step figure.
    cfg: RigConfig = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    n = 4000
    poses = np.column_stack([rng.uniform(0.05, 0.95, n) * cfg.wall.width_m, rng.uniform(0.05, 0.95, n)
                             * cfg.wall.height_m, rng.uniform(-0.15, 0.15, n)])
    a, w = structure_matrix(cfg, poses), required_wrench(cfg, rng.normal(0.0, 0.2, (n, 3)))
    feasible = _same(a, w, cfg.tension.min_n, cfg.tension.max_n) + _same(a, w, 100.0, 5000.0)
    assert 0 < feasible < 2 * n                     # both kinds of row were exercised


def test_same_solutions_along_a_planned_path(rig: RigConfig) -> None:
    # Invariant: on the dense, nearly repeating rows a re-plan solves (100 points 10 ms apart),
    # where ties between candidates are likeliest, the choice is the reference's.
    t = np.linspace(0.0, 1.0, 300)
    poses = np.column_stack([1.2 + 0.8 * t, 1.8 + 0.5 * t, 0.05 * np.sin(6 * t)])
    acc = np.column_stack([0.005 * np.cos(9 * t), -0.004 * np.ones_like(t), 0.01 * t])
    assert _same(structure_matrix(rig, poses), required_wrench(rig, acc), rig.tension.min_n,
                 rig.tension.max_n) > 150


def test_singular_and_degenerate_rows_as_the_reference() -> None:
    # Invariant: a singular A (parallel wires, a zero row), a zero wrench and a wrench with a NaN
    # come back as the reference has them (singular flag, infeasible, NaN tensions), without warnings.
    a_sing = np.zeros((3, 5))
    a_sing[0] = 1.0
    a_sing[1] = [0.0, 1.0, 0.0, 1.0, 0.0]
    a_ok = np.array([[1.0, -1.0, 0.5, -0.5, 0.0], [0.3, 0.4, 0.9, 0.8, 1.0], [0.2, -0.2, 0.1, -0.3, 0.05]])
    a = np.stack([a_sing, a_ok, a_ok, a_ok])
    w = np.array([[0.0, 2600.0, 0.0], [0.0, 0.0, 0.0], [0.0, np.nan, 0.0], [0.0, 2600.0, 10.0]])
    with np.errstate(all="raise"):
        tension_kernel.distribute_tensions(a[:1], w[:1], 500.0, 3000.0)
    _same(a, w, 500.0, 3000.0)


def test_bad_limits_and_shapes_are_refused_as_by_the_reference(rig: RigConfig) -> None:
    # Invariant: the compiled solver refuses what the reference refuses, with its message.
    a = structure_matrix(rig, np.array([[1.6, 2.0, 0.0]]))
    w = required_wrench(rig, np.zeros((1, 3)))
    for lo, hi in ((600.0, 500.0), (-1.0, 500.0), (0.0, np.inf)):
        with pytest.raises(ValueError, match="0 <= t_min < t_max"):
            tension_kernel.distribute_tensions(a, w, lo, hi)
    with pytest.raises(ValueError, match="need A"):
        tension_kernel.distribute_tensions(a[:, :2], w, 500.0, 3000.0)


def test_the_kernel_is_compiled_when_imported_not_at_its_first_call() -> None:
    # Invariant: importing the module leaves the kernel compiled (or loaded from numba's cache),
    # so the planner's first call in a real-time stream is not a 0.5-7 s compile that makes its
    # batch late and refused (test_bench_path's streaming over TCP). A fresh process: this one's
    # earlier calls would hide a lazy compile.
    code = ("from host_tools import tension_kernel as k; d = k._rows; print(len(d.signatures)); "
            "import numpy as np; k.distribute_tensions(np.eye(3, 5), np.ones(3), 1.0, 9.0); print(len(d.signatures))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True,
                         cwd=Path(tension_kernel.__file__).parent.parent)
    assert out.stdout.split() == ["1", "1"], out.stdout + out.stderr
