"""Which dynamics a mission config asks for: model (reduced, full, beads) and gravity.

The linearised models (core.models) stay what they were for gravity 'linear'; gravity 'exact'
or 'exact_j2' gives the full model in an inertial formulation (core.inertial; J2 at the orbit's
inclination, placed by orbit_inclination_deg and initial_argument_of_latitude_deg); model
'beads' is the lumped-mass tether (core.beads), always at exact gravity (J2 with 'exact_j2').
"""

from __future__ import annotations

from .config import MissionConfig
from .models import make_dynamics

# The keys dynamics_for reads beyond the linearised models' (a plant must be given them all).
FIDELITY_KEYS = ("gravity", "mother_mass_kg", "tether_segments", "tether_linear_density_kg_m",
                 "initial_out_of_plane_deg", "initial_out_of_plane_rate_deg_s",
                 "orbit_inclination_deg", "initial_argument_of_latitude_deg")


def dynamics_for(cfg: MissionConfig, model: str | None = None):
    """The dynamics object of cfg (model overrides cfg.model)."""
    model = model or cfg.model
    j2 = cfg.gravity == "exact_j2"
    if model == "beads":
        from .beads import BeadsDynamics

        return BeadsDynamics.from_config(cfg)
    if cfg.gravity == "linear" or model == "reduced":
        return make_dynamics(model, cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
    from .gravity import OrbitPlane
    from .inertial import ExactFullDynamics

    return ExactFullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg, j2=j2,
                             mother_mass_kg=cfg.mother_mass_kg, plane=OrbitPlane.of(cfg))
