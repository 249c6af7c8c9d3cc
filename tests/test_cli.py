"""The `hypoid` command (the README's main job)."""
import json

from hypoidlib import cli


def test_example_writes_results_and_prints_both_unit_systems(tmp_path, capsys):
    assert cli.main(["example", "--out", str(tmp_path), "--no-sweep"]) == 0
    out = capsys.readouterr().out
    assert "equivalent mass m_eq" in out and "fold" in out and "rpm" in out and "W max N" in out
    for name in ("frequency_response.csv", "frequency_response.json",
                 "frequency_response.png", "excitation.png"):
        assert (tmp_path / f"seed_hypoid_{name}").stat().st_size > 0
    doc = json.loads((tmp_path / "seed_hypoid_frequency_response.json").read_text())
    folds = [p for p in doc["special_points"] if p["kind"] == "fold"]
    assert len(folds) == 2 and all("pinion_rpm" in p and "mesh_force_max_n" in p for p in folds)


def test_bad_parameters_give_a_clear_error(tmp_path, capsys):
    assert cli.main(["response", "--zeta", "-0.1", "--out", str(tmp_path), "--no-sweep"]) == 2
    assert "zeta" in capsys.readouterr().err
