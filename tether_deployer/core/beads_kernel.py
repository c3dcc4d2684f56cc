"""core.beads' right-hand side compiled with numba: the same equations, written as loops.

BeadsDynamics.derivatives_numpy is the readable, vectorised form; this is the one the
integrators call (about 30 times faster for N = 20). test_core_beads checks that the two agree
to rounding. Without numba (an install without it) BeadsDynamics falls back to the numpy form.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FIXED = 11


@njit(cache=True)
def _gravity(x, y, z, mu, j2k, qx, qy, qz):
    """core.gravity.gravity_mps2 (j2k = (3/2) J2 R_E^2; (qx, qy, qz) the polar axis)."""
    r2 = x * x + y * y + z * z
    g = mu / (r2 * math.sqrt(r2))
    if j2k == 0.0:
        return -g * x, -g * y, -g * z
    k = j2k / r2
    zp = x * qx + y * qy + z * qz
    radial = -g * (1.0 + k * (1.0 - 5.0 * zp * zp / r2))
    polar = -2.0 * g * k * zp
    return radial * x + polar * qx, radial * y + polar * qy, radial * z + polar * qz


@njit(cache=True)
def beads_rhs(y, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane):
    # the polar axis in the orbital frame at the argument of latitude of theta (OrbitPlane.axis;
    # plane = (sin i, cos i, u0, theta0, du/dtheta), BeadsDynamics._kernel_args)
    si, ci, u0, th0, u_rate = plane
    u = u0 + (y[0] - th0) * u_rate
    qx, qy, qz = si * math.sin(u), si * math.cos(u), ci
    n = y.shape[0]
    k = (n - FIXED) // 6
    alpha, alpha_rate, length, length_rate = y[1], y[2], y[3], y[4]
    r, r_dot, h, beta, beta_rate = y[6], y[7], y[8], y[9], y[10]
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    el = (cb * ca, cb * sa, sb)
    ea_ = (-sa, ca, 0.0)
    eb = (-sb * ca, -sb * sa, cb)
    m = k + 2
    px = np.zeros(m)
    py = np.zeros(m)
    pz = np.zeros(m)
    vx = np.zeros(m)
    vy = np.zeros(m)
    vz = np.zeros(m)
    base = FIXED + 3 * k
    for i in range(k):
        a, b = FIXED + 3 * i, base + 3 * i
        px[i + 1], py[i + 1], pz[i + 1] = y[a], y[a + 1], y[a + 2]
        vx[i + 1], vy[i + 1], vz[i + 1] = y[b], y[b + 1], y[b + 2]
    px[m - 1], py[m - 1], pz[m - 1] = -length * el[0], -length * el[1], -length * el[2]
    for j in range(3):
        v = -length_rate * el[j] - length * (alpha_rate * cb * ea_[j] + beta_rate * eb[j])
        if j == 0:
            vx[m - 1] = v
        elif j == 1:
            vy[m - 1] = v
        else:
            vz[m - 1] = v
    fx = np.zeros(m)
    fy = np.zeros(m)
    fz = np.zeros(m)
    l1 = y[5] - k * ls
    for s in range(k + 1):
        dx, dy, dz = px[s + 1] - px[s], py[s + 1] - py[s], pz[s + 1] - pz[s]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        rest = l1 if s == 0 else ls
        if d <= rest:
            continue
        rate = (dx * (vx[s + 1] - vx[s]) + dy * (vy[s + 1] - vy[s])
                + dz * (vz[s + 1] - vz[s])) / d
        rest_rate = reel_rate if s == 0 else 0.0
        t = ea * (d - rest) / rest + c * (rate * rest - d * rest_rate) / (rest * rest)
        if t <= 0.0:
            continue
        t /= d
        fx[s] += t * dx
        fy[s] += t * dy
        fz[s] += t * dz
        fx[s + 1] -= t * dx
        fy[s + 1] -= t * dy
        fz[s + 1] -= t * dz
    w = h / (r * r)
    gmx, gmy, gmz = _gravity(r, 0.0, 0.0, mu, j2k, qx, qy, qz)
    # the mother moves in its plane (gmz turns the plane: left out of its motion, see
    # core.gravity); the nodes' accelerations are relative to its whole gravity
    amx, amy, amz = gmx + fx[0] * inv_mm, gmy + fy[0] * inv_mm, gmz + fz[0] * inv_mm
    r_ddot = r * w * w + amx
    h_dot = r * amy
    w_dot = (h_dot - 2.0 * r * r_dot * w) / (r * r)
    out = np.empty(n)
    cap = (0.0, 0.0, 0.0)
    for i in range(1, m):
        rest_in = l1 if i == 1 else ls
        if i == m - 1:
            mass = mc + 0.5 * rho * rest_in
        else:
            mass = 0.5 * rho * (rest_in + ls)
        gx, gy, gz = _gravity(r + px[i], py[i], pz[i], mu, j2k, qx, qy, qz)
        ax = gx - amx + fx[i] / mass
        ay = gy - amy + fy[i] / mass
        az = gz - amz + fz[i] / mass
        if i == 1 and rho > 0.0 and reel_rate != 0.0:
            q = 0.5 * rho * reel_rate / mass
            ax -= q * (vx[1] - w * py[1])
            ay -= q * (vy[1] + w * px[1])
            az -= q * vz[1]
        ax += 2.0 * w * vy[i] + w_dot * py[i] + w * w * px[i]
        ay += -2.0 * w * vx[i] - w_dot * px[i] + w * w * py[i]
        if i == m - 1:
            cap = (ax, ay, az)
        else:
            out[base + 3 * (i - 1)] = ax
            out[base + 3 * (i - 1) + 1] = ay
            out[base + 3 * (i - 1) + 2] = az
            out[FIXED + 3 * (i - 1)] = vx[i]
            out[FIXED + 3 * (i - 1) + 1] = vy[i]
            out[FIXED + 3 * (i - 1) + 2] = vz[i]
    sx, sy, sz = -cap[0], -cap[1], -cap[2]
    out[0] = w
    out[1] = alpha_rate
    out[2] = ((sx * ea_[0] + sy * ea_[1] - 2.0 * length_rate * alpha_rate * cb
               + 2.0 * length * alpha_rate * beta_rate * sb) / (length * cb))
    out[3] = length_rate
    out[4] = (sx * el[0] + sy * el[1] + sz * el[2]
              + length * (beta_rate * beta_rate + alpha_rate * alpha_rate * cb * cb))
    out[5] = reel_rate
    out[6] = r_dot
    out[7] = r_ddot
    out[8] = h_dot
    out[9] = beta_rate
    out[10] = ((sx * eb[0] + sy * eb[1] + sz * eb[2] - 2.0 * length_rate * beta_rate
                - length * alpha_rate * alpha_rate * sb * cb) / length)
    return out


@njit(cache=True)
def beads_jacobian(y, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane):
    """d(beads_rhs)/dy by forward differences at fixed reel rate (for the stiff integrator's
    Newton iteration, which needs it only approximately)."""
    n = y.shape[0]
    f0 = beads_rhs(y, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
    jac = np.empty((n, n))
    yy = y.copy()
    for j in range(n):
        h = 1e-7 * max(abs(y[j]), 1.0)
        yy[j] = y[j] + h
        f1 = beads_rhs(yy, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
        yy[j] = y[j]
        for i in range(n):
            jac[i, j] = (f1[i] - f0[i]) / h
    return jac


@njit(cache=True)
def beads_advance(y, reel_rate, h, n, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane):
    """n classical RK4 steps of h / n at a constant reel rate (the plant's and simulate's
    zero-order hold over one step)."""
    dt = h / n
    y = y.copy()
    for _ in range(n):
        k1 = beads_rhs(y, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
        k2 = beads_rhs(y + 0.5 * dt * k1, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
        k3 = beads_rhs(y + 0.5 * dt * k2, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
        k4 = beads_rhs(y + dt * k3, reel_rate, ls, rho, ea, c, mc, mu, j2k, inv_mm, plane)
        y += dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
    return y


@njit(cache=True)
def reel_tension(y, reel_rate, ls, ea, c):
    """Tension of the segment at the reel [N] (BeadsDynamics.segment_tensions' first)."""
    k = (y.shape[0] - FIXED) // 6
    alpha, length, beta = y[1], y[3], y[9]
    if k > 0:
        x, yy, z = y[FIXED], y[FIXED + 1], y[FIXED + 2]
        base = FIXED + 3 * k
        u, v, w = y[base], y[base + 1], y[base + 2]
    else:
        ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
        x, yy, z = -length * cb * ca, -length * cb * sa, -length * sb
        ar, br, lr = y[2], y[10], y[4]
        u = -lr * cb * ca - length * (ar * cb * -sa + br * -sb * ca)
        v = -lr * cb * sa - length * (ar * cb * ca + br * -sb * sa)
        w = -lr * sb - length * (br * cb)
    d = math.sqrt(x * x + yy * yy + z * z)
    rest = y[5] - k * ls
    if d <= rest:
        return 0.0
    rate = (x * u + yy * v + z * w) / d
    t = ea * (d - rest) / rest + c * (rate * rest - d * reel_rate) / (rest * rest)
    return t if t > 0.0 else 0.0
