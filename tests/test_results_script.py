"""benchmarks/results.py: its head-to-head table (its verdicts are anima.bars': test_bars.py)."""

import json

import pytest

from _scripts import load_benchmark


@pytest.fixture(scope="module")
def results():
    return load_benchmark("results")


def test_table_prints_mean_spread_and_every_run(results, tmp_path, capsys):
    table = {"steps": 4000000, "seeds": 2, "presets": {"biped": {
        "contact_correlation": {"mean": -0.35, "std": 0.05, "runs": [-0.3, -0.4]},
        "flight_fraction": {"mean": 0.5, "std": 0.1, "runs": [0.4, 0.6]},
        "phase_offset": {"mean": 0.44, "std": 0.0, "runs": [None, 0.44]}}}}
    path = tmp_path / "compare-biped.json"
    path.write_text(json.dumps(table))
    assert results.main(["table", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "| 4,000,000 decisions, 2 seeds | biped |"
    assert "| L/R foot-contact correlation | -0.35 ± 0.05 (-0.30, -0.40) |" in out
    assert "| time with both feet off the ground (fraction) | 0.50 ± 0.1 (0.40, 0.60) |" in out
    # a seed without a value keeps its place, so each run reads against its seed
    assert "| touchdown phase offset (0.5 alternating, 0 together) | 0.44 ± 0 (–, 0.44) |" in out
    assert not any("speed MAE" in line for line in out)  # rows without data are left out
