"""tether-deployer montecarlo keeps an earlier run's results and marks its own: a non-empty
--out refused unless --overwrite (which moves it aside, only once the cluster answers);
summary.json says complete: false after SIGINT, SIGTERM or a cluster that lost its workers;
every bad input one line and exit 2 (files that are not regular files, scheduler schemes,
the caps on workers and tasks, dispersion fields of the wrong type); YAML 1.2 floats.

The cases of the command are the fault campaign's Monte Carlo rows (faultlab/montecarlo.py,
rows of docs/reliability.md: the command as a child process, with a time limit); the tests
here run those rows and assert every check, and test what the rows do not (the other commands'
--config, the config loader's floats)."""

import subprocess
import sys

import pytest

from faultlab import campaign
from faultlab import montecarlo as mc
from tether_deployer.core import config
from tether_deployer.montecarlo import dispersions as disp


def assert_row(row):
    print(f"{row.name}: {row.outcome} ({row.wall_s:.1f} s)")
    assert row.ok, (row.failed(), row.outcome)


@pytest.mark.parametrize("scenario", mc.MONTECARLO, ids=lambda f: f.__name__)
def test_the_rows_are_the_campaigns(scenario):
    assert scenario in campaign.SCENARIOS


def test_bad_input_files_are_refused_in_one_line(tmp_path):
    """/dev/zero as --config was read to the end of memory (MemoryError); a FIFO as --config
    or --dispersions hung the command (open() waits for a writer); a dispersion field of the
    wrong type (a list as the distribution, a number as a field's name) is named."""
    assert_row(mc.montecarlo_bad_files(tmp_path))


def test_a_scheduler_address_is_checked_and_workers_and_tasks_are_capped(tmp_path):
    """tls:// and ucx:// ended in TypeError tracebacks; an empty address started a
    LocalCluster; --workers and the tasks have caps."""
    assert_row(mc.montecarlo_bad_arguments(tmp_path))


@pytest.mark.parametrize("argv", [["simulate"], ["sweep", "--vary", "lambda_m=700:800:2",
                                                "--out", "OUT"]])
def test_every_config_command_refuses_a_fifo_by_the_same_check(tmp_path, argv):
    """The check is core.config.read_document's, which every --config goes through (a child
    process with a time limit: the old code waited for a writer)."""
    path = mc.fifo(tmp_path / "pipe.yaml")
    argv = [str(tmp_path / "o") if a == "OUT" else a for a in argv]
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", *argv, "--config", path],
                          env=mc.env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert f"{path}: a FIFO, not a regular file" in proc.stderr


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


def test_an_earlier_run_is_refused_kept_or_moved_aside_and_the_new_one_is_complete(tmp_path):
    """The parts were deleted before the scheduler was tried, the old summary left beside no
    rows; sigma: 1.0e2 was refused as text (YAML 1.1)."""
    assert_row(mc.montecarlo_earlier_run_kept(tmp_path))


@pytest.mark.parametrize("scenario", [mc.montecarlo_sigint, mc.montecarlo_sigterm],
                         ids=lambda f: f.__name__)
def test_a_signal_over_an_earlier_run_ends_cleanly_and_marks_the_run_partial(tmp_path,
                                                                             scenario):
    """SIGINT left the earlier run's summary (all its samples) beside the new rows; SIGTERM
    killed the run silently, with no marker and a leaked-semaphore warning. SIGINT goes to the
    whole process group, as a terminal's Ctrl-C does (the workers too)."""
    assert_row(scenario(tmp_path))


def test_a_cluster_that_loses_every_worker_ends_the_run_in_one_line(tmp_path):
    """With every worker of an external cluster killed, the run hung without a word, and
    summary.json would have said the workers it started with (the command's wait for workers
    made 3 s: the row waits its 20)."""
    assert_row(mc.montecarlo_lost_workers(tmp_path, wait_s=3.0))
