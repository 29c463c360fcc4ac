"""The winch calibration's fits, checks, stall set-points and rig-file writer (host_tools.calibration).

The procedure itself runs against the virtual rig in hil/tests/test_winch_calibration.py,
which compares its results with the plant's truth.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from host_tools import calibration as cal
from host_tools.config import DEFAULT_RIG, RigConfig, RigConfigError, load_rig_config

R_TRUE = np.array([0.20, 0.15, 0.17, 0.16, 0.19])
V0_TRUE = np.array([-0.02, 0.03, 0.0, 0.01, -0.04])
KE_TRUE = np.array([0.011, 0.012, 0.013, 0.014, 0.015])


def _points(currents: list[float], noise: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for k, i in enumerate(currents):
        amps = np.full(5, i) + np.arange(5) * 0.1
        v = R_TRUE * amps + V0_TRUE + (0.0 if noise is None else noise[k])
        out.append((v, amps))
    return out


def test_resistance_fit_recovers_the_line() -> None:
    # Invariant: exact stall points give R and V0 exactly, with zero residual and the current span.
    fit = cal.fit_resistance(_points([16.0, 12.0, 9.0, 6.0, 3.0]))
    assert fit.resistance_ohm == pytest.approx(R_TRUE, rel=1e-12)
    assert fit.offset_v == pytest.approx(V0_TRUE, abs=1e-12)
    assert np.all(fit.residual_v < 1e-12)
    assert fit.current_span_a == pytest.approx(np.full(5, 13.0))


def test_resistance_fit_residual_is_the_rms_about_the_line() -> None:
    # Invariant: the residual is the rms distance of the points from the fitted line (V).
    noise = np.array([0.01, -0.01, 0.01, -0.01])[:, None] * np.ones(5)
    fit = cal.fit_resistance(_points([12.0, 12.0, 4.0, 4.0], noise))
    assert fit.residual_v == pytest.approx(np.full(5, 0.01), rel=1e-9)
    assert fit.resistance_ohm == pytest.approx(R_TRUE, rel=1e-9)


def test_resistance_fit_needs_three_levels() -> None:
    # Invariant: two points always fit a line; the fit refuses to call that a measurement.
    with pytest.raises(cal.CalibrationError, match="at least 3"):
        cal.fit_resistance(_points([10.0, 5.0]))
    cal.fit_resistance(_points([10.0, 7.0, 5.0]))


def _segments(travel_m: list[float], rad_per_m: float) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(KE_TRUE * rad_per_m * t, np.full(5, t)) for t in travel_m]


def test_back_emf_fit_recovers_ke_with_zero_spread(rig: RigConfig) -> None:
    # Invariant: volt-seconds = Ke * drum radians; both senses of travel count.
    k = cal.motor_rad_per_m(rig)
    fit = cal.fit_back_emf(_segments([0.1, -0.12, 0.05], k), k)
    assert fit.back_emf_v_s_per_rad == pytest.approx(KE_TRUE, rel=1e-12)
    assert np.all(fit.spread < 1e-12)
    assert list(fit.equations) == [3] * 5


def test_back_emf_fit_counts_a_move_from_the_travel_threshold_on(rig: RigConfig) -> None:
    # Invariant: a move turning a drum by MIN_DRUM_TRAVEL_M counts; a hair less does not (its
    # few volt-seconds would carry the offset error, not Ke).
    k = cal.motor_rad_per_m(rig)
    edge = cal.MIN_DRUM_TRAVEL_M
    fit = cal.fit_back_emf(_segments([edge, -edge, edge * 0.999], k), k)
    assert list(fit.equations) == [2] * 5
    fit = cal.fit_back_emf(_segments([edge * 0.999], k), k)
    assert list(fit.equations) == [0] * 5 and np.all(np.isnan(fit.back_emf_v_s_per_rad))


def test_back_emf_spread_is_relative_rms_of_the_moves(rig: RigConfig) -> None:
    # Invariant: spread = rms of each move's Ke about the fit / the fit; NaN for one move.
    k = cal.motor_rad_per_m(rig)
    segs = [(KE_TRUE * 1.1 * k * 0.1, np.full(5, 0.1)), (KE_TRUE * 0.9 * k * 0.1, np.full(5, 0.1))]
    fit = cal.fit_back_emf(segs, k)
    assert fit.back_emf_v_s_per_rad == pytest.approx(KE_TRUE)
    assert fit.spread == pytest.approx(np.full(5, 0.1))
    assert np.all(np.isnan(cal.fit_back_emf(segs[:1], k).spread))


def _good(rig: RigConfig) -> tuple[cal.ResistanceFit, cal.BackEmfFit]:
    r = np.full(5, rig.winch.resistance_ohm)
    ke = np.full(5, rig.winch.back_emf_v_s_per_rad)
    return (cal.ResistanceFit(r, np.zeros(5), np.zeros(5), np.full(5, 5.0)),
            cal.BackEmfFit(ke, np.zeros(5), np.full(5, 4, dtype=np.int64)))


def _with(arr: np.ndarray, m: int, value: float) -> np.ndarray:
    out = arr.astype(float).copy() if arr.dtype.kind == "f" else arr.copy()
    out[m] = value
    return out


def test_check_fit_passes_the_told_model(rig: RigConfig) -> None:
    # Invariant: a fit equal to the told model, tight and well spread, is accepted.
    cal.check_fit(rig, *_good(rig))


@pytest.mark.parametrize("what, value, ok, match", [
    ("span", cal.MIN_CURRENT_SPAN_A, True, None), ("span", cal.MIN_CURRENT_SPAN_A * 0.99, False, "spread its current"),
    ("r", cal.RANGE_FACTOR, True, None), ("r", cal.RANGE_FACTOR * 1.001, False, "resistance"),
    ("r", 1 / cal.RANGE_FACTOR, True, None), ("r", 0.999 / cal.RANGE_FACTOR, False, "resistance"),
    ("r", float("nan"), False, "resistance"),
    ("residual", cal.RESISTANCE_RESIDUAL_MAX_V, True, None), ("residual", cal.RESISTANCE_RESIDUAL_MAX_V * 1.01, False, "stand still"),
    ("offset", -cal.OFFSET_MAX_V, True, None), ("offset", -cal.OFFSET_MAX_V * 1.01, False, "zero error"),
    ("equations", cal.MIN_EQUATIONS, True, None), ("equations", cal.MIN_EQUATIONS - 1, False, "move"),
    ("ke", cal.RANGE_FACTOR, True, None), ("ke", cal.RANGE_FACTOR * 1.001, False, "back-EMF"),
    ("ke", 0.999 / cal.RANGE_FACTOR, False, "back-EMF"), ("ke", -1.0, False, "back-EMF"),
    ("spread", cal.BACK_EMF_SPREAD_MAX, True, None), ("spread", cal.BACK_EMF_SPREAD_MAX * 1.01, False, "spread"),
    ("spread", float("nan"), False, "spread"),
])
def test_check_fit_edges(rig: RigConfig, what: str, value: float, ok: bool, match: str | None) -> None:
    # Invariant: each check passes at its limit and fails just beyond it, naming the winch (M3).
    res, emf = _good(rig)
    m = 2
    if what == "span":
        res = replace(res, current_span_a=_with(res.current_span_a, m, value))
    elif what == "r":
        res = replace(res, resistance_ohm=_with(res.resistance_ohm, m, rig.winch.resistance_ohm * value))
    elif what == "residual":
        res = replace(res, residual_v=_with(res.residual_v, m, value))
    elif what == "offset":
        res = replace(res, offset_v=_with(res.offset_v, m, value))
    elif what == "equations":
        emf = replace(emf, equations=_with(emf.equations, m, int(value)))
    elif what == "ke":
        emf = replace(emf, back_emf_v_s_per_rad=_with(emf.back_emf_v_s_per_rad, m,
                                                     rig.winch.back_emf_v_s_per_rad * value))
    else:
        emf = replace(emf, spread=_with(emf.spread, m, value))
    if ok:
        cal.check_fit(rig, res, emf)
    else:
        with pytest.raises(cal.CalibrationError, match=match) as exc:
            cal.check_fit(rig, res, emf)
        assert str(exc.value).startswith("M3:") and "\n" not in str(exc.value)


@pytest.mark.parametrize("name", ["rig", "mockup"])
def test_stall_setpoints_step_down_and_avoid_the_armed_slack_band(name: str, request: pytest.FixtureRequest) -> None:
    # Invariant: after the hold itself no set-point rises above the hold tension (no drum reels
    # in, the frame cannot move), and no armed level's current is within SLACK_MARGIN_A of the
    # slack threshold (the controller would restart that loop at its ceiling).
    rig: RigConfig = request.getfixturevalue(name)
    hold = np.array([1120.0, 717.0, rig.tension.min_n, 1177.0, rig.tension.min_n])
    levels = cal.stall_setpoints(rig, hold)
    assert np.array_equal(levels[0], hold)
    f, w = rig.faults, rig.winch
    for sp in levels[1:]:
        assert np.all(sp <= hold) and np.all(sp > 0)
        armed = sp >= f.slack_force_n
        assert np.all(w.stall_current_a + sp[armed] / w.k_tau_n_per_a >= f.slack_current_a + cal.SLACK_MARGIN_A)
    currents = w.stall_current_a + np.array(levels) / w.k_tau_n_per_a
    assert np.all(currents.max(axis=0) - currents.min(axis=0) >= cal.MIN_CURRENT_SPAN_A)


def test_moving_mean_is_the_filter_window() -> None:
    # Invariant: each sample's mean covers the samples within `window` ticks before it (itself
    # included), as the controller's current filter does; shorter at the start.
    ticks = np.arange(10, dtype=np.int64)
    x = ticks.astype(float)[:, None]
    m = cal.moving_mean(ticks, x, 3)
    assert m[:, 0] == pytest.approx([0, 0.5, 1, 2, 3, 4, 5, 6, 7, 8])
    sparse = np.array([0, 2, 4, 6], dtype=np.int64)        # telemetry every other tick
    assert cal.moving_mean(sparse, sparse.astype(float)[:, None], 3)[:, 0] == pytest.approx([0, 1, 3, 5])


RIG_WITH_COMMENTS = DEFAULT_RIG.read_text()


def test_write_keeps_the_file_and_replaces_the_section(tmp_path: Path) -> None:
    # Invariant: writing adds [winch_calibration] and changes nothing else (comments kept);
    # writing again replaces the values in place, still nothing else.
    path = tmp_path / "rig.toml"
    path.write_text(RIG_WITH_COMMENTS)
    r1, k1 = np.array([0.2, 0.21, 0.22, 0.23, 0.24]), np.array([0.011, 0.012, 0.013, 0.014, 0.0151234567])
    cal.write_winch_calibration(path, r1, k1)
    text = path.read_text()
    assert text.startswith(RIG_WITH_COMMENTS)
    loaded = load_rig_config(path).winch_calibration
    assert loaded.resistance_ohm == pytest.approx(tuple(r1))
    assert loaded.back_emf_v_s_per_rad == pytest.approx(tuple(k1), rel=1e-4)   # 5 significant digits
    r2 = r1 * 0.9
    cal.write_winch_calibration(path, r2, k1)
    again = path.read_text()
    assert again.startswith(RIG_WITH_COMMENTS) and again.count("[winch_calibration]") == 1
    assert load_rig_config(path).winch_calibration.resistance_ohm == pytest.approx(tuple(r2))


def test_write_refuses_values_the_rig_loader_refuses(tmp_path: Path) -> None:
    # Invariant: a result the tools could not load is never written: one line naming the file,
    # the file byte for byte as before, no temporary file left.
    path = tmp_path / "rig.toml"
    path.write_text(RIG_WITH_COMMENTS)
    with pytest.raises(RigConfigError) as exc:
        cal.write_winch_calibration(path, np.array([0.2, 0.2, -0.1, 0.2, 0.2]), np.full(5, 0.012))
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)
    assert path.read_text() == RIG_WITH_COMMENTS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.toml"]
