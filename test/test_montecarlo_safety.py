"""tether-deployer montecarlo keeps an earlier run's results and marks its own: a non-empty
--out refused unless --overwrite (which moves it aside, only once the cluster answers);
summary.json says complete: false after SIGINT, SIGTERM or a cluster that lost its workers;
every bad input one line and exit 2 (files that are not regular files, scheduler schemes,
the caps on workers and tasks, dispersion fields of the wrong type); YAML 1.2 floats."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from tether_deployer import cli
from tether_deployer.core import config
from tether_deployer.montecarlo import dispersions as disp
from tether_deployer.montecarlo import engine

ROOT = Path(__file__).resolve().parents[1]
DISPERSIONS = ROOT / "config" / "dispersions.yaml"
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
SMALL = {"parameters": {"capsule_mass_kg": {"distribution": "normal", "sigma": 0.1}}}


def small_dispersions(tmp_path) -> str:
    path = tmp_path / "d.yaml"
    path.write_text(yaml.safe_dump(SMALL))
    return str(path)


def refused(capsys, argv, message):
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and message in err, err
    return err


def fifo(tmp_path, name="pipe.yaml") -> str:
    path = tmp_path / name
    os.mkfifo(path)
    return str(path)


def test_a_config_that_is_a_device_is_refused_without_reading_it(tmp_path, capsys):
    """/dev/zero was read to the end of memory (MemoryError)."""
    refused(capsys, ["montecarlo", "--config", "/dev/zero", "--dispersions", str(DISPERSIONS),
                     "--samples", "10", "--out", str(tmp_path / "o")],
            "/dev/zero: a device, not a regular file")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("which", ["--config", "--dispersions"])
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path, which):
    """A FIFO hung the command (open() waits for a writer): a child process, with a time
    limit, so the old code fails instead of hanging the suite."""
    files = {"--config": str(ROOT / "config" / "aslanov2015.yaml"),
             "--dispersions": str(DISPERSIONS)}
    files[which] = fifo(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "montecarlo", "--config",
                           files["--config"], "--dispersions", files["--dispersions"],
                           "--samples", "10", "--out", str(tmp_path / "o")], env=ENV,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert f"{files[which]}: a FIFO, not a regular file" in proc.stderr


@pytest.mark.parametrize("argv", [["simulate"], ["sweep", "--vary", "lambda_m=700:800:2",
                                                "--out", "OUT"]])
def test_every_config_command_refuses_a_fifo_by_the_same_check(tmp_path, argv):
    """The check is core.config.read_document's, which every --config goes through (a child
    process with a time limit: the old code waited for a writer)."""
    path = fifo(tmp_path)
    argv = [str(tmp_path / "o") if a == "OUT" else a for a in argv]
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", *argv, "--config", path],
                          env=ENV, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert f"{path}: a FIFO, not a regular file" in proc.stderr


@pytest.mark.parametrize("address, message", [
    ("tls://127.0.0.1:1", "scheme tls:// not taken (only tcp://"),
    ("ucx://127.0.0.1:1", "scheme ucx:// not taken (only tcp://"),
    ("", "--scheduler: empty address"),
    ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
])
def test_a_scheduler_address_is_checked_by_its_scheme(tmp_path, capsys, address, message):
    """tls:// and ucx:// ended in TypeError tracebacks; an empty address started a
    LocalCluster."""
    refused(capsys, ["montecarlo", "--dispersions", str(DISPERSIONS), "--samples", "10",
                     "--scheduler", address, "--out", str(tmp_path / "o")], message)
    assert not (tmp_path / "o").exists()


def test_workers_and_tasks_are_capped(tmp_path, capsys):
    too_many = engine.max_workers() + 1
    refused(capsys, ["montecarlo", "--dispersions", str(DISPERSIONS), "--samples", "10",
                     "--workers", str(too_many), "--out", str(tmp_path / "o")],
            f"--workers: must be <= {engine.max_workers()} (4 x this machine's")
    refused(capsys, ["montecarlo", "--dispersions", str(DISPERSIONS), "--samples",
                     "10000000", "--chunk", "1", "--out", str(tmp_path / "o")],
            "--chunk 1: 10,000,000 samples would be 10,000,000 tasks, more than 10,000 "
            "(the cap); give --chunk >= 1000")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("spec, message", [
    ({"distribution": ["normal"], "sigma": 1.0}, "distribution: unknown ['normal']"),
    ({"distribution": "normal", 3: 1.0, "sigma": 1.0}, "3: a field name must be text"),
])
def test_a_dispersion_field_of_the_wrong_type_is_named(tmp_path, capsys, spec, message):
    path = tmp_path / "d.yaml"
    path.write_text(yaml.safe_dump({"parameters": {"capsule_mass_kg": spec}}))
    refused(capsys, ["montecarlo", "--dispersions", str(path), "--samples", "10", "--out",
                     str(tmp_path / "o")], f"parameters.capsule_mass_kg: {message}")


def test_yaml_1_2_floats_are_floats_in_dispersions_and_configs(tmp_path):
    """sigma: 1.0e3 was refused as text (YAML 1.1 needs a dot and a signed exponent)."""
    path = tmp_path / "d.yaml"
    path.write_text("parameters:\n  initial_length_m: {distribution: normal, sigma: 1.0e2}\n"
                    "  lambda_m: {distribution: uniform, low: 7e2, high: 8.0E+2}\n")
    spec = {d.key: d for d in disp.load(path, config.MissionConfig().as_dict())}
    assert spec["initial_length_m"].sigma == 100.0
    assert (spec["lambda_m"].low, spec["lambda_m"].high) == (700.0, 800.0)
    cfg = tmp_path / "c.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    lambda_m: 7.0e2\n    tether_stiffness_n: "
                   "2e4\n    model: reduced\n")
    got = config.load(cfg)
    assert (got.lambda_m, got.tether_stiffness_n) == (700.0, 20000.0)


# -- an earlier run's results ---------------------------------------------------------------
def earlier_run(out: Path) -> dict:
    """A folder as an earlier run left it: its rows, its summary, a figure."""
    (out / "samples").mkdir(parents=True)
    files = {"samples/part-000000000.parquet": b"old rows", "summary.json": b'{"old": 1}',
             "histograms.png": b"old figure"}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


def test_a_non_empty_out_is_refused_and_an_unreachable_scheduler_moves_nothing(tmp_path,
                                                                              capsys):
    """The parts were deleted before the scheduler was tried, the old summary left beside no
    rows."""
    out = tmp_path / "o"
    files = earlier_run(out)
    refused(capsys, ["montecarlo", "--dispersions", str(DISPERSIONS), "--samples", "10",
                     "--out", str(out)], "exists and is not empty (not overwriting); "
                                         "--overwrite moves what it holds")
    refused(capsys, ["montecarlo", "--dispersions", str(DISPERSIONS), "--samples", "10",
                     "--scheduler", "tcp://127.0.0.1:9", "--overwrite", "--out", str(out)],
            "--scheduler tcp://127.0.0.1:9: unreachable")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) == sorted(
        files)
    assert all((out / name).read_bytes() == data for name, data in files.items())


def test_overwrite_moves_the_earlier_run_aside_and_the_new_one_is_complete(tmp_path, capsys):
    out = tmp_path / "o"
    files = earlier_run(out)
    code = cli.main(["montecarlo", "--dispersions", small_dispersions(tmp_path), "--samples",
                     "20", "--chunk", "10", "--workers", "1", "--no-figures", "--overwrite",
                     "--out", str(out), "--json"])
    assert code == 0, capsys.readouterr().err
    printed = json.loads(capsys.readouterr().out)
    (previous,) = out.glob("previous-*")
    assert all((previous / name).read_bytes() == data for name, data in files.items())
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["complete"] is True and printed["complete"] is True
    assert on_disk["samples_written"] == 20 and on_disk["chunks_missing"] == 0
    assert on_disk["missing_sample_ranges"] == [] and on_disk["run"]["workers"] == 1
    assert on_disk["run"]["moved_aside"] == str(previous)
    assert pq.read_table(str(out / "samples")).num_rows == 20
    assert not list(out.glob(".summary.json*"))


@pytest.mark.parametrize("sig, code, group", [(signal.SIGINT, 130, True),
                                             (signal.SIGTERM, 143, False)])
def test_a_signal_over_an_earlier_run_ends_cleanly_and_marks_the_run_partial(tmp_path, sig,
                                                                             code, group):
    """SIGINT left the earlier run's summary (all its samples) beside the new rows; SIGTERM
    killed the run silently, with no marker and a leaked-semaphore warning. SIGINT goes to the
    whole process group, as a terminal's Ctrl-C does (the workers too)."""
    out = tmp_path / "out"
    earlier_run(out)
    proc = subprocess.Popen(
        [sys.executable, "-m", "tether_deployer", "montecarlo", "--dispersions",
         small_dispersions(tmp_path), "--samples", "100000", "--chunk", "100", "--workers",
         "1", "--overwrite", "--no-figures", "--out", str(out)], env=ENV,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and len(list((out / "samples").glob("*.parquet"))) < 2:
        time.sleep(0.1)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert len(err.splitlines()) == 1 and f"interrupted ({sig.name})" in err, err
    assert "leaked" not in err
    table = pq.read_table(str(out / "samples"))
    rows = table.num_rows
    assert rows >= 200 and not list((out / "samples").glob("*.tmp"))
    assert len(set(table.column("sample").to_pylist())) == rows
    done = json.loads((out / "summary.json").read_text())
    assert done["complete"] is False and done["ended"] == f"interrupted ({sig.name})"
    assert done["samples_written"] == rows == done["chunks_written"] * 100
    assert done["chunks_missing"] == 1000 - done["chunks_written"]
    assert done["missing_sample_ranges"][-1][1] == 100000
    (previous,) = out.glob("previous-*")
    assert (previous / "summary.json").read_text() == '{"old": 1}'


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: The command with a shorter wait for workers (a child process, with a time limit: the old
#: code waited for ever).
_SHORT_WAIT = """
import sys
from tether_deployer import cli
from tether_deployer.montecarlo import engine
engine.NO_WORKERS_TIMEOUT_S = 3.0
sys.exit(cli.main(sys.argv[1:]))
"""


def test_a_cluster_that_loses_every_worker_ends_the_run_in_one_line(tmp_path):
    """With every worker of an external cluster killed, the run hung without a word, and
    summary.json would have said the workers it started with."""
    port = free_port()
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], env=ENV, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = run = None
    try:
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                   f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                   "--no-nanny", "--no-dashboard"], env=ENV,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from dask.distributed import Client

        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "o"
        run = subprocess.Popen(
            [sys.executable, "-c", _SHORT_WAIT, "montecarlo", "--dispersions",
             small_dispersions(tmp_path), "--samples", "100000", "--chunk", "100",
             "--scheduler", f"tcp://127.0.0.1:{port}", "--no-figures", "--out", str(out)],
            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and len(list(out.glob("samples/*.parquet"))) < 2:
            time.sleep(0.1)
        worker.kill()
        killed = time.monotonic()
        _, err = run.communicate(timeout=60)
        took = time.monotonic() - killed
    finally:
        for p in (run, worker, scheduler):
            if p is not None:
                p.kill()
                p.wait()
    assert run.returncode == 1 and len(err.splitlines()) == 1, err
    assert "the cluster has had no workers (or no scheduler) for 3 s" in err
    assert took < 30.0
    done = json.loads((out / "summary.json").read_text())
    assert done["complete"] is False and done["samples_written"] >= 200
    assert done["run"]["workers"] == 1 and done["run"]["workers_at_start"] == 1
