"""Study 6: does the swing law still work on a real tether? (issue 15)

The default mission on the beads model (core.beads: N = 20 lumped masses, 0.5 mm Dyneema at
1.9e-4 kg/m, so 4.75 kg of tether on 25 km against the 6 kg capsule) against the massless full
model, at linear and exact gravity; the target amplitude against the tether's slack; the
convergence in the number of segments. The tether's shape is watched through
core.beads.observers on every 0.5 s step of simulate's fixed-step integration.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core import beads
from ..core.config import MissionConfig
from ..core.fidelity import dynamics_for
from ..core.tables import markdown_table as _table
from ..flight.simulate import simulate

BASE = MissionConfig()
KM = 1e-3


class ShapeWatch:
    """Extremes of the tether's shape over a run: bow (the largest distance of a node from the
    mother-capsule chord, over the chord's length), out-of-plane angle of the capsule and of the
    nodes (z / distance), the most segments slack at once; and snapshots for the figure."""

    def __init__(self, dyn, every: int = 40):
        self.dyn, self.every, self.count = dyn, every, 0
        self.bow = self.out_capsule = self.out_nodes = 0.0
        self.slack_segments = 0
        self.snapshots: list[tuple[float, np.ndarray, int]] = []  # theta, shape, slack count

    def __call__(self, y) -> None:
        self.count += 1
        if self.count % self.every:
            return
        pos = self.dyn.shape(y)
        chord = pos[-1]
        length = float(np.linalg.norm(chord))
        unit = chord / length
        inner = pos[1:-1]
        if len(inner):
            off = inner - np.outer(inner @ unit, unit)
            self.bow = max(self.bow, float(np.max(np.linalg.norm(off, axis=1))) / length)
            dist = np.linalg.norm(inner, axis=1)
            self.out_nodes = max(self.out_nodes, float(np.max(np.abs(inner[:, 2]) / dist)))
        self.out_capsule = max(self.out_capsule, abs(float(y[9])))
        tension = self.dyn.segment_tensions(y, 0.0)[0]
        slack = int(np.sum(tension == 0.0))
        self.slack_segments = max(self.slack_segments, slack)
        bunched = 2 * slack >= len(tension)  # half the segments slack or more
        if self.count % (self.every * 25) == 0 or (bunched and len(self.snapshots) < 600):
            self.snapshots.append((float(y[0]), pos.copy(), slack))


def watched_run(cfg: MissionConfig):
    """simulate(cfg) with the shape watched (beads) -> (summary, ShapeWatch or None)."""
    watch = ShapeWatch(dynamics_for(cfg)) if cfg.model == "beads" else None
    if watch is not None:
        beads.observers.append(watch)
    try:
        summary = simulate(cfg).summary()
    finally:
        if watch is not None:
            beads.observers.remove(watch)
    return summary, watch


def _row(name: str, s: dict, watch) -> list:
    rel, hold = s.get("release"), s.get("hold")
    slack = s.get("slack") or {}
    return [name, s["status"], f"{hold['time_s']:.0f}" if hold else "-",
            f"{rel['time_s']:.0f}" if rel else "-",
            f"{rel['amplitude_deg']:.1f}" if rel else "-", f"{s['amplitude_max_deg']:.1f}",
            f"{rel['delta_h_two_body_m'] * KM:.1f}" if rel else "-",
            f"{slack.get('episodes', 0)} / {slack.get('total_s', 0.0):.0f}",
            f"{100 * watch.bow:.2f}" if watch else "-",
            f"{math.degrees(watch.out_capsule):.2f}" if watch else "-",
            f"{watch.slack_segments}" if watch else "-"]


HEAD = ["case", "status", "hold [s]", "release [s]", "amplitude at release [deg]",
        "largest amplitude estimate [deg]", "dh, two-body [km]", "slack at the reel: episodes / s",
        "largest bow [% of l]", "largest out-of-plane [deg]", "most slack segments"]


def beads_study(out: Path, segments=(5, 10, 20, 40)) -> tuple[str, dict]:
    rows, data, watches = [], {}, {}
    cases = [("full model, massless, linear gravity", BASE),
             ("full model, massless, exact gravity", BASE.replace(gravity="exact")),
             ("beads N = 20, 1.9e-4 kg/m", BASE.replace(model="beads")),
             ("beads N = 20, 1.9e-4 kg/m, 5 deg out of plane",
              BASE.replace(model="beads", initial_out_of_plane_deg=5.0))]
    for name, cfg in cases:
        s, watch = watched_run(cfg)
        rows.append(_row(name, s, watch))
        data[name] = s
        watches[name] = watch
    targets = []
    for target in (55.0, 60.0, 65.0, 70.0, 74.5):
        s, watch = watched_run(BASE.replace(model="beads", target_amplitude_deg=target))
        targets.append(_row(f"beads N = 20, target {target:g} deg", s, watch))
        data[f"target {target:g}"] = s
    convergence = []
    for n in segments:
        s, watch = watched_run(BASE.replace(model="beads", tether_segments=n))
        convergence.append(_row(f"beads N = {n}", s, watch))
        data[f"N = {n}"] = s
    taut = []  # the recommended target, converged?
    for n in segments:
        s, watch = watched_run(BASE.replace(model="beads", tether_segments=n,
                                            target_amplitude_deg=65.0))
        taut.append(_row(f"beads N = {n}, target 65 deg", s, watch))
        data[f"N = {n}, target 65"] = s
    _plot_shapes(watches["beads N = 20, 1.9e-4 kg/m"], out)
    text = ("## 7. A real tether: the beads model (core.beads)\n\n"
            "The default mission on 20 lumped masses (0.5 mm Dyneema, 1.9e-4 kg/m: 4.75 kg of "
            "tether on 25 km against the 6 kg capsule), exact gravity, against the massless "
            "full model. Slack: the reel's segment (the tension the reel feels); bow: a node's "
            "largest distance from the mother-capsule chord; the shape sampled every 20 s.\n\n"
            + _table(HEAD, rows) + "\n### The target against slack (beads N = 20)\n\n"
            + _table(HEAD, targets) + "\n### Convergence in the number of segments\n\n"
            + _table(HEAD, convergence)
            + "\n### Convergence in the number of segments at a taut target (65 deg)\n\n"
            + _table(HEAD, taut)
            + "\n`beads_shape.png`: the tether in the orbital frame (N = 20, target 74.5 "
              "deg), sampled while no segment is slack, and while half of them or more are.\n")
    return text, data


def _plot_shapes(watch, out: Path) -> None:
    if watch is None or not watch.snapshots:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 5), dpi=100)
    half = len(watch.snapshots[0][1]) // 2
    taut = [s for s in watch.snapshots if not s[2]][::3][:12]
    slack = [s for s in watch.snapshots if s[2] >= half]
    slack = slack[::max(1, len(slack) // 12)][:12]
    for ax, group, title in ((axes[0], taut, "no segment slack"),
                             (axes[1], slack, "half the segments or more slack (bunched)")):
        for theta, pos, _n in group:
            ax.plot(pos[:, 1] * KM, pos[:, 0] * KM, ".-", lw=0.7, ms=2,
                    label=f"theta {theta:.2f} rad")
        ax.set_xlabel("along-track [km]")
        ax.set_ylabel("radial [km] (mother at 0)")
        ax.set_title(title + (" (none)" if not group else ""), fontsize=9)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        if group:
            ax.legend(fontsize=6)
    fig.suptitle("beads N = 20, default mission (flight.simulate)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "beads_shape.png")
    plt.close(fig)


if __name__ == "__main__":
    import sys

    target = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/beads_study")
    target.mkdir(parents=True, exist_ok=True)
    print(beads_study(target)[0])
