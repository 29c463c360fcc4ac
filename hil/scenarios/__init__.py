"""HIL scenarios: one module per scenario, each `run(Options) -> Report`.

Every scenario runs unchanged on the bench and on the virtual rig; it writes the
JSON report {"scenario", "passed", "cases": [{"name", "passed", "metrics"}]} and,
where a person would rather look, a PNG beside it. docs/scenarios.md says what
each one checks and its pass limits.
"""
from __future__ import annotations

import importlib
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from host_tools.config import DEFAULT_RIG
from host_tools.session import Session
from hil.rig import open_rig
from hil.truth import LogTruth, TraceTruth, Truth
from hil.virtual_rig import VirtualRig

NAMES = ("streaming", "underrun", "link_loss", "bad_frames", "link_attacks", "overcurrent", "stuck_sensor", "wire_break",
         "pose_estimation", "reach_goal", "follow_trajectory")

Metric = float | int | str | bool | None


@dataclass
class Case:
    name: str
    passed: bool
    metrics: dict[str, Metric] = field(default_factory=dict)


@dataclass
class Report:
    scenario: str
    cases: list[Case] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)   # written beside the report, not part of the JSON
    not_checked: list[tuple[str, str]] = field(default_factory=list)  # (check, why it could not be made)

    @property
    def passed(self) -> bool:
        """Every case checked passed (at least one was); a check that could not be made (no
        truth, no fault injection on a bench) is listed in not_checked, neither pass nor fail."""
        return bool(self.cases) and all(c.passed for c in self.cases)

    def skip(self, name: str, why: str) -> None:
        self.not_checked.append((name, why))

    def add(self, name: str, passed: bool, **metrics: Metric) -> Case:
        case = Case(name, bool(passed), {k: _clean(v) for k, v in metrics.items()})
        self.cases.append(case)
        return case

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scenario": self.scenario, "passed": self.passed,
                               "cases": [{"name": c.name, "passed": c.passed, "metrics": c.metrics}
                                         for c in self.cases]}
        if self.not_checked:
            out["not_checked"] = [{"name": n, "why": w} for n, w in self.not_checked]
        return out

    def write(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.as_dict(), indent=2) + "\n")


def _clean(v: Any) -> Metric:
    """JSON-safe metric: numpy scalars to Python, NaN/inf to None."""
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v  # type: ignore[no-any-return]


@dataclass
class Options:
    """How a scenario runs: where (address, rig file, seed), how big (quick for pytest), plots to."""

    address: str = "sim"
    rig_config: Path = DEFAULT_RIG
    seed: int = 1
    quick: bool = False
    out_dir: Path = Path("build/hil")
    truth_log: Path | None = None     # a served rig's --truth log (hil/truth.py); the sim has its own
    extra: dict[str, Any] = field(default_factory=dict)
    progress: Callable[[str], None] | None = None   # progress lines (default: stderr)
    _log: LogTruth | None = field(default=None, repr=False)

    def open_rig(self, **kw: Any) -> tuple[Session, VirtualRig | None]:
        """The session and, on the virtual rig, its handle (hil.rig.open_rig)."""
        return open_rig(self.address, rig_config=self.rig_config, seed=self.seed, **kw)

    def truth(self, rig: Session, vrig: VirtualRig | None) -> Truth | None:
        """Where this rig's truth comes from: the virtual rig's trace, the --truth log (checked
        to follow this controller's ticks), or None (a bench: the scenario reports what it
        measured and says truth was not available)."""
        if vrig is not None:
            return TraceTruth(vrig)
        if self.truth_log is None:
            return None
        if self._log is None:
            self._log = LogTruth(self.truth_log)
        self._log.check_follows(rig.next_tick())
        return self._log

    def say(self, text: str) -> None:
        """A progress line (runs longer than a few seconds say what they are doing)."""
        if self.progress is not None:
            self.progress(text)
        else:
            print(text, file=sys.stderr, flush=True)

    def plot_path(self, scenario: str) -> Path:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        return self.out_dir / f"{scenario}.png"


def scenario(name: str) -> Callable[[Options], Report]:
    """The run function of a scenario by name; KeyError with the list for an unknown one."""
    if name not in NAMES:
        raise KeyError(f"unknown scenario {name!r}; one of: {', '.join(NAMES)}")
    return importlib.import_module(f"hil.scenarios.{name}").run  # type: ignore[no-any-return]


def describe(name: str) -> str:
    """First line of a scenario module's docstring."""
    doc = importlib.import_module(f"hil.scenarios.{name}").__doc__ or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""
