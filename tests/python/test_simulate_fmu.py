"""fmpy's own driver, `simulate_fmu`, on the plant FMU: the way most fmpy users first run an FMU.
Its result must follow the Hammerstein recursion of DESIGN.md §2, written out here in NumPy from
the FMU's declared start values (not from the Rust model)."""

import numpy as np
from fmpy import simulate_fmu

STOP = 2.0


def coefficients(fmu, base):
    """`a[1..]` / `b[1..]` start values, with the unused zero tail dropped."""
    c, i = [], 1
    while f"{base}[{i}]" in fmu.vars:
        c.append(float(fmu.vars[f"{base}[{i}]"].start))
        i += 1
    while c and c[-1] == 0.0:
        c.pop()
    return c


def hammerstein(fmu, u, overrides=None):
    """y(k) for the samples u(k): dead zone (eq. 3), then A(q) (y − y0) = B(q) u_d(t − nk), at
    rest at y0 before the first sample."""
    p = {name: float(fmu.vars[name].start) for name in
         ("deadzone.b_l", "deadzone.b_r", "deadzone.m_l", "deadzone.m_r", "y0")}
    p.update(overrides or {})
    a, b = coefficients(fmu, "a"), coefficients(fmu, "b")
    nk = int(fmu.vars["nk"].start)
    ud = np.where(u > p["deadzone.b_r"], p["deadzone.m_r"] * (u - p["deadzone.b_r"]),
                  np.where(u < p["deadzone.b_l"], p["deadzone.m_l"] * (u - p["deadzone.b_l"]), 0.0))
    dev = np.zeros(len(u))
    for k in range(len(u)):
        acc = -sum(a[i] * dev[k - 1 - i] for i in range(len(a)) if k - 1 - i >= 0)
        acc += sum(b[j] * ud[k - nk - j] for j in range(len(b)) if k - nk - j >= 0)
        dev[k] = acc
    return p["y0"] + dev


def input_table(ts):
    """A 1.5 Hz sine of 3 V: through the dead band and out of both sides, sampled on the grid."""
    t = np.arange(0.0, STOP + ts / 2, ts)
    u = 3.0 * np.sin(2 * np.pi * 1.5 * t)
    return np.array(list(zip(t, u)), dtype=[("time", np.float64), ("u", np.float64)])


def test_simulate_fmu_follows_the_hammerstein_recursion(plant_fmu):
    ts = plant_fmu.ts
    table = input_table(ts)
    res = simulate_fmu(str(plant_fmu.path), stop_time=STOP, output_interval=ts, input=table)
    assert res.dtype.names == ("time", "y")
    np.testing.assert_allclose(res["time"], table["time"], rtol=0, atol=1e-9)
    ref = hammerstein(plant_fmu, table["u"])
    np.testing.assert_allclose(res["y"], ref, rtol=0, atol=1e-12)
    assert np.ptp(ref) > 0.01  # the sine moved the piston by more than 10 mm


def test_simulate_fmu_start_values_reach_the_model(plant_fmu):
    ts = plant_fmu.ts
    table = input_table(ts)
    overrides = {"y0": 0.05, "deadzone.b_r": 1.5}
    res = simulate_fmu(str(plant_fmu.path), stop_time=STOP, output_interval=ts, input=table,
                       start_values=overrides)
    ref = hammerstein(plant_fmu, table["u"], overrides)
    np.testing.assert_allclose(res["y"], ref, rtol=0, atol=1e-12)
    assert np.max(np.abs(ref - hammerstein(plant_fmu, table["u"]))) > 1e-3  # the overrides matter
