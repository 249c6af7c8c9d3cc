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
    text = out.split("jumps seen by the sweeps")[1].split("\n\n")[0]
    assert "rpm" in text and "→ branch 2" in text and "none" not in text
    # each says why the attractor left ends (the seed's folds and period doublings)
    jumps = [ln for ln in text.splitlines() if ln.strip().startswith("sweep")]
    assert jumps and all("; fold at Ω" in ln or "; period-doubling at Ω" in ln for ln in jumps)


def test_bad_parameters_give_a_clear_error(tmp_path, capsys):
    assert cli.main(["response", "--zeta", "-0.1", "--out", str(tmp_path), "--no-search"]) == 2
    assert "zeta" in capsys.readouterr().err


PAIR = dict(name="test pair", inertia_pinion=5.0e-4, inertia_gear=5.0e-3, radius_pinion=0.02,
            radius_gear=0.06, mesh_stiffness=2.5e8, damping_ratio=0.05, backlash=2.0e-5,
            te=[1.0e-6], stiffness_variation=[0.3], torque_pinion=50.0, teeth_pinion=13,
            teeth_gear=42)


def _toml(d):
    return "\n".join(f"{k} = {json.dumps(v)}" for k, v in d.items()) + "\n"


def test_a_pair_from_a_toml_or_json_file(tmp_path, capsys):
    from hypoidlib import GearPair
    for suffix, text in ((".toml", _toml(PAIR)), (".json", json.dumps(PAIR))):
        f = tmp_path / f"pair{suffix}"
        f.write_text(text)
        assert cli.read_pair(f) == GearPair(**PAIR)
        out_dir = tmp_path / suffix[1:]
        assert cli.main(["response", "--pair", str(f), "--no-search", "--max-period", "1",
                         "--out", str(out_dir)]) == 0
        out = capsys.readouterr().out
        assert "test pair" in out and "rpm" in out
        assert (out_dir / "test_pair_response_diagram.json").exists()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**PAIR, "torque": 5}))
    assert cli.main(["response", "--pair", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hypoid: error:") and "torque" in err and len(err.splitlines()) == 1


def test_presets_by_name_and_argument_errors(tmp_path, capsys):
    assert cli.main(["example", "--preset", "kahraman-singh", "--no-search", "--max-period",
                     "1", "--out", str(tmp_path)]) == 0
    assert "Kahraman & Singh" in capsys.readouterr().out
    import pytest
    with pytest.raises(SystemExit) as e:
        cli.main(["response", "--te"])  # --te needs at least one value
    assert e.value.code == 2
    assert "--te" in capsys.readouterr().err
    assert cli.main(["response", "--omega", "0.5", "12", "--no-search", "--max-period", "1",
                     "--out", str(tmp_path)]) == 0
    assert "warning" in capsys.readouterr().err
    f = tmp_path / "file.txt"
    f.write_text("")
    assert cli.main(["example", "--out", str(f)]) == 2  # checked before any computation
    assert "existing file" in capsys.readouterr().err


def test_every_option_has_help_with_its_default(capsys):
    import pytest
    for cmd in ("example", "response"):
        with pytest.raises(SystemExit):
            cli.main([cmd, "--help"])
        text = capsys.readouterr().out
        assert text.count("(default:") >= 6 and "[N m]" in text and "Ω = ω_mesh/ω_n" in text
