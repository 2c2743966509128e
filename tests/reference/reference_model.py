#!/usr/bin/python3
"""An independent implementation of docs/model.md section 2, written from the
text and not from hsd's C++, integrated with fixed-step classical RK4 at a
tiny step. The ctest test `reference_model` runs `hsd simulate` on a
non-nominal parameter set and input and checks that both agree, so a
transcription error in DriveModel::Derivatives cannot hide behind tests that
call the same function.

    reference_model.py HSD_BINARY WORK_DIR
"""
import math
import os
import subprocess
import sys

import numpy as np

# A worn, light rig with every term switched on (values differ from the
# nominal set so that a swapped or dropped coefficient shows).
P = {
    "supply.pressure": 10.0e6, "supply.tank_pressure": 2.0e5,
    "cylinder.piston_area": 2.0e-3, "cylinder.area_ratio": 0.55,
    "cylinder.stroke": 0.3, "cylinder.dead_volume_1": 8.0e-5,
    "cylinder.dead_volume_2": 4.0e-5, "cylinder.bore": 0.05,
    "cylinder.seal_length": 0.015, "fluid.bulk_modulus": 1.3e9 / 10,
    "fluid.density": 870.0, "valve.discharge_coefficient": 0.65,
    "valve.spool_diameter": 5.0e-3, "valve.transition_pressure": 2.0e4,
    "spool.mass": 0.2, "spool.spring_stiffness": 1800.0,
    "spool.damping": 20.0, "spool.force_gain": 0.7, "spool.max_voltage": 8.0,
    "load.mass": 40.0, "load.force": 300.0, "friction.viscous": 800.0,
    "friction.coulomb": 150.0, "friction.stiction": 80.0,
    "friction.stribeck_velocity": 0.02, "friction.seal_coefficient": 0.03,
    "friction.smoothing_velocity": 2.0e-3, "leakage.internal": 3.0e-12,
    "leakage.external": 5.0e-13, "initial.position": 0.12,
    "initial.velocity": 0.0, "initial.pressure_1": 2.5e6,
    "initial.pressure_2": 4.0e6, "initial.spool_position": 0.0,
    "initial.spool_velocity": 0.0,
}


def u_of_t(t):
    """The coil voltage: a 9 V (saturating at 8 V) two-tone signal."""
    return 6.0 * math.sin(2 * math.pi * 2.0 * t) + 3.0 * math.sin(2 * math.pi * 7.0 * t)


def s_root(dp, eps):
    return dp / (dp * dp + eps * eps) ** 0.25


def rhs(u_raw, x):
    xp, vp, p1, p2, xs, vs = x
    ps, pt = P["supply.pressure"], P["supply.tank_pressure"]
    a1 = P["cylinder.piston_area"]
    a2 = P["cylinder.area_ratio"] * a1
    big_l = P["cylinder.stroke"]
    v1 = P["cylinder.dead_volume_1"] + a1 * xp
    v2 = P["cylinder.dead_volume_2"] + a2 * (big_l - xp)
    kq = (P["valve.discharge_coefficient"] * math.pi * P["valve.spool_diameter"]
          * math.sqrt(2 / P["fluid.density"]))
    eps = P["valve.transition_pressure"]
    if xs >= 0:
        q1 = kq * xs * s_root(ps - p1, eps)
        q2 = kq * xs * s_root(p2 - pt, eps)
    else:
        q1 = kq * xs * s_root(p1 - pt, eps)
        q2 = kq * xs * s_root(ps - p2, eps)
    qw1 = P["leakage.internal"] * (p1 - p2)
    qw2 = P["leakage.external"] * p2
    e = P["fluid.bulk_modulus"]
    dp1 = e / v1 * (q1 - a1 * vp - qw1)
    dp2 = e / v2 * (-q2 + a2 * vp + qw1 - qw2)
    a_u = math.pi * P["cylinder.bore"] * P["cylinder.seal_length"]
    f_tu = P["friction.seal_coefficient"] * a_u / 2 * (p1 + p2)
    f_tc = (P["friction.viscous"] * vp
            + (P["friction.coulomb"]
               + P["friction.stiction"] * math.exp(-(vp / P["friction.stribeck_velocity"]) ** 2)
               + f_tu) * math.tanh(vp / P["friction.smoothing_velocity"]))
    acc = (a1 * p1 - a2 * p2 - f_tc - P["load.force"]) / P["load.mass"]
    u = max(-P["spool.max_voltage"], min(P["spool.max_voltage"], u_raw))
    dvs = (0.3 * P["spool.force_gain"] * u - P["spool.spring_stiffness"] * xs
           - P["spool.damping"] * vs) / P["spool.mass"]
    return np.array([vp, acc, dp1, dp2, vs, dvs]), acc


def main(hsd, work):
    os.makedirs(work, exist_ok=True)
    params = os.path.join(work, "reference.toml")
    with open(params, "w") as f:
        for key, value in P.items():
            section, name = key.split(".")
            f.write(f"{section}.{name} = {value!r}\n")
    # The input as a 100 kHz table held between samples, so that hsd and
    # the reference see the same u(t) to within the RK4 step.
    h = 1e-5
    duration = 0.6
    n = int(round(duration / h))
    u_csv = os.path.join(work, "u.csv")
    with open(u_csv, "w") as f:
        f.write("t,u\n")
        for k in range(n + 1):
            f.write(f"{k * h!r},{u_of_t(k * h)!r}\n")
    out = os.path.join(work, "sim.csv")
    subprocess.run([hsd, "simulate", "--params", params, "--input", u_csv,
                    "--rate", "1000", "--rtol", "1e-10", "--atol-scale", "1e-4", "--quiet", "--out", out],
                   check=True)
    sim = np.genfromtxt(out, delimiter=",", names=True)

    x = np.array([P["initial.position"], P["initial.velocity"],
                  P["initial.pressure_1"], P["initial.pressure_2"],
                  P["initial.spool_position"], P["initial.spool_velocity"]])
    ref = {0: x.copy()}
    for k in range(n):
        # The input is held over each step, as in the table hsd reads.
        u = u_of_t(k * h)
        k1, _ = rhs(u, x)
        k2, _ = rhs(u, x + h / 2 * k1)
        k3, _ = rhs(u, x + h / 2 * k2)
        k4, _ = rhs(u, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % 100 == 0:
            ref[k + 1] = x.copy()
    names = ["x_p", "v_p", "p1", "p2", "x_s", "v_s"]
    worst = 0.0
    worst_state = ""
    for row in sim:
        k = int(round(row["t"] / h))
        r = ref[k]
        for i, name in enumerate(names):
            span = max(np.ptp([v[i] for v in ref.values()]), 1e-12)
            err = abs(row[name] - r[i]) / span
            if err > worst:
                worst, worst_state = err, f"{name} at t = {row['t']}"
            if err > 5e-5:
                print(f"reference_model: {name} at t = {row['t']}: hsd {row[name]!r}, "
                      f"reference {r[i]!r} ({err:.2e} of its range)")
                return 1
    # The held 100 kHz input is exact for both, and both integrate far below
    # the tolerance (RK4 at 1e-5 s; CVODES at rtol 1e-10). The worst
    # difference, 6e-6 of the velocity's range, sits at a velocity reversal,
    # where the smoothed friction sign (time constant ~0.5 ms here) makes
    # the solution most sensitive to the integration path; halving the RK4
    # step moves it by the same amount. 5e-5 leaves room for that and still
    # catches any wrong coefficient (those show at 1e-3 and above).
    print(f"reference_model: {len(sim)} rows agree, worst {worst:.2e} of range "
          f"({worst_state})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
