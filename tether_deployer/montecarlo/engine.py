"""The Monte Carlo driver: samples in chunks as Dask tasks, each chunk's rows to Parquet.

A LocalCluster on this machine's cores (one single-threaded worker process each) unless a
scheduler's address is given: then that cluster's workers run the chunks (they need this
package installed), and nothing else changes. The driver writes each chunk's rows as it
arrives, to DIR/samples/part-NNNNNNNNN.parquet (a temporary name, then renamed: a part file is
whole or absent), and holds no more than the chunks that have arrived and are not yet written:
an interrupted run (Ctrl-C, SIGTERM) leaves every finished chunk readable, and memory stays flat
in the number of samples. The chunks are fixed by (samples, chunk) alone and every sample draws
its own inputs (dispersions.draw), so the rows are the same for any number of workers.

A run never mixes with an earlier one: the samples folder must hold no part file. A cluster
that has had no worker for NO_WORKERS_TIMEOUT_S ends the run (RunEnded, one line), and so does
a chunk that fails in its worker (e.g. one that killed its worker three times). RunState holds
what was written, for the summary's completeness marker, whatever ends the run.

Columns (table_of): integers as int64 (the sample, the complete librations, integer config
keys), statuses as dictionary-encoded strings, a missing value as null (not NaN, not ''); the
file's schema metadata holds the run (file_metadata: seed, resolved config, dispersions,
versions, command line), each value JSON.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from concurrent.futures import CancelledError
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .chunk import run_chunk

#: Samples per task: large enough for the batch integrator's and the descent's arrays to pay
#: (a descent step costs ~0.1 ms of numpy's call overhead whatever the size; the batch
#: integrator works in parts of 2,000 anyway), small enough to share 100,000 samples out as 20
#: tasks (bench/bench_montecarlo.py).
DEFAULT_CHUNK = 5000
SCHEDULER_TIMEOUT_S = 5.0
#: The most tasks (chunks) one run submits, whatever --chunk says: the scheduler holds each.
MAX_TASKS = 10_000
#: --workers at most this many per core of this machine (os.cpu_count()).
WORKERS_PER_CORE = 4
#: A cluster with no worker (or a scheduler that does not answer) for this long ends the run
#: (exit 1): long enough for a worker's restart, short against a chunk's minutes.
NO_WORKERS_TIMEOUT_S = 20.0
#: How often the driver looks at the cluster while no chunk arrives.
POLL_S = 0.5
#: Scheduler address schemes taken: tcp only (tls needs certificates this command does not
#: take; ucx, ws, inproc are not installed or not across processes).
SCHEMES = ("tcp",)
#: Columns stored as integers besides the config's integer keys (core.schema).
INT_COLUMNS = ("sample", "librations")
#: Columns stored dictionary-encoded (a few distinct values each).
CATEGORY_COLUMNS = ("status", "delivery", "failure")
#: Versions recorded with the rows (file_metadata, summary.json).
DEPENDENCIES = ("numpy", "scipy", "pyarrow", "dask", "distributed", "numba", "PyYAML")


#: The LocalCluster workers' environment, over distributed's (its nanny's
#: pre-spawn-environ): MALLOC_TRIM_THRESHOLD_ unset. distributed sets it to 64 KiB so that a
#: worker hands freed memory back to the OS; an explicit threshold also switches off glibc's
#: dynamic mmap threshold, so every numpy temporary over 128 KiB is mmap'ed and unmapped
#: afresh (page faults each time): a chunk took 1.3x to 2x as long in a worker as in one
#: process (bench/bench_montecarlo.py, "1 worker against the same chunks in one process").
#: A chunk's arrays are freed when it returns, so nothing needs trimming between chunks.
WORKER_ENVIRON = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}

#: distributed's log level during a run: nothing (its closing chatter after a Ctrl-C, a lost
#: scheduler's reconnect tracebacks); the run says what happened in one line.
_SILENT = logging.CRITICAL + 1


class Unreachable(ValueError):
    """The scheduler address did not answer."""


class RunEnded(RuntimeError):
    """The run stopped on good input: the cluster lost every worker, or a chunk failed."""


def check_scheduler(address: str) -> str:
    """A scheduler address tcp://HOST:PORT, or ValueError naming it (an empty one, another
    scheme by name)."""
    text = address.strip()
    if not text:
        raise ValueError("--scheduler: empty address (expected tcp://HOST:PORT; leave it out "
                         "for a LocalCluster)")
    scheme, sep, rest = text.partition("://")
    if not sep:
        raise ValueError(f"--scheduler {address!r}: no scheme (expected tcp://HOST:PORT)")
    if scheme.lower() not in SCHEMES:
        raise ValueError(f"--scheduler {address!r}: scheme {scheme}:// not taken (only "
                         f"{', '.join(s + '://' for s in SCHEMES)}; tls:// needs certificates "
                         "this command does not take)")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"--scheduler {address!r}: expected tcp://HOST:PORT with a port in "
                         "[1, 65535]")
    return text


def max_workers() -> int:
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(workers: int) -> int:
    if workers > max_workers():
        raise ValueError(f"--workers: must be <= {max_workers()} ({WORKERS_PER_CORE} x this "
                         f"machine's {os.cpu_count() or 1} cores), got {workers}")
    return workers


def check_chunks(samples: int, chunk: int) -> None:
    """At most MAX_TASKS chunks; ValueError naming --chunk and the least that does."""
    tasks = -(-samples // chunk)
    if tasks > MAX_TASKS:
        raise ValueError(f"--chunk {chunk}: {samples:,} samples would be {tasks:,} tasks, more "
                         f"than {MAX_TASKS:,} (the cap); give --chunk >= "
                         f"{-(-samples // MAX_TASKS)}")


def _nulls(values: np.ndarray):
    return np.isnan(values) if values.dtype.kind == "f" else None


def table_of(columns: dict, metadata: dict | None = None):
    """A pyarrow Table of a chunk's columns (chunk.run_chunk's numpy arrays, where NaN and ''
    mean no value): nulls for those, integers as int64, CATEGORY_COLUMNS dictionary-encoded;
    metadata (name -> text) in the schema."""
    import pyarrow as pa

    from ..core import schema

    arrays = {}
    for name, v in columns.items():
        param = schema.BY_NAME.get(name)
        if v.dtype == object:
            arr = pa.array([x if x != "" else None for x in v.tolist()], pa.string())
            arrays[name] = arr.dictionary_encode() if name in CATEGORY_COLUMNS else arr
        elif name in INT_COLUMNS or (param is not None and param.kind == "int"):
            x = np.asarray(v, dtype=float) if v.dtype.kind == "f" else v
            if x.dtype.kind == "f":  # no value, or none an int64 holds: null
                bad = ~(np.abs(x) < 2.0**62)
                x = np.where(bad, 0.0, x).astype(np.int64)
                arrays[name] = pa.array(x, pa.int64(), mask=bad)
            else:
                arrays[name] = pa.array(x, pa.int64())
        else:
            arrays[name] = pa.array(v, pa.float64(), mask=_nulls(np.asarray(v, dtype=float)))
    table = pa.table(arrays)
    return table.replace_schema_metadata(metadata) if metadata else table


def versions() -> dict:
    """This package's version and its dependencies' (importlib.metadata), and Python's."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for name in ("tether_deployer", *DEPENDENCIES):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def file_metadata(base: dict, dispersions, *, seed: int, model: str, chunk: int,
                  samples: int, command_line: list[str] | None = None) -> dict[str, str]:
    """The run's description for every Parquet file's schema (each value JSON)."""
    from .summary import jsonable

    run = {"seed": seed, "model": model, "chunk": chunk, "samples_requested": samples,
           "config": base, "dispersions": {d.key: d.as_dict() for d in dispersions},
           "versions": versions(),
           "command_line": list(sys.argv if command_line is None else command_line)}
    return {f"tether_deployer.{k}": json.dumps(jsonable(v)) for k, v in run.items()}


