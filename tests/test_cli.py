"""The `hypoid` command (the README's main job)."""
import json

from hypoidlib import cli


def test_example_writes_results_and_prints_both_unit_systems(tmp_path, capsys):
    assert cli.main(["example", "--out", str(tmp_path), "--max-period", "2"]) == 0
    out = capsys.readouterr().out
    assert "equivalent mass m_eq" in out and "fold" in out and "rpm" in out and "W max N" in out
    assert "period doubling of branch 0" in out and "jumps seen by the sweeps" in out
    for name in ("response_diagram.csv", "response_diagram.json",
                 "response_diagram.png", "excitation.png"):
        assert (tmp_path / f"seed_hypoid_{name}").stat().st_size > 0
    doc = json.loads((tmp_path / "seed_hypoid_response_diagram.json").read_text())
    folds = [p for p in doc["special_points"] if p["kind"] == "fold" and p["branch"] == 0]
    assert len(folds) == 2 and all("pinion_rpm" in p and "mesh_force_max_n" in p for p in folds)
    assert {b["period"] for b in doc["branches"]} == {1, 2}
    # jumps are between distinct attractors, with rpm (no "jumps between Ω = none")
    jumps = out.split("jumps seen by the sweeps")[1]
    assert "rpm" in jumps and "→ branch 2" in jumps and "none" not in jumps


def test_bad_parameters_give_a_clear_error(tmp_path, capsys):
    assert cli.main(["response", "--zeta", "-0.1", "--out", str(tmp_path), "--no-search"]) == 2
    assert "zeta" in capsys.readouterr().err
