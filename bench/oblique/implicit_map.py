#!/usr/bin/env python3
"""Growth per step of a sticking contact's tangential map: the engine's explicit dashpot (verlet, as
gd::stickingGrowth in src/contact/laws.hpp) against the same step with the spring-dashpot taken implicitly
per pair (F_t from the slip velocity at t + dt, corrected by the contact's own change of force, as the normal
dashpot is). Units dt = 1, m_eff / 3.5 = 1: a = 3.5 c_t dt / m_eff, b = 3.5 k_t dt^2 / m_eff. State: slip
velocity, last force, stored spring (xi + v dt/2). Prints the spectral radius of each map.

    /usr/bin/python3 bench/oblique/implicit_map.py
"""
import numpy as np


def step_map(a, b, implicit):
    m = np.zeros((3, 3))
    for k in range(3):
        u, f, s = (1.0 if k == i else 0.0 for i in range(3))
        half = u + 0.5 * f          # after the half kick of the last force
        predicted = half + 0.5 * f  # the engine's predicted velocity at t + dt
        if implicit:
            A = 0.5 * b + a         # k dt/2 + c
            force = (-b * s - A * (predicted - 0.5 * f)) / (1.0 + 0.5 * A)
            v = predicted + 0.5 * (force - f)
        else:
            v = predicted
            force = -b * (s + 0.5 * v) - a * v
        m[:, k] = (half + 0.5 * force, force, s + v)
    return m


def radius(a, b, implicit):
    return max(abs(np.linalg.eigvals(step_map(a, b, implicit))))


bs = (0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 4.0)
print("| a \\ b | " + " | ".join(f"{b:g}" for b in bs) + " |")
print("|---:|" + "---:|" * len(bs))
for a in (0.0, 0.1, 0.5, 1.0, 2.0, 4.0, 10.0):
    print(f"| {a:g} | " + " | ".join(f"{radius(a, b, False):.6f} / {radius(a, b, True):.6f}" for b in bs) + " |")
