"""tether-deployer montecarlo: bad input refused before any work, per-sample seeds (1 worker ==
2 workers == no Dask, any chunking), failures recorded by reason, the summary against its own
Parquet rows, an interrupted run's chunks readable."""

import json
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
import yaml

from tether_deployer import cli
from tether_deployer.core import config
from tether_deployer.core.config import MissionConfig
from tether_deployer.montecarlo import dispersions as disp
from tether_deployer.montecarlo import engine, summary
from tether_deployer.montecarlo.chunk import run_chunk

ROOT = Path(__file__).resolve().parents[1]
DISPERSIONS = ROOT / "config" / "dispersions.yaml"
BASE = MissionConfig(model="reduced").as_dict()


def write(tmp_path, parameters, name="d.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"parameters": parameters}))
    return str(path)


@pytest.mark.parametrize("parameters, message", [
    ({"capsule_mas_kg": {"distribution": "normal", "sigma": 1.0}},
     "parameters.capsule_mas_kg: unknown parameter"),
    ({"capsule_mass_kg": {"distribution": "lognormal", "sigma": 1.0}},
     "parameters.capsule_mass_kg: distribution: unknown 'lognormal'"),
    ({"capsule_mass_kg": {"distribution": "normal", "sigma": -0.1}},
     "parameters.capsule_mass_kg: sigma: must be > 0, got -0.1"),
    ({"capsule_mass_kg": {"distribution": "truncated_normal", "sigma": 0.1, "low": 7.0,
                          "high": 8.0}},
     "parameters.capsule_mass_kg: low, high: the bounds [7.0, 8.0] exclude the mean 6.0"),
    ({"capsule_mass_kg": {"distribution": "normal", "sigma": 0.1, "spread": 2}},
     "parameters.capsule_mass_kg: spread: unknown field for normal"),
    ({"model": {"distribution": "normal", "sigma": 0.1}}, "parameters.model: not a number"),
])
def test_a_bad_dispersions_file_is_refused_by_name_before_any_work(tmp_path, capsys,
                                                                   parameters, message):
    out = tmp_path / "out"
    code = cli.main(["montecarlo", "--dispersions", write(tmp_path, parameters), "--samples",
                     "10", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()  # no work started


def test_a_sample_count_above_the_cap_is_refused(tmp_path, capsys):
    code = cli.main(["montecarlo", "--dispersions", str(DISPERSIONS), "--samples",
                     str(disp.MAX_SAMPLES + 1), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--samples: must be in [1, 10000000]" in err


def test_an_unreachable_scheduler_is_named_in_one_line(tmp_path, capsys):
    code = cli.main(["montecarlo", "--dispersions", str(DISPERSIONS), "--samples", "10",
                     "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "--scheduler tcp://127.0.0.1:9: unreachable" in err
    assert not (tmp_path / "o").exists()  # nothing made before the cluster answers


def test_the_draws_follow_their_distributions_and_depend_on_seed_and_index_only():
    spec = disp.parse({"parameters": {
        "capsule_mass_kg": {"distribution": "normal", "sigma": 0.5},
        "lambda_m": {"distribution": "uniform", "low": 700.0, "high": 800.0},
        "initial_amplitude_deg": {"distribution": "truncated_normal", "sigma": 2.0,
                                  "low": 39.0, "high": 45.0}}}, BASE)
    rows = [disp.draw(spec, 7, i) for i in range(4000)]
    mass = np.array([r["capsule_mass_kg"] for r in rows])
    lam = np.array([r["lambda_m"] for r in rows])
    amp = np.array([r["initial_amplitude_deg"] for r in rows])
    assert abs(mass.mean() - 6.0) < 4 * 0.5 / math.sqrt(4000)
    assert mass.std() == pytest.approx(0.5, rel=0.05)
    assert lam.min() >= 700.0 and lam.max() <= 800.0
    assert abs(lam.mean() - 750.0) < 4 * 100 / math.sqrt(12 * 4000)
    assert amp.min() >= 39.0 and amp.max() <= 45.0
    # truncated normal on [-0.5 sigma, 2.5 sigma]: mean = mu + sigma (phi(a) - phi(b)) / Z
    a, b = -0.5, 2.5
    phi = [math.exp(-x * x / 2) / math.sqrt(2 * math.pi) for x in (a, b)]
    z = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
    assert amp.mean() == pytest.approx(40.0 + 2.0 * (phi[0] - phi[1]) / z, abs=0.1)
    assert disp.draw(spec, 7, 123) == rows[123]
    assert disp.draw(spec, 8, 123) != rows[123]


def test_failed_samples_are_recorded_with_their_reason_and_the_rest_lands():
    spec = disp.parse({"parameters": {
        # below 0.001 kg now and then: refused by the config -> invalid_sample
        "capsule_mass_kg": {"distribution": "normal", "sigma": 6.0},
        # small gains: some never reach the target in the time limit -> no_release
        "lambda_m": {"distribution": "uniform", "low": 0.0, "high": 800.0}}},
        BASE)
    base = dict(BASE, time_limit_orbits=3.0)
    cols = run_chunk(base, spec, 3, 0, 60)
    reasons = set(cols["failure"].tolist())
    assert {"", "invalid_sample", "no_release"} <= reasons, reasons
    bad = cols["failure"] == "invalid_sample"
    assert all(d.startswith("capsule_mass_kg: must be in") for d in cols["failure_detail"][bad])
    assert np.all(cols["capsule_mass_kg"][bad] <= 0.001)
    landed = cols["failure"] == ""
    assert np.all(np.isfinite(cols["landing_latitude_deg"][landed]))
    assert np.all(np.isnan(cols["landing_latitude_deg"][~landed]))
    # no re-entry: a release from a small swing leaves the perigee above 120 km
    drag = disp.parse({"parameters": {"capsule_drag_coefficient": {
        "distribution": "normal", "sigma": 0.01}}}, BASE)
    small = run_chunk(dict(BASE, lambda_m=0.0, target_amplitude_deg=10.0, initial_length_m=5e3,
                           initial_amplitude_deg=10.0), drag, 3, 0, 1)
    assert small["failure"].tolist() == ["no_reentry"]
    assert small["perigee_altitude_m"][0] > 120e3


def rows_of(folder):
    return pq.read_table(str(folder)).sort_by("sample").to_pydict()


def same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), k
        else:
            assert x.tolist() == y.tolist(), k


@pytest.fixture(scope="module")
def two_worker_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mc2")
    args = ["montecarlo", "--config", str(ROOT / "config" / "aslanov2015.yaml"),
            "--dispersions", str(DISPERSIONS), "--samples", "200", "--chunk", "50",
            "--workers", "2", "--seed", "11", "--out", str(out), "--json"]
    return out, args


def test_one_worker_gives_the_rows_of_two_and_of_no_dask(two_worker_run, tmp_path, capsys):
    out2, args = two_worker_run
    assert cli.main(args) == 0
    printed = json.loads(capsys.readouterr().out)
    spec = disp.load(DISPERSIONS, BASE)
    engine.run(MissionConfig().as_dict(), spec, 200, tmp_path, seed=11, workers=1, chunk=50,
               progress=False)
    same(rows_of(out2 / "samples"), rows_of(tmp_path / "samples"))
    # no Dask, the same chunks: the same rows, bit for bit
    dask_rows = rows_of(out2 / "samples")
    plain = engine.run_in_process(MissionConfig().as_dict(), spec, 200, seed=11, chunk=50)
    same(dask_rows, plain.sort_by("sample").to_pydict())
    # other chunks: the same inputs and outcomes; the numbers within 1e-10 (9e-13 measured:
    # the batch integrator's stage sums are BLAS products over the whole batch, rounded by
    # the batch's size, 2e-15 of the release time, grown by the flight to the ground)
    other = summary.numpy_columns(engine.run_in_process(MissionConfig().as_dict(), spec, 200,
                                                        seed=11, chunk=200))
    for k, x in summary.numpy_columns(pq.read_table(str(out2 / "samples")).sort_by(
            "sample")).items():
        if x.dtype.kind == "f":
            assert np.allclose(x, other[k], rtol=1e-10, atol=0.0, equal_nan=True), k
        else:
            assert x.tolist() == other[k].tolist(), k

    # the summary is its own rows' statistics
    on_disk = json.loads((out2 / "summary.json").read_text())
    assert on_disk["percentiles"] == printed["percentiles"]
    # the resolved config and the config's absolute path, in summary.json and every file
    resolved = json.loads(json.dumps(config.load(ROOT / "config" / "aslanov2015.yaml").as_dict()))
    assert on_disk["resolved_config"] == resolved
    # the model's own uncertainty beside the spread (issue 22): the conic's coast, linear gravity
    from tether_deployer.core.descent import DELIVERY_UNCERTAINTY
    assert on_disk["model_uncertainty"]["landing_uncertainty_km"] == DELIVERY_UNCERTAINTY[
        "conic"]["landing_km"]
    assert on_disk["run"]["config_path"] == str(ROOT / "config" / "aslanov2015.yaml")
    assert on_disk["complete"] is True and on_disk["chunks_missing"] == 0
    assert on_disk["run"]["workers_at_start"] == 2 and 1 <= on_disk["run"]["workers"] <= 2
    meta = pq.read_schema(next((out2 / "samples").glob("*.parquet"))).metadata
    assert json.loads(meta[b"tether_deployer.config"]) == resolved
    assert json.loads(meta[b"tether_deployer.seed"]) == 11
    landed = np.array([f is None for f in dask_rows["failure"]])
    assert printed["landed"] == int(landed.sum()) and printed["samples_written"] == 200
    dh = np.array(dask_rows["delta_h_m"], float)
    assert printed["percentiles"]["delta_h_m"]["p50"] == pytest.approx(
        np.percentile(dh[np.isfinite(dh)], 50), rel=1e-12)
    down = np.array(dask_rows["downrange_m"], float)[landed]
    assert printed["percentiles"]["downrange_m"]["p99"] == pytest.approx(
        np.percentile(down, 99), rel=1e-12)
    ellipse = printed["footprint_ellipse"]
    assert ellipse["semi_major"] >= ellipse["semi_minor"] > 0.0
    assert 0.9 <= ellipse["fraction_inside"] <= 1.0
    assert set(printed["sensitivities_spearman"]["downrange_m"]) == {d.key for d in spec}
    for name in ("histograms.png", "footprint.png", "sensitivities.png"):
        assert (out2 / name).stat().st_size > 10_000, name


def test_the_footprint_ellipse_holds_its_probability_of_a_normal_cloud():
    rng = np.random.default_rng(1)
    pts = rng.multivariate_normal([10.0, -3.0], [[4.0, 1.5], [1.5, 1.0]], size=20000)
    e = summary.ellipse(pts[:, 0], pts[:, 1])
    assert e["fraction_inside"] == pytest.approx(0.99, abs=0.003)
    lam = np.linalg.eigvalsh([[4.0, 1.5], [1.5, 1.0]])
    assert e["semi_major"] == pytest.approx(math.sqrt(-2 * math.log(0.01) * lam[1]), rel=0.02)


def test_missing_values_are_nulls_with_types_and_the_run_in_the_file_metadata(tmp_path):
    """Missing outputs were NaN (duckdb's count() counts them), failure '' for a landing,
    librations a float, the files without the seed, config or versions."""
    spec = disp.parse({"parameters": {
        "capsule_mass_kg": {"distribution": "normal", "sigma": 6.0},  # some invalid_sample
        "lambda_m": {"distribution": "uniform", "low": 0.0, "high": 800.0},  # no_release
        "tether_segments": {"distribution": "uniform", "low": 1, "high": 40}}}, BASE)
    base = dict(BASE, time_limit_orbits=3.0)
    cols = run_chunk(base, spec, 3, 0, 60)
    table = engine.table_of(cols, engine.file_metadata(base, spec, seed=3, model="reduced",
                                                       chunk=60, samples=60))
    pq.write_table(table, tmp_path / "part.parquet")
    back = pq.read_table(tmp_path / "part.parquet")
    failed = cols["failure"] != ""
    # nulls, counted by pyarrow.compute, where the arrays held NaN or ''
    assert 0 < failed.sum() < 60
    assert pc.count(back["failure"]).as_py() == failed.sum()
    assert back["failure"].null_count == (~failed).sum()
    assert back["landing_latitude_deg"].null_count == failed.sum()
    assert pc.count(back["landing_latitude_deg"]).as_py() == (~failed).sum()
    no_release = cols["failure"] == "no_release"
    assert back["release_time_s"].null_count == (failed & ~no_release).sum() + no_release.sum()
    invalid = cols["failure"] == "invalid_sample"
    assert back["status"].null_count == invalid.sum() > 0
    assert back["failure_detail"].null_count == (~failed).sum()
    # types: integers as integers, statuses dictionary-encoded
    assert back.schema.field("librations").type == pa.int64()
    assert back.schema.field("sample").type == pa.int64()
    assert back.schema.field("tether_segments").type == pa.int64()
    for name in ("status", "delivery", "failure"):
        assert pa.types.is_dictionary(back.schema.field(name).type), name
    assert back.schema.field("failure_detail").type == pa.string()
    # the numbers of the valid samples are the arrays' own
    lib = back["librations"].to_numpy(zero_copy_only=False)
    ok = ~invalid
    assert np.array_equal(lib[ok], cols["librations"][ok])
    assert np.array_equal(back["downrange_m"].to_numpy(zero_copy_only=False)[~failed],
                          cols["downrange_m"][~failed])
    # the run in the schema, each value JSON
    meta = {k.decode(): json.loads(v) for k, v in pq.read_schema(
        tmp_path / "part.parquet").metadata.items() if k.startswith(b"tether_deployer.")}
    assert meta["tether_deployer.seed"] == 3
    assert meta["tether_deployer.config"]["time_limit_orbits"] == 3.0
    assert meta["tether_deployer.config"] == json.loads(json.dumps(base))
    assert meta["tether_deployer.dispersions"]["lambda_m"]["high"] == 800.0
    versions = meta["tether_deployer.versions"]
    assert versions["pyarrow"] == pa.__version__ and versions["numpy"] == np.__version__
    assert "tether_deployer" in versions and versions["python"]
    assert isinstance(meta["tether_deployer.command_line"], list)


def _malloc_trim_threshold():
    import os

    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_the_local_workers_keep_glibcs_dynamic_mmap_threshold():
    """distributed gives its workers MALLOC_TRIM_THRESHOLD_=65536, which switches off glibc's
    dynamic mmap threshold: each numpy temporary was mmap'ed afresh and a chunk took 1.3x to 2x
    as long in a worker (engine.WORKER_ENVIRON). The run's LocalCluster leaves it unset (unless
    the user's own environment sets it)."""
    import os

    users = os.environ.get("MALLOC_TRIM_THRESHOLD_")  # before: distributed sets it in the parent
    with engine.Cluster(None, 1) as cluster:
        got = cluster.client.submit(_malloc_trim_threshold, pure=False).result(timeout=60)
    assert got == users
