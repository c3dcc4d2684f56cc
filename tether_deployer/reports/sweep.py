"""`tether-deployer sweep`: a full-factorial grid of missions, a CSV of their outcomes, and plots.

The reduced model runs through the batch integrator (flight/batch.py), all missions at once; the
full model runs `flight.simulate.simulate` mission by mission over a pool of two processes.
Writes into out_dir:

  sweep.csv              one row per mission: the varied keys, status, release amplitude [deg],
                         release true anomaly [rad], delta_h_m (the paper's formula),
                         perigee_altitude_m (two-body), orbits (to the release or the end)
  sweep_<key>.png        release amplitude and perigee change against each varied key (one line
                         per combination of the other keys' values)
"""

from __future__ import annotations

import csv
import itertools
import math
import multiprocessing
import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..core.config import MissionConfig, coerce
from ..flight import batch
from ..flight.simulate import simulate

MAX_MISSIONS = 200_000
FULL_MODEL_WORKERS = 2
RESULT_COLUMNS = ("status", "release_amplitude_deg", "release_theta_rad", "delta_h_m",
                  "perigee_altitude_m", "orbits")
MAX_LEGEND_LINES = 8


def parse_vary(item: str, cfg: MissionConfig | None = None) -> tuple[str, float, float, int]:
    """'KEY=START:STOP:N' from the command line; with cfg, its values are checked over cfg too.
    Errors name the item."""
    key, sep, spec = item.partition("=")
    parts = spec.split(":")
    if not sep or not key.strip() or len(parts) != 3:
        raise ValueError(f"--vary {item!r}: expected KEY=START:STOP:N")
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ValueError(f"--vary {item!r}: expected numbers START:STOP and a whole N") from None
    vary = (key.strip(), start, stop, n)
    if cfg is not None:
        try:
            grid(cfg, [vary])
        except ValueError as exc:
            raise ValueError(f"--vary {item!r}: {exc}") from None
    return vary


def grid(cfg: MissionConfig, varies) -> tuple[list[str], list[tuple], list[MissionConfig]]:
    """(keys, value rows, configs) of the full-factorial grid; errors name the key."""
    varies = list(varies)
    if not varies:
        raise ValueError("vary: give at least one KEY=START:STOP:N")
    keys = []
    for entry in varies:
        try:
            key, start, stop, n = entry
        except (TypeError, ValueError):
            raise ValueError(f"vary: expected (key, start, stop, n), got {entry!r}") from None
        coerce(key, 0)  # unknown keys: "KEY: unknown parameter (known: ...)"
        if key == "model" or isinstance(getattr(cfg, key), str):
            raise ValueError(f"{key}: cannot be varied (use --model)")
        if key in keys:
            raise ValueError(f"{key}: varied twice")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"{key}: the number of values must be a whole number >= 1, got {n!r}")
        for value in (start, stop):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or (
                    not math.isfinite(value)):
                raise ValueError(f"{key}: start and stop must be finite numbers, got {value!r}")
        keys.append(key)
    # The cap on the counts alone, before any axis is built (N = 1e9 is 8 GB of linspace).
    total = math.prod(int(entry[3]) for entry in varies)
    if total > MAX_MISSIONS:
        raise ValueError(f"vary: the grid has {total:,} missions, more than {MAX_MISSIONS:,}")
    axes = [[coerce(key, float(v)) for v in np.linspace(start, stop, int(n))]
            for key, start, stop, n in varies]
    rows = list(itertools.product(*axes))
    columns = {key: [row[j] for row in rows] for j, key in enumerate(keys)}
    return keys, rows, batch.missions(cfg, columns)


def _full_row(cfg: MissionConfig) -> dict:
    summary = simulate(cfg, "full").summary()
    release = summary["release"] or {}
    return {"status": summary["status"],
            "release_amplitude_deg": release.get("amplitude_deg", math.nan),
            "release_theta_rad": release.get("theta_rad", math.nan),
            "delta_h_m": release.get("delta_h_m", math.nan),
            "perigee_altitude_m": release.get("perigee_altitude_m", math.nan),
            "orbits": summary["orbits"]}


