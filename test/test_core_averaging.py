"""The averaged theory (Section III) against series, quadrature and the reduced model."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from tether_deployer.core import averaging as av
from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.simulate import simulate


def test_period_and_energy_rate_match_direct_quadrature():
    """eq. [13] against the integrals of Section III evaluated directly in alpha."""
    eps = 0.02
    for amp in np.radians([10.0, 40.0, 70.0, 85.0]):
        w = -0.75 * math.cos(2.0 * amp)

        def rate(a, w=w):
            return math.sqrt(max(2.0 * (w + 0.75 * math.cos(2.0 * a)), 0.0))

        period = 4.0 * quad(lambda a: 1.0 / rate(a), 0.0, amp, limit=200)[0]
        w_rate = 2.0 * eps / period * 4.0 * quad(rate, 0.0, amp)[0]
        assert av.libration_period(amp) == pytest.approx(period, rel=1e-6)
        x = math.sin(amp) ** 2
        # W = (3/4)(2x - 1), so x' = (2/3) W'
        assert float(av.x_rate_exact(x, eps)) == pytest.approx(2.0 / 3.0 * w_rate, rel=1e-6)


def test_cubic_is_the_series_of_the_exact_rate():
    eps = 0.03
    for x in (1e-3, 1e-2, 5e-2):
        exact, cubic = float(av.x_rate_exact(x, eps)), float(av.x_rate_cubic(x, eps))
        # next term of E/K - (1 - x) is O(x^4): relative error O(x^3)
        assert abs(cubic - exact) / exact < 2.0 * x**3


def test_printed_eq15_decays_and_corrected_grows():
    x = np.linspace(0.05, 0.95, 10)
    assert np.all(av.x_rate_printed_eq15(x, 0.03) < 0.0)
    assert np.all(av.x_rate_cubic(x, 0.03) > 0.0)
    assert np.all(av.x_rate_exact(x, 0.03) > 0.0)


def test_closed_form_eq16_inverts_the_cubic():
    eps, x0 = 0.03, math.sin(math.radians(40.0)) ** 2
    sol = solve_ivp(lambda _t, x: av.x_rate_cubic(x, eps), (0.0, 15.0), [x0], rtol=1e-12,
                    atol=1e-14, dense_output=True)
    for theta in (2.0, 7.0, 15.0):
        x = float(sol.sol(theta)[0])
        assert float(av.closed_form_theta(x, x0, eps)) == pytest.approx(theta, rel=1e-8)
    closed = av.amplitude_history(np.linspace(0, 15, 6), math.radians(40.0), eps, "closed")
    cubic = av.amplitude_history(np.linspace(0, 15, 6), math.radians(40.0), eps, "cubic")
    assert np.allclose(closed, cubic, atol=1e-9)


def librations_averaged_amplitude(result, limit_deg=70.0):
    """(theta, amplitude [deg]) of the reduced model averaged over each complete libration:
    the mean of x = sin^2 alpha + alpha'^2/3 between turning points k and k+2, at their middle."""
    cfg = result.config
    omega = cfg.orbit.mean_motion_rad_s
    x = np.sin(result.alpha_rad) ** 2 + (result.alpha_rate_rad_s / omega) ** 2 / 3.0
    tps = [p["theta_rad"] for p in result.turning_points]
    theta, amp = [0.0], [cfg.initial_amplitude_deg]
    for a, b in zip(tps[:-2], tps[2:], strict=True):
        grid = np.linspace(a, b, 400)
        xm = np.trapezoid(np.interp(grid, result.theta_rad, x), grid) / (b - a)
        value = math.degrees(math.asin(math.sqrt(min(xm, 1.0))))
        if value > limit_deg:
            break
        theta.append(0.5 * (a + b))
        amp.append(value)
    return np.array(theta), np.array(amp)


def deviation(lambda_m, law):
    cfg = MissionConfig(model="reduced", lambda_m=lambda_m, target_amplitude_deg=89.0,
                        time_limit_orbits=30.0)
    theta, amp = librations_averaged_amplitude(simulate(cfg))
    assert amp[-1] > 60.0  # the comparison reaches close to 70 deg
    eps = lambda_m / (cfg.initial_length_m + lambda_m * cfg.initial_amplitude_rad)
    predicted = np.degrees(av.amplitude_history(theta, cfg.initial_amplitude_rad, eps, law))
    return float(np.max(np.abs(predicted - amp)))


def test_reduced_model_follows_exact_averaged_equation_within_1_deg():
    """First-order averaging: the error is O(eps). For eps = lambda / l0 = 0.01 (lambda 250 m on
    25 km) the exact averaged equation holds to 1 deg up to 70 deg; the cubic strays further."""
    exact = deviation(250.0, "exact")
    cubic = deviation(250.0, "cubic")
    assert exact < 1.0
    assert cubic > exact
    # the error of averaging grows with eps: the paper's lambda = 750 m (eps = 0.029) strays more
    assert deviation(750.0, "exact") > 1.5 * exact