class Cluster:
    """The run's Dask client (with its LocalCluster unless scheduler is given); closed on exit,
    whatever ends the run. Unreachable naming the address when the scheduler does not answer
    within SCHEDULER_TIMEOUT_S."""

    def __init__(self, scheduler: str | None, workers: int | None):
        self.scheduler, self.workers = scheduler, workers
        self.client = self.cluster = None

    def __enter__(self) -> Cluster:
        import dask
        from dask.distributed import Client, LocalCluster

        # distributed's own log (a lost scheduler: its reconnect's tracebacks) is replaced by
        # the run's one line (RunEnded)
        self._log_levels = {name: logging.getLogger(name).level
                            for name in ["distributed", *logging.root.manager.loggerDict]
                            if name.startswith("distributed")}
        for name in self._log_levels:
            logging.getLogger(name).setLevel(_SILENT)
        if self.scheduler is not None:
            address = check_scheduler(self.scheduler)
            try:
                self.client = Client(address, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError, TypeError) as exc:
                raise Unreachable(f"--scheduler {address}: unreachable ("
                                  f"{' '.join(str(exc).split()) or type(exc).__name__})"
                                  ) from None
            return self
        n = self.workers or os.cpu_count() or 1
        try:
            with dask.config.set(WORKER_ENVIRON):
                # the scheduler's HTTP server (health, metrics) on a free port: without a
                # dashboard it still takes 8787 by default, and a second run on this host got
                # distributed's "Port 8787 is already in use" warning on stderr
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=_SILENT,
                                            scheduler_kwargs={"dashboard_address": ":0"},
                                            preload=[f"{__package__}.worker_setup"])
            self.client = Client(self.cluster)
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            for name, level in getattr(self, "_log_levels", {}).items():
                logging.getLogger(name).setLevel(level)

    def __exit__(self, *exc) -> None:
        self.close()

    def worker_count(self) -> int:
        """The scheduler's workers now; 0 while the scheduler does not answer."""
        try:
            info = self.client.scheduler_info(n_workers=-1)
        except OSError:  # distributed's CommClosedError among them
            return 0
        return len(info.get("workers") or {}) if self.client.status == "running" else 0


