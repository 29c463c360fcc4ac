"""When and why the plant's true wire tensions leave the band (issue 13 item 2), per rig and seed.

    python tools/tension_breakdown.py record --rig-configs F... --seeds 1-3 --out DIR [--moves K]
    python tools/tension_breakdown.py table DIR... [--into FILE.md --name NAME]

`record` drives the reach_goal move sequence on the lock-step virtual rig (one
drive for reach_goal and follow_trajectory, as a campaign does, so DIR also gets
their reports; `--moves K` drives only the first K counted moves) and
writes DIR/trace_<rig file stem>_<seed>.npz: the plant's per-tick truth (pose,
tensions, unstretched length and drum line speed), the firmware's drive, the set-point the host sent for
each tick (the newest batch covering it) and whether that batch was a hold.

`table` classifies every tick of the counted moves and every wire-tick outside
[0.5 tension.min_n, 1.1 tension.max_n]:
  phase        hold (the controller holds at its goal), take-up pause (a move batch's
               last payout_take_up_ticks of every payout_period_ticks: tension on
               every wire), pay-out stretch (the rest of a move)
  wire         paying out (set-point < 0), reeling in (tension set-point, drum turning
               in), locked (tension set-point, drum still: the tension is whatever the
               geometry puts on it)
  wires paid   how many wires the host was paying out at that tick
and prints one markdown table per question (or writes them between the
`<!-- tension-breakdown:NAME -->` marker lines of FILE.md).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

TOP = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(TOP))
sys.path.insert(0, str(TOP / "tools"))

LOW_SHARE, HIGH_SHARE = 0.5, 1.1      # hil/scenarios/_common.py's band (imported in table())
REEL_M_S = 1e-5                       # drum speed above which a wire counts as reeling in


def _run_both(cfg: Path, seed: int, out: Path) -> int:
    """reach_goal and follow_trajectory on one shared drive; their reports into out; failures."""
    from hil.scenarios import Options, follow_trajectory, reach_goal

    failed = 0
    with reach_goal.shared_drive():
        opts = Options(rig_config=cfg, seed=seed, quick=False, out_dir=out / f"{cfg.stem}_{seed}")
        for name, mod in (("reach_goal", reach_goal), ("follow_trajectory", follow_trajectory)):
            rep = mod.run(opts)
            rep.write(out / f"{name}_{cfg.stem}_{seed}.json")
            failed += not rep.passed
            print(f"{name} {cfg.stem} seed {seed}: {'PASSED' if rep.passed else 'FAILED'}", flush=True)
    return failed


def record(rig_configs: list[Path], seeds: list[int], out: Path, moves: int | None) -> int:
    from hil import virtual_rig
    from hil.plant import _kernel as _k
    from hil.scenarios import _goals, reach_goal
    from host_tools import controller

    out.mkdir(parents=True, exist_ok=True)
    state: dict[str, Any] = {}
    real_apply, real_close, real_update = (virtual_rig.VirtualRig._apply, virtual_rig.VirtualRig.close,
                                           controller.MotionController.update)
    real_seq = _goals.run_sequence

    def apply(self: Any, outp: Any) -> None:           # the drum speeds beside the rig's own trace
        real_apply(self, outp)
        state["unstretched"].append(self.plant._wires[_k.L0].copy())   # drum speed from its change

    def update(self: Any, est: Any, now: int) -> Any:  # every batch the host made, with its mode
        b = real_update(self, est, now)
        if b is not None:
            state["batches"].append((b.start_tick, np.asarray(b.setpoints, dtype=np.float64), b.mode == "hold"))
        return b

    def run_sequence(*a: Any, **kw: Any) -> Any:       # the counted moves' tick ranges
        legs = real_seq(*a, **kw)
        state["legs"] = [(leg.start_tick, leg.end_tick) for leg in legs]
        return legs

    def close(self: Any) -> None:                      # save before the trace goes
        if "path" in state and not state.get("saved"):
            _save(state, self)
            state["saved"] = True
        real_close(self)

    virtual_rig.VirtualRig._apply, virtual_rig.VirtualRig.close = apply, close  # type: ignore[method-assign]
    controller.MotionController.update = update  # type: ignore[method-assign]
    reach_goal.run_sequence = run_sequence  # type: ignore[assignment]
    if moves is not None:
        reach_goal.EULER_K4 = _goals.EULER_K4[:moves + 1]  # type: ignore[misc]
    failed = 0
    try:
        for cfg in rig_configs:
            for seed in seeds:
                state.clear()
                state.update(unstretched=[], batches=[], path=out / f"trace_{cfg.stem}_{seed}.npz")
                failed += _run_both(cfg, seed, out)
    finally:
        virtual_rig.VirtualRig._apply, virtual_rig.VirtualRig.close = real_apply, real_close  # type: ignore[method-assign]
        controller.MotionController.update = real_update  # type: ignore[method-assign]
        reach_goal.run_sequence = real_seq  # type: ignore[assignment]
        reach_goal.EULER_K4 = _goals.EULER_K4  # type: ignore[misc]
    return 1 if failed else 0


def _save(state: dict[str, Any], vrig: Any) -> None:
    tr = vrig.trace.arrays()
    ticks = tr["tick"]
    setpoint = np.full((len(ticks), 5), np.nan)
    hold = np.zeros(len(ticks), dtype=bool)
    first = int(ticks[0]) if len(ticks) else 0
    for start, sp, is_hold in state["batches"]:        # later batches replace the rest of earlier ones
        lo, hi = start - first, start - first + len(sp)
        a, b = max(lo, 0), min(hi, len(ticks))
        if a < b:
            setpoint[a:b] = sp[a - lo:b - lo]
            setpoint[b:] = np.nan                      # nothing beyond this batch is known yet
            hold[a:b] = is_hold
    l0 = np.array(state["unstretched"]).reshape(-1, 5)[:len(ticks)]
    # + reeling in: the drum shortens the wire's unstretched length (m/s over the 10 ms tick)
    speed = np.vstack([np.zeros((min(len(l0), 1), 5)), -np.diff(l0, axis=0) / 0.01])
    np.savez_compressed(state["path"], tick=ticks, pose=tr["pose"], tension=tr["tension"], duty=tr["duty"],
                        direction=tr["direction"], line_speed=speed, unstretched=l0, setpoint=setpoint, hold=hold,
                        legs=np.array(state.get("legs", []), dtype=np.int64).reshape(-1, 2),
                        rig_config=str(vrig.rig_config))


def classify(d: dict[str, np.ndarray], min_n: float, max_n: float, period: int, take_up: int) -> dict[str, Any]:
    """Shares of the counted moves' ticks and out-of-band wire-ticks by phase, wire state and
    number of wires paid out (see the module docstring)."""
    sel = np.zeros(len(d["tick"]), dtype=bool)
    for a, b in d["legs"]:
        sel |= (d["tick"] >= a) & (d["tick"] < b)
    sel &= np.all(np.isfinite(d["setpoint"]), axis=1)
    t, sp, spd = d["tension"][sel], d["setpoint"][sel], d["line_speed"][sel]
    hold, tick = d["hold"][sel], d["tick"][sel]
    low, high = t < LOW_SHARE * min_n, t > HIGH_SHARE * max_n
    pause = ~hold & ((tick % period) >= period - take_up)
    phase = np.where(hold, "hold", np.where(pause, "take-up pause", "pay-out stretch"))
    paying = sp < 0
    wire = np.where(paying, "paying out", np.where(spd > REEL_M_S, "reeling in", "locked"))
    n_paid = paying.sum(axis=1)
    out: dict[str, Any] = {"ticks": int(sel.sum()), "in_band": float(np.mean(~np.any(low | high, axis=1))),
                           "slack": float(np.mean(np.any(t < 50.0, axis=1))), "max_n": float(t.max()),
                           "low_wire_ticks": int(low.sum()), "high_wire_ticks": int(high.sum())}
    for name, mask in (("low", low), ("high", high)):
        rows = np.nonzero(mask)[0]
        total = max(len(rows), 1)
        out[f"{name}_phase"] = {p: float(np.sum(phase[rows] == p) / total)
                                for p in ("pay-out stretch", "take-up pause", "hold")}
        out[f"{name}_wire"] = {w: float(np.sum(wire[mask] == w) / total)
                               for w in ("paying out", "reeling in", "locked")}
        out[f"{name}_paid"] = {k: float(np.sum(n_paid[rows] == k) / total) for k in range(6)}
    # share of ticks of each phase with some wire out of band
    out["phase_ticks"] = {p: int(np.sum(phase == p)) for p in ("pay-out stretch", "take-up pause", "hold")}
    out["phase_out"] = {p: float(np.mean(np.any(low | high, axis=1)[phase == p])) if np.any(phase == p) else None
                        for p in ("pay-out stretch", "take-up pause", "hold")}
    # by time since the last take-up pause ended (move batches only)
    ph = tick % period
    bins = {"0-0.25 s": (0, 25), "0.25-0.75 s": (25, 75), "0.75 s-pause": (75, period - take_up),
            "pause": (period - take_up, period)}
    anyout = np.any(low | high, axis=1)
    out["since_pause"] = {k: float(np.mean(anyout[~hold & (ph >= a) & (ph < b)])) if np.any(~hold & (ph >= a) & (ph < b))
                          else None for k, (a, b) in bins.items()}
    out["paid_ticks"] = {k: int(np.sum(n_paid == k)) for k in range(6)}
    out["paid_out"] = {k: float(np.mean(np.any(low | high, axis=1)[n_paid == k])) if np.any(n_paid == k) else None
                       for k in range(6)}
    return out


class NpzTruth:
    """A recorded trace read through hil.truth's Truth interface, so the per-move figures are
    the scenarios' own (hil.scenarios._common.true_tension_metrics)."""

    label = "recorded virtual-rig trace"

    def __init__(self, d: dict[str, np.ndarray]) -> None:
        self.d = d

    def samples(self, start_tick: int, end_tick: int) -> dict[str, np.ndarray]:
        sel = (self.d["tick"] >= start_tick) & (self.d["tick"] < end_tick)
        return {k: self.d[k][sel] for k in ("tick", "pose", "tension", "duty", "direction")}

    def pose_at(self, tick: int) -> np.ndarray:
        return self.d["pose"][np.nonzero(self.d["tick"] <= tick)[0][-1]]


