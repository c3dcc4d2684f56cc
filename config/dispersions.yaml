# Dispersions of the delivery (tether-deployer montecarlo --dispersions THIS). One distribution
# per MissionConfig key (docs/interfaces.md); the mean is the config's value unless given.
# distributions: normal (sigma), uniform (low, high), truncated_normal (sigma, low, high).
# Each `source` says where the spread comes from; "assumed" means no published figure was found
# and the value is a designer's placeholder to be replaced.
# A release delay and the sensor errors at the release: config/dispersions_release.yaml (this
# file and those keys, montecarlo.dispersions.CUT_KEYS); the descent's alone (the floor):
# config/dispersions_descent.yaml.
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
  initial_amplitude_deg:
    distribution: normal
    sigma: 1.0
    source: "assumed: the libration left by the deployment; YES2's deployment ended in a swing
      of some 40 deg (Aslanov 2015 after Williams et al. 2009)"
  initial_length_m:
    distribution: normal
    sigma: 200.0
    source: "assumed: the reel's length at the end of the deployment"
  target_amplitude_deg:
    distribution: normal
    sigma: 0.2
    source: "assumed: error of the amplitude estimate that arms the release"
  lambda_m:
    distribution: truncated_normal
    sigma: 10.0
    low: 700.0
    high: 800.0
    source: "assumed: the swing law's gain as the reel realises it (paper's 750 m)"
  reel_rate_max_mps:
    distribution: uniform
    low: 2.8
    high: 3.2
    source: "assumed: the reel motor's rate limit, +-7 percent"
  tether_stiffness_n:
    distribution: truncated_normal
    sigma: 2000.0
    low: 12000.0
    high: 28000.0
    source: "Dyneema fibre modulus some 90-120 GPa by grade (DSM datasheets) on the 0.5 mm
      section (the config's 100 GPa); acts in the full model only"
  tether_damping_n_s:
    distribution: uniform
    low: 5000.0
    high: 15000.0
    source: "assumed: no published figure for the tether's strain-rate damping; full model only"