def run(configs: list[MissionConfig], model: str) -> list[dict]:
    """One result row (RESULT_COLUMNS) per mission."""
    if model == "reduced":
        result = batch.simulate_batch(configs)
        return [{name: result.record(i)[name] for name in RESULT_COLUMNS}
                for i in range(len(configs))]
    if model == "full":
        if len(configs) == 1:
            return [_full_row(configs[0])]
        context = multiprocessing.get_context("fork") if os.name == "posix" else None
        with ProcessPoolExecutor(FULL_MODEL_WORKERS, mp_context=context) as pool:
            return list(pool.map(_full_row, configs))
    raise ValueError(f"model: must be 'reduced' or 'full', got {model!r}")


def _cell(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)):
        return str(value)
    return "" if math.isnan(value) else repr(float(value))


def write_csv(path: Path, keys: list[str], rows: list[tuple], results: list[dict]) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*keys, *RESULT_COLUMNS])
        for values, result in zip(rows, results, strict=True):
            writer.writerow([_cell(v) for v in values] + [_cell(result[c]) for c in RESULT_COLUMNS])


def plots(out: Path, keys: list[str], rows: list[tuple], results: list[dict], model: str
          ) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = np.array(rows, dtype=float)
    amplitude = np.array([r["release_amplitude_deg"] for r in results], dtype=float)
    delta_h = np.array([r["delta_h_m"] for r in results], dtype=float) * 1e-3
    paths = []
    for j, key in enumerate(keys):
        others = [k for k in range(len(keys)) if k != j]
        groups: dict[tuple, list[int]] = {}
        for i, row in enumerate(rows):
            groups.setdefault(tuple(row[k] for k in others), []).append(i)
        fig, axes = plt.subplots(2, 1, figsize=(8, 6.5), dpi=100, sharex=True)
        for label, idx in groups.items():
            idx = sorted(idx, key=lambda i: values[i, j])
            text = ", ".join(f"{keys[k]} = {v:g}" for k, v in zip(others, label, strict=True))
            show = len(groups) <= MAX_LEGEND_LINES and text
            style = {"marker": "o", "ms": 3, "lw": 1.0 if show or len(groups) == 1 else 0.5}
            axes[0].plot(values[idx, j], amplitude[idx], label=text if show else None, **style)
            axes[1].plot(values[idx, j], delta_h[idx], **style)
        axes[0].set_ylabel("amplitude at release [deg]")
        axes[1].set_ylabel("perigee change [km]\n(paper's formula)")
        axes[1].set_xlabel(key)
        counts = Counter(r["status"] for r in results)
        axes[0].set_title(f"{len(results)} missions, {model} model: "
                          + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
        for ax in axes:
            ax.grid(True, alpha=0.3)
        if axes[0].get_legend_handles_labels()[0]:
            axes[0].legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / f"sweep_{key}.png"
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def sweep(cfg: MissionConfig, varies, out_dir: str | Path, model: str = "reduced") -> dict:
    """Run the full-factorial grid of varies [(key, start, stop, n), ...] over cfg; write
    sweep.csv and the plots into out_dir. Returns a summary (counts, paths, wall time)."""
    if model not in ("reduced", "full"):
        raise ValueError(f"model: must be 'reduced' or 'full', got {model!r}")
    keys, rows, configs = grid(cfg, varies)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results = run(configs, model)
    wall = time.perf_counter() - start
    csv_path = out / "sweep.csv"
    write_csv(csv_path, keys, rows, results)
    pngs = plots(out, keys, rows, results, model)
    return {"model": model, "missions": len(configs), "varied": keys,
            "statuses": dict(Counter(r["status"] for r in results)),
            "wall_time_s": wall, "csv": str(csv_path), "plots": [str(p) for p in pngs]}