def per_move(d: dict[str, np.ndarray], rig_config: str) -> list[dict[str, float | None]]:
    from hil.scenarios._common import true_tension_metrics
    truth = NpzTruth(d)
    return [true_tension_metrics(truth, rig_config, int(a), int(b)) for a, b in d["legs"]]


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f} %"


def table(dirs: list[Path]) -> str:
    from host_tools.config import load_rig_config
    from hil.scenarios import _common

    assert (LOW_SHARE, HIGH_SHARE) == (_common.TRUE_BAND_LOW_SHARE, _common.TRUE_BAND_HIGH_SHARE)
    res = []
    for d in dirs:
        for f in sorted(d.glob("trace_*.npz")):
            z = dict(np.load(f, allow_pickle=False))
            path = str(z.pop("rig_config"))
            cfg = load_rig_config(path)
            pl = cfg.planner
            rig, _, seed = f.stem[len("trace_"):].rpartition("_")
            r = classify(z, cfg.tension.min_n, cfg.tension.max_n, pl.payout_period_ticks, pl.payout_take_up_ticks)
            r["moves"] = per_move(z, path)
            res.append((rig, int(seed), cfg.tension.max_n, r))
    res.sort(key=lambda r: (r[0], r[1]))
    phases = ("pay-out stretch", "take-up pause", "hold")
    a = ["| rig, seed | move ticks | in band | some wire < 50 N | max / max_n | ticks with a wire out of band:"
         " pay-out stretch / take-up pause / hold | ... by time since the last pause ended: 0-0.25 s / 0.25-0.75 s"
         " / 0.75 s to the next pause / in the pause |",
         "|---|---|---|---|---|---|---|"]
    b = ["| rig, seed | wire-ticks below the band | ... paying out / reeling in / locked | ... in pay-out stretch"
         " / take-up pause / hold | wire-ticks above the band | ... paying out / reeling in / locked |"
         " ... in pay-out stretch / take-up pause / hold |",
         "|---|---|---|---|---|---|---|"]
    m = ["| rig, seed | moves | in band, worst move / median move | max / max_n, worst move | some wire < 50 N,"
         " worst move / median move | moves meeting the goal (in band >= 0.98, max <= 1.25 max_n) |",
         "|---|---|---|---|---|---|"]
    c = ["| rig, seed | share of move ticks with 0 / 1 / 2 / 3 / 4 wires paid out |"
         " ... of those, share with a wire out of band |", "|---|---|---|"]
    for rig, seed, max_n, r in res:
        name = f"{rig}, {seed}"
        a.append(f"| {name} | {r['ticks']} | {r['in_band']:.2f} | {r['slack']:.2f} | {r['max_n'] / max_n:.2f} | "
                 + " / ".join(_pct(r["phase_out"][p]) for p in phases) + " | "
                 + " / ".join(_pct(v) for v in r["since_pause"].values()) + " |")
        cells = [name]
        for k in ("low", "high"):
            cells += [str(r[f"{k}_wire_ticks"]),
                      " / ".join(_pct(r[f"{k}_wire"][w]) for w in ("paying out", "reeling in", "locked")),
                      " / ".join(_pct(r[f"{k}_phase"][p]) for p in phases)]
        b.append("| " + " | ".join(cells) + " |")
        mv = r["moves"]
        band = [x["true_tension_in_band_fraction"] for x in mv]
        top = [x["true_tension_max_n"] / max_n for x in mv]
        slack = [x["true_slack_fraction"] for x in mv]
        ok = sum(1 for b_, t_ in zip(band, top) if b_ >= 0.98 and t_ <= 1.25)
        m.append(f"| {name} | {len(mv)} | {min(band):.2f} / {float(np.median(band)):.2f} | {max(top):.2f} |"
                 f" {max(slack):.2f} / {float(np.median(slack)):.2f} | {ok} of {len(mv)} |")
        c.append(f"| {name} | " + " / ".join(_pct(r["paid_ticks"][k] / max(r["ticks"], 1)) for k in range(5))
                 + " | " + " / ".join(_pct(r["paid_out"][k]) for k in range(5)) + " |")
    return "\n\n".join("\n".join(x) for x in (m, a, b, c))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="drive reach_goal per rig and seed and keep the per-tick trace")
    r.add_argument("--rig-configs", nargs="+", type=Path, required=True)
    r.add_argument("--seeds", default="1", help="e.g. 1-3 or 1,4")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--moves", type=int, default=None, help="only the first K counted moves")
    t = sub.add_parser("table", help="the breakdown tables from DIR.../trace_*.npz")
    t.add_argument("dirs", nargs="+", type=Path)
    t.add_argument("--into", type=Path)
    t.add_argument("--name", default="before")
    args = ap.parse_args(argv)
    from hil.campaign import CampaignError, parse_seeds
    if args.cmd == "record":
        for f in args.rig_configs:
            if not f.is_file():
                print(f"tension_breakdown: --rig-configs: no such file {f}", file=sys.stderr)
                return 2
        try:
            seeds = parse_seeds(args.seeds)
        except CampaignError as exc:
            print(f"tension_breakdown: {exc}", file=sys.stderr)
            return 2
        return record(args.rig_configs, seeds, args.out, args.moves)
    text = table(args.dirs)
    if args.into is None:
        print(text)
        return 0
    doc = args.into.read_text()
    begin, end = f"<!-- tension-breakdown:{args.name} -->", f"<!-- /tension-breakdown:{args.name} -->"
    if doc.count(begin) != 1 or doc.count(end) != 1:
        print(f"tension_breakdown: {args.into}: needs one '{begin}' and one '{end}' line", file=sys.stderr)
        return 2
    head, rest = doc.split(begin, 1)
    args.into.write_text(f"{head}{begin}\n{text}\n{end}{rest.split(end, 1)[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
