"""ROS-free physics core of tether_deployer (numpy and scipy only).

Everything here is in SI units (m, s, kg, N, rad). Importing this package never imports rclpy,
so the models can be read, tested and benchmarked on their own. The mission's rules (swing
law, hold, librations, phases, arming and release) are in tether_deployer.mission; the
integrators that fly a mission under them in tether_deployer.flight.

Modules:
    constants  -- Earth's gravitational parameter and radius used throughout
    orbit      -- the mother satellite's Keplerian orbit
    models     -- the reduced (inextensible) and full (viscoelastic) equations of motion
    averaging  -- the energy integral and the averaged amplitude equations of the paper
    perigee    -- release state and perigee of the released capsule (paper's formula, two-body)
    deployment -- the static and the brake-stage deployment laws
    reel       -- a reel with rate, acceleration and length limits (zero-order-hold input)
    config     -- mission configuration: loading, validation, overrides
"""
