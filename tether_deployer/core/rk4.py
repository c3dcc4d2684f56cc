"""The classical fourth-order Runge-Kutta step: the one written form of every fixed-step RK4.

    k1 = f(y), k2 = f(y + h/2 k1), k3 = f(y + h/2 k2), k4 = f(y + h k3)
    y(t + h) = y + h/6 (k1 + 2 (k2 + k3) + k4)

rk4_step takes floats or numpy arrays (h too may be an array: one step length a column, as
core.descent.descend_batch steps its capsules); rk4_step_floats takes a state as a sequence of
plain floats and returns a list (a state of 3 to 6 floats steps about 3x faster as floats than
as a numpy array: flight.plant's control period, core.prediction's propagation). Both do the same
floating-point operations in the same order, so their results agree bit for bit.

Two forms are written out elsewhere, each for a measured reason beside it: flight.plant._rk4_6
(the six full-model states without the loops: they cost about half a lockstep plant step; bound
to rk4_step_floats bit for bit in test_plant) and core.beads_kernel (numba-compiled, the beads
tether's substeps).
"""

from __future__ import annotations


def rk4_step(f, y, h, *args, k1=None):
    """y advanced by h on dy/dt = f(y, *args); k1: f(y, *args) if the caller has it."""
    half = 0.5 * h
    if k1 is None:
        k1 = f(y, *args)
    k2 = f(y + half * k1, *args)
    k3 = f(y + half * k2, *args)
    k4 = f(y + h * k3, *args)
    return y + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_step_floats(f, y, h, *args, k1=None) -> list:
    """rk4_step on a state of plain floats (a list or tuple; f returns a sequence)."""
    half = 0.5 * h
    if k1 is None:
        k1 = f(y, *args)
    k2 = f([a + half * b for a, b in zip(y, k1, strict=True)], *args)
    k3 = f([a + half * b for a, b in zip(y, k2, strict=True)], *args)
    k4 = f([a + h * b for a, b in zip(y, k3, strict=True)], *args)
    sixth = h / 6.0
    return [a + sixth * (b + 2.0 * (c + d) + e)
            for a, b, c, d, e in zip(y, k1, k2, k3, k4, strict=True)]