def chunks(samples: int, chunk: int) -> list[tuple[int, int]]:
    return [(s, min(s + chunk, samples)) for s in range(0, samples, chunk)]


def part_path(folder: Path, start: int) -> Path:
    return folder / f"part-{start:09d}.parquet"


@dataclass
class RunState:
    """What a run has done so far (filled in as it goes, so it holds after any ending)."""

    samples_dir: str = ""
    chunks: list = field(default_factory=list)
    written: dict = field(default_factory=dict)  # start -> stop of each chunk on disk
    workers_at_start: int = 0
    workers_ran: set = field(default_factory=set)  # addresses of workers that ran a chunk
    started: float = field(default_factory=time.perf_counter)
    wall_time_s: float = 0.0

    def completeness(self, samples: int) -> dict:
        """complete, samples and chunks written, the missing samples as [start, stop) ranges."""
        missing: list = []
        for a, b in self.chunks:
            if a in self.written:
                continue
            if missing and missing[-1][1] == a:
                missing[-1][1] = b
            else:
                missing.append([a, b])
        written = sum(b - a for a, b in self.written.items())
        return {"complete": bool(self.chunks) and not missing and written == samples,
                "samples_written": written, "chunks_total": len(self.chunks),
                "chunks_written": len(self.written),
                "chunks_missing": len(self.chunks) - len(self.written),
                "missing_sample_ranges": missing}


def _task(base, dispersions, seed, a, b, model):
    """run_chunk on a worker, with the worker's address (the summary counts who ran)."""
    from distributed import get_worker

    try:
        who = get_worker().address
    except ValueError:
        who = None
    return run_chunk(base, dispersions, seed, a, b, model), who


