"""Optimal control of the reel (CasADi, IPOPT; no ROS): above flight, below reports and cli.

Modules:
    objective -- the two-body perigee of a release in CasADi symbols (bound to core.perigee)
    bound     -- the bound: the largest perigee drop any reel profile gives (issue 26)
"""
