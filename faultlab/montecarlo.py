"""The Monte Carlo command's hardening rows (docs/reliability.md; issue 23): bad inputs refused
in one line, an earlier run's results kept, SIGINT and SIGTERM over a run, a cluster that loses
every worker.

Each row runs the real command, `python -m tether_deployer montecarlo` (this checkout on
PYTHONPATH), as a child process with a time limit (COMMAND_TIMEOUT_S: a FIFO used to hang the
command, a lost cluster to wait for ever), on small sizes: chunks of 100 samples of the reduced
model, one worker, no figures. test/test_montecarlo_safety.py runs the same rows and asserts them.
A row takes workdir (a folder of its own, a temporary one when None).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

from .rows import Row

ROOT = Path(__file__).resolve().parents[1]
DISPERSIONS = ROOT / "config" / "dispersions.yaml"
CONFIG = ROOT / "config" / "aslanov2015.yaml"
#: A dispersions file of one key (the runs' samples are quick).
SMALL = {"parameters": {"capsule_mass_kg": {"distribution": "normal", "sigma": 0.1}}}
#: ... and one with YAML 1.2 floats (1.0e2: no signed exponent, which YAML 1.1 reads as text).
YAML_12 = ("parameters:\n  capsule_mass_kg: {distribution: normal, sigma: 0.1}\n"
           "  initial_length_m: {distribution: normal, sigma: 1.0e2}\n")
COMMAND_TIMEOUT_S = 60.0
#: The interrupted and lost-cluster runs: more chunks than they have time for.
LONG_SAMPLES, LONG_CHUNK = 100_000, 100
#: How far past its wait for workers a lost cluster's run may end (s).
LOST_MARGIN_S = 27.0


def env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT))


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "tether_deployer", "montecarlo", *map(str, args)]


def run_command(argv: list[str], timeout: float = COMMAND_TIMEOUT_S
                ) -> subprocess.CompletedProcess:
    """argv run to its end (stdout, stderr as text); killed after timeout s: returncode None."""
    try:
        return subprocess.run(argv, env=env(), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(argv, None, "", f"timed out after {timeout:g} s")


@contextlib.contextmanager
def _workdir(workdir: Path | None):
    if workdir is not None:
        Path(workdir).mkdir(parents=True, exist_ok=True)
        yield Path(workdir)
        return
    with tempfile.TemporaryDirectory(prefix="faultlab-montecarlo-") as tmp:
        yield Path(tmp)


def write_dispersions(path: Path, spec: dict | str = SMALL) -> str:
    path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec))
    return str(path)


def fifo(path: Path) -> str:
    os.mkfifo(path)
    return str(path)


def one_line(proc: subprocess.CompletedProcess, code: int, message: str) -> bool:
    return (proc.returncode == code and len(proc.stderr.splitlines()) == 1
            and message in proc.stderr)


def _short(text: str, n: int = 90) -> str:
    text = " ".join(text.split())
    return text if len(text) <= n else text[:n - 3] + "..."


def _refusals(row: Row, cases: list[tuple[str, list[str], str, Path]]) -> None:
    """Each case (what, argv, the message, its --out) run (two at a time): exit 2, one line
    holding the message, its --out not made."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda c: run_command(c[1]), cases))
    bad = []
    for (what, _argv, message, out), proc in zip(cases, procs, strict=True):
        ok = one_line(proc, 2, message) and not out.exists()
        row.check(f"{what}: one line, exit 2, nothing written", ok)
        if not ok:
            bad.append(f"{what}: exit {proc.returncode}, {_short(proc.stderr, 300)!r}")
    row.data["stderr"] = {c[0]: p.stderr for c, p in zip(cases, procs, strict=True)}
    row.outcome = ("; ".join(bad) if bad else
                   f"all {len(cases)} refused, exit 2, one line each (e.g. "
                   f"{_short(procs[0].stderr.partition('error: ')[2], 70)!r}), no --out made")