def run(base: dict, dispersions, samples: int, out: Path, *, seed: int = 0,
        workers: int | None = None, scheduler: str | None = None, chunk: int = DEFAULT_CHUNK,
        model: str = "reduced", progress: bool | None = None, cluster: Cluster | None = None,
        state: RunState | None = None, command_line: list[str] | None = None) -> dict:
    """Run every chunk on cluster (default: a Cluster(scheduler, workers) of its own, closed
    at the end); returns {'samples_dir', 'chunks', 'wall_time_s', 'workers',
    'workers_at_start'} (workers: how many ran a chunk). state (a RunState) is filled in as the
    chunks are written. ValueError if out/samples holds part files already."""
    folder = Path(out) / "samples"
    if any(folder.glob("part-*.parquet")):
        raise ValueError(f"{folder}: holds an earlier run's rows (not mixing them)")
    if cluster is None:
        with Cluster(scheduler, workers) as own:
            return run(base, dispersions, samples, out, seed=seed, chunk=chunk, model=model,
                       progress=progress, cluster=own, state=state, command_line=command_line)
    from dask.distributed import wait
    from tqdm import tqdm

    state = state if state is not None else RunState()
    state.started = time.perf_counter()
    folder.mkdir(parents=True, exist_ok=True)
    state.samples_dir, state.chunks = str(folder), chunks(samples, chunk)
    metadata = file_metadata(base, dispersions, seed=seed, model=model, chunk=chunk,
                             samples=samples, command_line=command_line)
    client = cluster.client
    state.workers_at_start = cluster.worker_count()
    try:
        futures = {client.submit(_task, base, dispersions, seed, a, b, model,
                                 key=f"montecarlo-{seed}-{a}-{b}-{model}", pure=False): (a, b)
                   for a, b in state.chunks}
        pending = set(futures)
        seen_workers = time.monotonic()
        disable = None if progress is None else not progress  # None: only on a terminal
        with tqdm(total=samples, unit="sample", desc="montecarlo", disable=disable,
                  leave=False) as bar:
            while pending:
                if client.status in ("closing", "closed"):  # it gave up reconnecting
                    raise RunEnded(f"lost the scheduler (the client is {client.status})")
                try:
                    done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = ()
                except (CancelledError, ValueError) as exc:  # the scheduler went away:
                    # it cancels every future; ValueError: no client left to wait with
                    why = " ".join(str(exc).split("Reasons:")[-1].split("Message:")[0].split())
                    raise RunEnded(f"lost the scheduler ({why or type(exc).__name__})"
                                   ) from None
                if not done:
                    if cluster.worker_count() > 0:
                        seen_workers = time.monotonic()
                    elif time.monotonic() - seen_workers > NO_WORKERS_TIMEOUT_S:
                        raise RunEnded(f"the cluster has had no workers (or no scheduler) "
                                       f"for {NO_WORKERS_TIMEOUT_S:g} s")
                    continue
                for future in done:
                    a, b = futures[future]
                    try:
                        columns, who = future.result()
                    except Exception as exc:  # in the worker, or the worker died under it
                        raise RunEnded(f"samples {a}..{b - 1}: {type(exc).__name__}: "
                                       f"{' '.join(str(exc).split())}") from None
                    future.release()
                    state.workers_ran.add(who)
                    _write(table_of(columns, metadata), part_path(folder, a))
                    state.written[a] = b
                    bar.update(b - a)
                    del columns
                seen_workers = time.monotonic()
    finally:
        state.wall_time_s = time.perf_counter() - state.started
    return {"samples_dir": str(folder), "chunks": len(state.chunks),
            "workers": len(state.workers_ran), "workers_at_start": state.workers_at_start,
            "wall_time_s": state.wall_time_s}


def _write(table, target: Path) -> None:
    import pyarrow.parquet as pq

    tmp = target.with_suffix(".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, target)


def run_in_process(base: dict, dispersions, samples: int, *, seed: int = 0,
                   chunk: int = DEFAULT_CHUNK, model: str = "reduced"):
    """The same chunks in this process, no Dask (the benchmark's baseline; tests): the rows as
    one pyarrow Table, typed as the Parquet files hold them (table_of)."""
    import pyarrow as pa

    return pa.concat_tables([table_of(run_chunk(base, dispersions, seed, a, b, model))
                             for a, b in chunks(samples, chunk)], promote_options="permissive")
