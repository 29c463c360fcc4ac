"""Workspace analysis: the maximum wire tension the frame needs over the wall (report
Figure 7.3) and the statically feasible region, at rotation 0 and with the rotation free
inside the tolerance, for the rig's anchor layout and for one with the centre anchor raised.
"""
from __future__ import annotations

import csv
import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .config import RigConfig, WireConfig
from .planner import best_rotation, solve_points

F64 = NDArray[np.float64]

INNER_INSET_M = 0.5   # the "inner wall grid": 0.5 m in from the anchors' rectangle ...
INNER_STEP_M = 0.25   # ... every 0.25 m (10 x 13 points on the 3.35 x 4 m wall)


def inner_grid(rig: RigConfig, inset_m: float = INNER_INSET_M, step_m: float = INNER_STEP_M
               ) -> tuple[F64, F64]:
    """Grid axes xs, ys (m) inset from the wall edges."""
    xs = np.arange(inset_m, rig.wall.width_m - inset_m + 1e-9, step_m)
    ys = np.arange(inset_m, rig.wall.height_m - inset_m + 1e-9, step_m)
    return xs, ys


@dataclass(frozen=True)
class TensionMap:
    """Peak required tension per grid point (NaN = infeasible), rows y, columns x."""
    xs: F64
    ys: F64
    peak_rot0_n: F64        # (ny, nx) at rotation 0
    peak_free_n: F64        # (ny, nx) at the best rotation inside the tolerance
    best_rotation_rad: F64  # (ny, nx) that rotation (NaN = none)

    @property
    def coverage_rot0(self) -> float:
        return float(np.mean(np.isfinite(self.peak_rot0_n)))

    @property
    def coverage_free(self) -> float:
        return float(np.mean(np.isfinite(self.peak_free_n)))


def tension_map(rig: RigConfig, xs: F64, ys: F64) -> TensionMap:
    """Static (gravity only) tension map over the grid xs x ys."""
    gx, gy = np.meshgrid(xs, ys)
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    rot0 = solve_points(rig, np.column_stack([xy, np.zeros(len(xy))])).max_tension
    rot, peak = best_rotation(rig, xy)
    shape = gx.shape
    fin = lambda v: np.where(np.isfinite(v), v, np.nan).reshape(shape)  # noqa: E731
    return TensionMap(xs, ys, fin(rot0), fin(peak), rot.reshape(shape))


def raised_centre_anchor(rig: RigConfig, raise_m: float = 0.5, wire: str = "M2") -> RigConfig:
    """The same rig with one anchor (default the top centre) moved up by raise_m (the report's
    alternative layout)."""
    i = rig.wire_index(wire)
    wires = list(rig.wires)
    a = wires[i].anchor_m
    wires[i] = WireConfig(wires[i].name, (a[0], a[1] + raise_m, a[2]), wires[i].attachment_m)
    anchors = rig.anchors.copy()
    anchors[i, 1] += raise_m
    return dataclasses.replace(rig, name=f"{rig.name}, {wire} raised {raise_m} m",
                               wires=tuple(wires), anchors=anchors)


def layouts(rig: RigConfig) -> list[tuple[str, RigConfig]]:
    return [("anchors as configured", rig), ("centre anchor raised 0.5 m", raised_centre_anchor(rig))]


def plot_maps(maps: list[tuple[str, RigConfig, TensionMap]], out: Path) -> None:
    """One PNG: per layout, peak tension at rotation 0 and with the rotation free."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(maps), 2, figsize=(11, 5.2 * len(maps)), squeeze=False,
                             constrained_layout=True)
    lo, hi = maps[0][1].tension.min_n, maps[0][1].tension.max_n
    image = None
    for row, (label, rig, m) in enumerate(maps):
        for col, (data, what, cov) in enumerate(
                [(m.peak_rot0_n, "rotation 0", m.coverage_rot0),
                 (m.peak_free_n, f"rotation free within +-{rig.frame.rotation_tolerance_deg:g} deg",
                  m.coverage_free)]):
            ax = axes[row, col]
            dx = (m.xs[1] - m.xs[0]) / 2 if m.xs.size > 1 else 0.05
            dy = (m.ys[1] - m.ys[0]) / 2 if m.ys.size > 1 else 0.05
            image = ax.imshow(data, origin="lower", cmap="viridis", vmin=lo, vmax=hi,
                              extent=(m.xs[0] - dx, m.xs[-1] + dx, m.ys[0] - dy, m.ys[-1] + dy))
            ax.set_facecolor("white")
            ax.plot(rig.anchors[:, 0], rig.anchors[:, 1], "r^", ms=9, label="anchors")
            ax.set_xlim(-0.1, rig.wall.width_m + 0.1)
            ax.set_ylim(-0.1, max(rig.wall.height_m, rig.anchors[:, 1].max()) + 0.1)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_title(f"{label}\n{what}: {100 * cov:.0f} % of the grid feasible", fontsize=10)
    assert image is not None
    fig.colorbar(image, ax=axes, shrink=0.6, label="highest wire tension needed (N); white: infeasible")
    fig.suptitle(f"{maps[0][1].name}: static tension, limits {lo:.0f}-{hi:.0f} N")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def write_data(maps: list[tuple[str, RigConfig, TensionMap]], out: Path) -> None:
    """Map data as .npz (arrays per layout) or .csv (one row per point and layout)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".npz":
        arrays: dict[str, F64] = {}
        for i, (_, _, m) in enumerate(maps):
            for k in ("xs", "ys", "peak_rot0_n", "peak_free_n", "best_rotation_rad"):
                arrays[f"layout{i}_{k}"] = getattr(m, k)
        np.savez_compressed(out, **arrays)  # type: ignore[arg-type]
    elif out.suffix == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["layout", "x_m", "y_m", "peak_rot0_n", "peak_free_n", "best_rotation_deg"])
        for label, _, m in maps:
            for iy, y in enumerate(m.ys):
                for ix, x in enumerate(m.xs):
                    w.writerow([label, f"{x:.3f}", f"{y:.3f}", f"{m.peak_rot0_n[iy, ix]:.1f}",
                                f"{m.peak_free_n[iy, ix]:.1f}",
                                f"{np.degrees(m.best_rotation_rad[iy, ix]):.2f}"])
        out.write_text(buf.getvalue())
    else:
        raise ValueError(f"data file must end in .npz or .csv, got {out.name}")
