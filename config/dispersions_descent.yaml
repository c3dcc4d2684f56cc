# The descent's dispersions alone (issue 22's floor): the same release for every sample (the
# mission's inputs at the config's values), only what acts after the cut: the capsule's mass,
# its drag coefficient and the atmosphere's density (config/dispersions.yaml's, the same
# sources). No release rule can do better than this footprint.
parameters:
  capsule_mass_kg:
    distribution: truncated_normal
    sigma: 0.25
    low: 5.0
    high: 7.0
    source: "Fotino's mass is given as 6 kg (ESA, YES2 technical facts) and 5.5 kg (Gunter's
      Space Page, YES2); sigma covers the two"
  capsule_drag_coefficient:
    distribution: truncated_normal
    sigma: 0.05
    low: 0.8
    high: 1.05
    source: "sphere in hypersonic continuum flow, modified Newtonian Cd 0.92 (Anderson,
      Hypersonic and High-Temperature Gas Dynamics); the model's one constant Cd stands for
      free-molecular (~2) high up and subsonic (~0.5) low down: sigma assumed"
  atmosphere_density_scale:
    distribution: truncated_normal
    sigma: 0.15
    low: 0.5
    high: 1.5
    source: "assumed: 60-120 km densities vary by some tens of percent with season, latitude and
      solar activity about the US Standard Atmosphere 1976 (its supplements)"