def montecarlo_bad_files(workdir: Path | None = None) -> Row:
    """A config that is a device (/dev/zero was read to the end of memory: MemoryError), a FIFO
    as --config or --dispersions (open() waited for a writer: the command hung), dispersion
    fields of the wrong type (a list as the distribution, a number as a field's name)."""
    row = Row("Monte Carlo: bad input files", "montecarlo command (child processes)",
              "--config /dev/zero; a FIFO as --config, as --dispersions; a dispersion "
              "`distribution: [normal]`, a field named 3",
              "each refused before any work in one line naming it, exit 2 (no traceback, "
              "no hang, no --out)")
    start = time.monotonic()
    with _workdir(workdir) as tmp:
        disp = str(DISPERSIONS)
        cases = [("--config /dev/zero", ["--config", "/dev/zero", "--dispersions", disp],
                  "/dev/zero: a device, not a regular file")]
        path = fifo(tmp / "config-fifo.yaml")
        cases.append(("--config FIFO", ["--config", path, "--dispersions", disp],
                      f"{path}: a FIFO, not a regular file"))
        path = fifo(tmp / "dispersions-fifo.yaml")
        cases.append(("--dispersions FIFO", ["--config", str(CONFIG), "--dispersions", path],
                      f"{path}: a FIFO, not a regular file"))
        for what, spec, message in (
                ("distribution: [normal]", {"distribution": ["normal"], "sigma": 1.0},
                 "distribution: unknown ['normal']"),
                ("a field named 3", {"distribution": "normal", 3: 1.0, "sigma": 1.0},
                 "3: a field name must be text")):
            path = write_dispersions(tmp / f"d{len(cases)}.yaml",
                                     {"parameters": {"capsule_mass_kg": spec}})
            cases.append((what, ["--dispersions", path],
                          f"parameters.capsule_mass_kg: {message}"))
        cases = [(what, command(*argv, "--samples", "10", "--out", tmp / f"o{i}"), message,
                  tmp / f"o{i}") for i, (what, argv, message) in enumerate(cases)]
        _refusals(row, cases)
    row.wall_s = time.monotonic() - start
    return row


def montecarlo_bad_arguments(workdir: Path | None = None) -> Row:
    """Scheduler addresses by their scheme (tls:// and ucx:// ended in TypeError tracebacks; an
    empty address started a LocalCluster), the caps on --workers and on the tasks."""
    from tether_deployer.montecarlo import engine

    cap = engine.max_workers()
    row = Row("Monte Carlo: bad cluster and size arguments", "montecarlo command (child "
              "processes)",
              "--scheduler tls://, ucx://, '' and tcp:// without a port; --workers "
              f"{cap + 1} (cap {cap}); 10,000,000 samples at --chunk 1 (cap 10,000 tasks)",
              "each refused before any work in one line naming it, exit 2 (no traceback, "
              "no cluster started, no --out)")
    start = time.monotonic()
    with _workdir(workdir) as tmp:
        cases = [(f"--scheduler {address!r}", ["--scheduler", address], message)
                 for address, message in (
                     ("tls://127.0.0.1:1", "scheme tls:// not taken (only tcp://"),
                     ("ucx://127.0.0.1:1", "scheme ucx:// not taken (only tcp://"),
                     ("", "--scheduler: empty address"),
                     ("tcp://127.0.0.1", "expected tcp://HOST:PORT"))]
        cases = [(what, [*argv, "--samples", "10"], message) for what, argv, message in cases]
        cases.append((f"--workers {cap + 1}", ["--samples", "10", "--workers", str(cap + 1)],
                      f"--workers: must be <= {cap} (4 x this machine's"))
        cases.append(("10,000,000 tasks", ["--samples", "10000000", "--chunk", "1"],
                      "--chunk 1: 10,000,000 samples would be 10,000,000 tasks, more than "
                      "10,000 (the cap); give --chunk >= 1000"))
        cases = [(what, command("--dispersions", DISPERSIONS, *argv, "--out", tmp / f"o{i}"),
                  message, tmp / f"o{i}") for i, (what, argv, message) in enumerate(cases)]
        _refusals(row, cases)
    row.wall_s = time.monotonic() - start
    return row


def earlier_run(out: Path) -> dict:
    """A folder as an earlier run left it: its rows, its summary, a figure."""
    (out / "samples").mkdir(parents=True)
    files = {"samples/part-000000000.parquet": b"old rows", "summary.json": b'{"old": 1}',
             "histograms.png": b"old figure"}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


def _files(out: Path) -> list[str]:
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())


