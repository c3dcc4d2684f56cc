"""The integrators that fly a mission: the physics (tether_deployer.core) under the mission's
rules (tether_deployer.mission). Above both; neither imports it.

Modules:
    simulate  -- a whole mission in continuous time (solve events), with its summary
    plant     -- the sampled plant stepper (RK4) and run_sampled_mission (the nodes' loop)
    batch     -- many missions at once, vectorized
"""
