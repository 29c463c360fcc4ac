"""tools/gen_link_params.py: the one parameter table and everything generated from it."""
from __future__ import annotations

import copy
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(TOP / "tools"))
import gen_link_params as gen  # noqa: E402

RAW = tomllib.loads(gen.SOURCE.read_text())


def test_generated_files_are_the_generators_output():
    # Invariant: the C enum and range table, the controller's field map, the Python Param and
    # PARAM_RANGES, RIG_KEYS and both docs tables are exactly what the generator makes of
    # lib/link/params.toml: nobody edited a copy by hand, and an edit of the table was followed by
    # a run of the generator.
    proc = subprocess.run([sys.executable, str(TOP / "tools" / "gen_link_params.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_check_names_a_stale_output(tmp_path, monkeypatch, capsys):
    # Invariant: --check fails, naming the file, when one output differs from the generated text
    # (here a copy with one range edited by hand), and writes nothing.
    outs = gen.outputs(RAW)
    text = outs[TOP / "host_tools" / "link" / "params.py"]
    good, edited = tmp_path / "good.py", tmp_path / "edited.py"
    good.write_text(text)
    edited.write_text(text.replace("Param.KP: (0.0, 10.0)", "Param.KP: (0.0, 11.0)"))
    monkeypatch.setattr(gen, "TOP", tmp_path)
    monkeypatch.setattr(gen, "outputs", lambda raw: {good: text, edited: text})
    assert gen.main(["--check"]) == 1
    err = capsys.readouterr().err
    assert "stale: edited.py" in err and "good.py" not in err
    assert "(0.0, 11.0)" in edited.read_text()


def test_python_table_matches_the_source():
    # Invariant: the codec's ranges and ids are the table's (float32 at the ends, as the C side
    # stores them), retired ids are not parameters, and every rig key names a real rig-file key.
    from host_tools.link.params import PARAM_RANGES, RETIRED_PARAMS, RIG_KEYS, Param
    params, retired = gen.load(RAW)
    assert [(p.name, p.id) for p in params] == [(p.name, p.value) for p in Param]
    for p in params:
        assert PARAM_RANGES[Param[p.name]] == (gen.f32(p.min), gen.f32(p.max))
    assert RETIRED_PARAMS == {r.id: r.name for r in retired}
    assert not set(RETIRED_PARAMS) & {p.value for p in Param}
    rig = tomllib.loads((TOP / "host_tools" / "rigs" / "full_scale.toml").read_text())
    calibration = {"resistance_ohm", "back_emf_v_s_per_rad"}  # [winch_calibration] is optional
    for key, _ in RIG_KEYS.values():
        section, name = key.split(".")
        if section == "winch_calibration":
            assert name[:-3] in calibration and name[-3:] in {f"[{m}]" for m in range(5)}, key
            continue
        assert name in rig[section], key


def _with(mutate) -> dict:
    raw = copy.deepcopy(RAW)
    mutate(raw)
    return raw


@pytest.mark.parametrize("mutate,needle", [
    (lambda r: r["param"][1].__setitem__("id", 1), "id used twice"),
    (lambda r: r["param"][1].__setitem__("name", "KP"), "name used twice"),
    (lambda r: r["retired"][0].__setitem__("id", 9), "id used twice"),
    (lambda r: r["param"][0].__setitem__("min", 20.0), "min 20 > max 10"),
    (lambda r: r["param"][0].__setitem__("store", "double"), "store 'double'"),
    (lambda r: next(p for p in r["param"] if p["name"] == "DUTY_MAX").__setitem__("max", 300.0),
     "does not fit a u8 field"),
    (lambda r: next(p for p in r["param"] if p["name"] == "SLACK_TIME_MS").__setitem__("max", 700000.0),
     "does not fit a ticks_u16 field"),
    (lambda r: r["param"][0].__setitem__("rig_key", "kp"), "is not section.key"),
    (lambda r: r["param"][0].pop("field"), "missing key 'field'"),
    (lambda r: r["param"][0].__setitem__("colour", "red"), "unknown key"),
    (lambda r: r["param"][1].__setitem__("field", "kp"), "field fed twice"),
])
def test_bad_table_is_refused_with_the_entry_named(mutate, needle):
    # Invariant: a table that would generate wrong code (two ids alike, a range that is empty or
    # wraps its integer field, a key the generator does not know) is refused with one line naming
    # what is wrong, before anything is written.
    with pytest.raises(gen.TableError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        gen.outputs(_with(mutate))


def test_reserved_mask_covers_retired_and_unassigned_ids():
    # Invariant: every id between FIRST and LAST that is not a parameter (a retired one or a gap)
    # is in LINK_PARAM_RESERVED_MASK, so the controller answers UNKNOWN_PARAM for it, and no
    # parameter is.
    h = gen.gen_link_h(*gen.load(_with(lambda r: r["param"].append(
        dict(r["param"][0], id=40, name="NEW_ONE", field="new_one")))))
    assert "#define LINK_PARAM_LAST  40u" in h
    line = next(ln for ln in h.splitlines() if ln.startswith("#define LINK_PARAM_RESERVED_MASK"))
    assert all(f"(1ull << {i})" in line for i in (8, 10, 32, 33, 39))
    assert "(1ull << 9)" not in line and "(1ull << 31)" not in line and "(1ull << 40)" not in line


def test_a_per_winch_entry_is_five_parameters():
    # Invariant: per_winch = true stands for one parameter per winch: ids id..id+4, NAME_<m>, field[m],
    # rig key [m], the doc naming its winch; a doc without <m> is refused (five identical rows).
    params, _ = gen.load(RAW)
    r = [p for p in params if p.name.startswith("ARMATURE_R_OHM_")]
    assert [(p.id, p.name, p.field, p.rig_key) for p in r] == [
        (22 + m, f"ARMATURE_R_OHM_{m}", f"armature_r_ohm[{m}]", f"winch_calibration.resistance_ohm[{m}]")
        for m in range(5)]
    assert all(f"winch {m}" in p.doc for m, p in enumerate(r))
    with pytest.raises(gen.TableError, match="per_winch doc"):
        gen.load(_with(lambda raw: next(p for p in raw["param"] if p["name"] == "ARMATURE_R_OHM")
                       .__setitem__("doc", "no winch named")))