def montecarlo_earlier_run_kept(workdir: Path | None = None) -> Row:
    """The parts were deleted before the scheduler was tried, the old summary left beside no
    rows; sigma: 1.0e2 was refused as text (YAML 1.1 needs a dot and a signed exponent)."""
    import pyarrow.parquet as pq

    row = Row("Monte Carlo: an earlier run's results in --out", "montecarlo command (child "
              "processes), 20 samples, 1 worker",
              "--out holding an earlier run (rows, summary, figure): without --overwrite; "
              "--overwrite with an unreachable --scheduler tcp://127.0.0.1:9; --overwrite "
              "with a dispersion `sigma: 1.0e2` (YAML 1.2)",
              "refused (exit 2, one line), then unreachable named (exit 2), nothing moved or "
              "deleted; then the earlier run moved into previous-<UTC>/ and the new run "
              "complete (summary.json complete: true, 20 samples, sigma 100)")
    start = time.monotonic()
    with _workdir(workdir) as tmp:
        out = tmp / "o"
        files = earlier_run(out)
        base = ["--dispersions", str(DISPERSIONS), "--samples", "10"]
        refused = run_command(command(*base, "--out", out))
        row.check("non-empty --out refused (one line, exit 2)", one_line(
            refused, 2, "exists and is not empty (not overwriting); --overwrite moves what it "
                        "holds"))
        unreachable = run_command(command(*base, "--scheduler", "tcp://127.0.0.1:9",
                                          "--overwrite", "--out", out))
        row.check("unreachable scheduler named (one line, exit 2)", one_line(
            unreachable, 2, "--scheduler tcp://127.0.0.1:9: unreachable"))
        kept = _files(out) == sorted(files) and all(
            (out / name).read_bytes() == data for name, data in files.items())
        row.check("the earlier run untouched", kept)
        proc = run_command(command("--dispersions", write_dispersions(tmp / "d.yaml", YAML_12),
                                   "--samples", "20", "--chunk", "10", "--workers", "1",
                                   "--no-figures", "--overwrite", "--out", out, "--json"))
        row.check("--overwrite run exit 0", proc.returncode == 0)
        printed = on_disk = {}
        with contextlib.suppress(ValueError):
            printed = json.loads(proc.stdout)
        with contextlib.suppress(OSError, ValueError):
            on_disk = json.loads((out / "summary.json").read_text())
        previous = list(out.glob("previous-*"))
        row.check("the earlier run moved into one previous-<UTC>/, byte for byte",
                  len(previous) == 1 and all((previous[0] / name).is_file() and (
                      previous[0] / name).read_bytes() == data for name, data in files.items()))
        row.check("complete: true (printed and on disk)", on_disk.get("complete") is True
                  and printed.get("complete") is True)
        row.check("20 samples written, no chunk or range missing",
                  on_disk.get("samples_written") == 20 and on_disk.get("chunks_missing") == 0
                  and on_disk.get("missing_sample_ranges") == [])
        run = on_disk.get("run", {})
        row.check("1 worker, moved_aside names the folder", run.get("workers") == 1
                  and len(previous) == 1 and run.get("moved_aside") == str(previous[0]))
        rows = pq.read_table(str(out / "samples")).num_rows if proc.returncode == 0 else 0
        row.check("20 rows in samples/", rows == 20)
        row.check("no temporary summary left", not list(out.glob(".summary.json*")))
        sigma = on_disk.get("dispersions", {}).get("initial_length_m", {}).get("sigma")
        row.check("sigma: 1.0e2 read as 100.0", sigma == 100.0)
        row.data.update(stderr=[refused.stderr, unreachable.stderr, proc.stderr])
        row.outcome = (f"refused: exit {refused.returncode}; unreachable: exit "
                       f"{unreachable.returncode}, earlier run {'kept' if kept else 'CHANGED'}; "
                       f"--overwrite: exit {proc.returncode}, "
                       f"{on_disk.get('samples_written')} samples, complete "
                       f"{on_disk.get('complete')}, sigma {sigma}, earlier run in "
                       f"{previous[0].name if previous else None}"
                       + (f"; stderr {_short(proc.stderr, 300)!r}" if proc.returncode else ""))
    row.wall_s = time.monotonic() - start
    return row


def _parts(out: Path) -> int:
    return len(list((out / "samples").glob("*.parquet")))


