"""core.rk4: the one RK4 step. Its order (the global error falls 16x when h halves, against the
exact solution of a harmonic oscillator), and its two forms (numpy arrays, plain floats) give the
same numbers bit for bit, so each fixed-step integrator that calls one of them steps the same."""

import math

import numpy as np

from tether_deployer.core.rk4 import rk4_step, rk4_step_floats


def _oscillator(y, omega):
    return np.array([y[1], -omega * omega * y[0]])


def test_rk4_is_fourth_order_on_a_harmonic_oscillator():
    omega, t_end = 2.0, 3.0
    errors = []
    for n in (50, 100, 200):
        h, y = t_end / n, np.array([1.0, 0.0])
        for _ in range(n):
            y = rk4_step(_oscillator, y, h, omega)
        errors.append(math.hypot(y[0] - math.cos(omega * t_end),
                                 y[1] + omega * math.sin(omega * t_end)))
    for coarse, fine in zip(errors, errors[1:], strict=False):
        assert 14.0 < coarse / fine < 18.0, errors  # 2**4 = 16


def test_the_float_form_and_the_array_form_agree_bit_for_bit():
    rng = np.random.default_rng(3)

    def f(y, k):
        return [y[1], -k * math.sin(y[0]) + 0.1 * y[2], y[0] * y[1]]

    for _ in range(200):
        y, k, h = list(rng.normal(size=3)), rng.uniform(0.1, 5.0), rng.uniform(1e-3, 1.0)
        floats = rk4_step_floats(f, y, h, k)
        array = rk4_step(lambda s, kk: np.array(f(list(s), kk)), np.array(y), h, k)
        assert floats == array.tolist()


def test_a_given_first_slope_is_used_and_a_scalar_state_steps():
    calls = []

    def f(y):
        calls.append(y)
        return -y

    got = rk4_step(f, 1.0, 0.1, k1=-1.0)
    assert len(calls) == 3 and got == rk4_step(lambda y: -y, 1.0, 0.1)
    assert abs(got - math.exp(-0.1)) < 1e-7
