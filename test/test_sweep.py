"""Sweeps: the grid, its CSV and plots, and `tether-deployer sweep` on the command line."""

import csv
import json

import numpy as np
import pytest

from tether_deployer import cli
from tether_deployer.core.config import MissionConfig
from tether_deployer.flight import batch
from tether_deployer.reports.sweep import RESULT_COLUMNS, sweep

VARIES = [("lambda_m", 300.0, 750.0, 3), ("initial_amplitude_deg", 30.0, 50.0, 2)]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def assert_real_png(path):
    import matplotlib.image

    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    assert image[..., :3].std() > 0.05  # not a blank canvas


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    return out, sweep(MissionConfig(), VARIES, out, "reduced")


def test_reduced_sweep_writes_one_row_per_mission(reduced):
    out, summary = reduced
    header, rows = read_csv(out / "sweep.csv")
    assert header == ["lambda_m", "initial_amplitude_deg", *RESULT_COLUMNS]
    assert len(rows) == 6 == summary["missions"]
    # the full factorial, the first key slowest
    assert [(float(r[0]), float(r[1])) for r in rows] == [
        (lam, amp) for lam in (300.0, 525.0, 750.0) for amp in (30.0, 50.0)]
    # the values are the batch integrator's for the same missions
    expected = batch.simulate_batch(MissionConfig(), {
        "lambda_m": [float(r[0]) for r in rows],
        "initial_amplitude_deg": [float(r[1]) for r in rows]})
    assert [r[2] for r in rows] == expected.status.tolist()
    assert sorted(summary["statuses"].items()) == sorted(
        {s: expected.status.tolist().count(s) for s in set(expected.status)}.items())
    released = [i for i, r in enumerate(rows) if r[2] == "released"]
    assert len(released) >= 4
    for i in released:
        assert float(rows[i][3]) == pytest.approx(expected.release_amplitude_deg[i], rel=1e-12)
        assert float(rows[i][3]) >= 74.5  # held at the target, released above it
        assert float(rows[i][5]) == pytest.approx(expected.delta_h_m[i], rel=1e-12)
        assert float(rows[i][6]) < 0.0  # perigee below the ground: re-entry
    for i, r in enumerate(rows):
        assert float(r[7]) == pytest.approx(expected.orbits[i], rel=1e-12)
        if r[2] != "released":
            assert r[3] == r[4] == r[5] == r[6] == ""


def test_reduced_sweep_plots_are_real_images(reduced):
    out, summary = reduced
    assert sorted(summary["plots"]) == sorted(
        str(out / f"sweep_{key}.png") for key in ("lambda_m", "initial_amplitude_deg"))
    for path in summary["plots"]:
        assert_real_png(out / path)


def test_full_model_sweep(tmp_path):
    cfg = MissionConfig(time_limit_orbits=0.3)  # short: the full model is the slow one
    summary = sweep(cfg, [("lambda_m", 500.0, 750.0, 2)], tmp_path, "full")
    header, rows = read_csv(tmp_path / "sweep.csv")
    assert header == ["lambda_m", *RESULT_COLUMNS]
    assert [r[0] for r in rows] == ["500.0", "750.0"]
    assert [r[1] for r in rows] == ["time_limit", "time_limit"]
    assert [float(r[-1]) for r in rows] == pytest.approx([0.3, 0.3], abs=1e-6)
    assert summary["model"] == "full"
    assert_real_png(tmp_path / "sweep_lambda_m.png")


@pytest.mark.parametrize("varies, names", [
    ([("bogus_key", 1.0, 2.0, 2)], "bogus_key"),
    ([("lambda_m", -10.0, 100.0, 3)], "lambda_m"),
    ([("release_after_librations", 0.0, 3.0, 3)], "release_after_librations"),
    ([("lambda_m", 1.0, 2.0, 0)], "lambda_m"),
    ([("lambda_m", 1.0, float("nan"), 2)], "lambda_m"),
    ([("lambda_m", 1.0, 2.0, 2), ("lambda_m", 3.0, 4.0, 2)], "lambda_m"),
    ([("model", 1.0, 2.0, 2)], "model"),
    ([], "vary"),
])
def test_bad_varies_are_refused_naming_the_key(tmp_path, varies, names):
    with pytest.raises(ValueError, match=names):
        sweep(MissionConfig(), varies, tmp_path, "reduced")
    assert not (tmp_path / "sweep.csv").exists()


def test_cli_sweep_writes_the_files(tmp_path, capsys):
    code = cli.main(["sweep", "--config", "config/aslanov2015.yaml", "--vary",
                     "lambda_m=400:700:2", "--vary", "release_after_librations=0:1:2", "--set",
                     "time_limit_orbits=4", "--out", str(tmp_path), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "reduced" and data["missions"] == 4
    header, rows = read_csv(tmp_path / "sweep.csv")
    assert header[:2] == ["lambda_m", "release_after_librations"]
    assert [r[1] for r in rows] == ["0", "1", "0", "1"]
    # armed after one libration: released at the next crossing, long before the hold
    orbits = np.array([float(r[-1]) for r in rows])
    assert orbits[1] < orbits[0] and orbits[3] < orbits[2]
    assert len(data["plots"]) == 2


@pytest.mark.parametrize("vary", ["lambda_m=300:750", "bogus_key=1:2:3", "lambda_m=a:b:2",
                                  "lambda_m=-300:750:3", "initial_amplitude_deg=10:95:3",
                                  "release_after_librations=0:3:3", "lambda_m"])
def test_cli_sweep_bad_vary_gives_one_line_and_status_2(tmp_path, capsys, vary):
    code = cli.main(["sweep", "--vary", vary, "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"--vary {vary!r}" in err
    assert not (tmp_path / "sweep.csv").exists()