def _wait_parts(out: Path, n: int = 2, timeout: float = COMMAND_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and _parts(out) < n:
        time.sleep(0.1)


def _finish(proc: subprocess.Popen, timeout: float = COMMAND_TIMEOUT_S) -> str:
    """proc's stderr once it ends (killed after timeout s: returncode -9)."""
    try:
        return proc.communicate(timeout=timeout)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[1] + f" (killed: no end {timeout:g} s after)"


def _partial_checks(row: Row, out: Path, ended: str, chunks_total: int,
                    prefix: bool = False) -> dict:
    """summary.json of a run that did not end: complete false, ended says ended (or begins with
    it: prefix), the rows readable and counted."""
    import pyarrow.parquet as pq

    done = {}
    with contextlib.suppress(OSError, ValueError):
        done = json.loads((out / "summary.json").read_text())
    rows, unique = 0, -1
    with contextlib.suppress(OSError, ValueError):
        table = pq.read_table(str(out / "samples"))
        rows, unique = table.num_rows, len(set(table.column("sample").to_pylist()))
    row.check("at least 2 chunks of rows readable, no .tmp part",
              rows >= 2 * LONG_CHUNK and not list((out / "samples").glob("*.tmp")))
    row.check("each sample once", unique == rows)
    said = str(done.get("ended"))
    row.check(f"summary.json complete: false, ended {ended}{'...' if prefix else ''}",
              done.get("complete") is False
              and (said.startswith(ended) if prefix else said == ended))
    written = done.get("chunks_written", -1)
    row.check("samples_written = the rows = chunks_written x chunk",
              done.get("samples_written") == rows == written * LONG_CHUNK)
    row.check("chunks_missing = the rest, the last range missing ends at the last sample",
              done.get("chunks_missing") == chunks_total - written
              and (done.get("missing_sample_ranges") or [[0, 0]])[-1][1] == LONG_SAMPLES)
    row.data["summary"] = done
    return done


def interrupted(sig: signal.Signals, workdir: Path | None = None) -> Row:
    """SIGINT left the earlier run's summary (all its samples) beside the new rows; SIGTERM
    killed the run silently, with no marker and a leaked-semaphore warning. SIGINT goes to the
    whole process group, as a terminal's Ctrl-C does (the workers too); SIGTERM to the command."""
    from tether_deployer.montecarlo.cli import EXIT_SIGNALLED

    code, group = EXIT_SIGNALLED[sig], sig == signal.SIGINT
    row = Row(f"Monte Carlo: {sig.name} during a run over an earlier one",
              f"montecarlo command (child process), chunks of {LONG_CHUNK}, 1 worker",
              f"{sig.name} to the {'process group (Ctrl-C)' if group else 'command'} once 2 "
              f"chunks are written of {LONG_SAMPLES:,} samples, --overwrite over an earlier "
              "run",
              f"exit {code}, one line 'interrupted ({sig.name})', no leaked resources; "
              "summary.json complete: false with the chunks written and missing; the earlier "
              "run's summary kept in previous-<UTC>/")
    start = time.monotonic()
    with _workdir(workdir) as tmp:
        out = tmp / "out"
        earlier_run(out)
        proc = subprocess.Popen(
            command("--dispersions", write_dispersions(tmp / "d.yaml"), "--samples",
                    LONG_SAMPLES, "--chunk", LONG_CHUNK, "--workers", "1", "--overwrite",
                    "--no-figures", "--out", out), env=env(), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            _wait_parts(out)
            parts = _parts(out)
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
            err = _finish(proc)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        row.check("2 chunks written before the signal", parts >= 2)
        row.check(f"exit {code}", proc.returncode == code)
        row.check(f"one line 'interrupted ({sig.name})'",
                  len(err.splitlines()) == 1 and f"interrupted ({sig.name})" in err)
        row.check("nothing leaked", "leaked" not in err)
        done = _partial_checks(row, out, f"interrupted ({sig.name})",
                               LONG_SAMPLES // LONG_CHUNK)
        previous = list(out.glob("previous-*"))
        row.check("the earlier run's summary in previous-<UTC>/", len(previous) == 1 and (
            previous[0] / "summary.json").read_text() == '{"old": 1}')
        said = _short(err.replace(str(out), "OUT"), 200)
        row.outcome = (f"exit {proc.returncode}; {said!r}; summary.json complete "
                       f"{done.get('complete')}, {done.get('chunks_written')} chunks written, "
                       f"{done.get('chunks_missing')} missing")
    row.wall_s = time.monotonic() - start
    return row


def montecarlo_sigint(workdir: Path | None = None) -> Row:
    return interrupted(signal.SIGINT, workdir)


def montecarlo_sigterm(workdir: Path | None = None) -> Row:
    return interrupted(signal.SIGTERM, workdir)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: The command with a shorter wait for workers (for the tests: the row waits the command's own).
_SHORT_WAIT = """
import sys
from tether_deployer import cli
from tether_deployer.montecarlo import engine
engine.NO_WORKERS_TIMEOUT_S = float(sys.argv.pop(1))
sys.exit(cli.main(sys.argv[1:]))
"""


def montecarlo_lost_workers(workdir: Path | None = None, wait_s: float | None = None) -> Row:
    """With every worker of an external cluster killed, the run hung without a word, and
    summary.json would have said the workers it started with. wait_s: the command's wait for
    workers made shorter (None: engine.NO_WORKERS_TIMEOUT_S, the command as it is)."""
    from tether_deployer.montecarlo import engine

    timeout_s = engine.NO_WORKERS_TIMEOUT_S if wait_s is None else wait_s
    row = Row("Monte Carlo: the cluster loses every worker", "montecarlo command on an "
              "external Dask cluster (child processes: scheduler, 1 worker)",
              f"the only worker killed (SIGKILL) once 2 chunks of {LONG_CHUNK} are written",
              f"the run ends after {timeout_s:g} s without workers: one line, exit 1, the "
              "cluster closed; summary.json complete: false, 1 worker")
    start = time.monotonic()
    with _workdir(workdir) as tmp:
        port = free_port()
        dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
        scheduler = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port),
                                      "--no-dashboard"], env=env(),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        worker = run = None
        out = tmp / "o"
        err, took = "", float("inf")
        try:
            worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                       f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                       "--no-nanny", "--no-dashboard"], env=env(),
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            from dask.distributed import Client

            with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
                client.wait_for_workers(1, timeout=COMMAND_TIMEOUT_S)
            argv = command("--dispersions", write_dispersions(tmp / "d.yaml"), "--samples",
                           LONG_SAMPLES, "--chunk", LONG_CHUNK, "--scheduler",
                           f"tcp://127.0.0.1:{port}", "--no-figures", "--out", out)
            if wait_s is not None:
                argv = [sys.executable, "-c", _SHORT_WAIT, str(wait_s), *argv[3:]]
            run = subprocess.Popen(argv, env=env(), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
            _wait_parts(out)
            worker.kill()
            killed = time.monotonic()
            err = _finish(run, timeout_s + COMMAND_TIMEOUT_S)
            took = time.monotonic() - killed
        finally:
            for p in (run, worker, scheduler):
                if p is not None:
                    p.kill()
                    p.wait()
        row.check("exit 1, one line", run.returncode == 1 and len(err.splitlines()) == 1)
        row.check("the line says why", "the cluster has had no workers (or no scheduler) for "
                                       f"{timeout_s:g} s" in err)
        row.check(f"ended within {timeout_s + LOST_MARGIN_S:g} s of the kill",
                  took < timeout_s + LOST_MARGIN_S)
        done = _partial_checks(row, out, "failed: ", LONG_SAMPLES // LONG_CHUNK, prefix=True)
        run_info = done.get("run", {})
        row.check("summary.json: 1 worker ran, 1 at start",
                  run_info.get("workers") == 1 and run_info.get("workers_at_start") == 1)
        said = _short(err.replace(str(out), "OUT"), 200)
        row.outcome = (f"exit {run.returncode} {took:.1f} s after the kill; {said!r};"
                       f" summary.json complete {done.get('complete')}, "
                       f"{done.get('samples_written')} samples")
    row.wall_s = time.monotonic() - start
    return row


#: The rows, in the table's order (faultlab.campaign.SCENARIOS).
MONTECARLO = (montecarlo_bad_files, montecarlo_bad_arguments, montecarlo_earlier_run_kept,
              montecarlo_sigint, montecarlo_sigterm, montecarlo_lost_workers)
