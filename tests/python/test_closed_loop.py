"""The two FMUs closed Gauss-Seidel in fmpy: step responses per mode and distance, sample-for-sample
equality with the native Rust loop (examples/native_loop.rs), sub-steps, calculated parameters."""

import numpy as np
import pytest

from epa_fmu import Loop, native_loop, start, stepinfo

DURATION = 3.0
STEPS_M = [0.025, 0.05, 0.1, 0.2]
MODES = ["PP", "NGIDZ", "FFIDZ"]
# A band that covers PP's stall error on the default model, so the FFIDZ feed-forward engages.
WIDE_BAND = {"e_se": 0.03}


def run_loop(ctrl_fmu, plant_fmu, mode, step, ctrl_params=None):
    loop = Loop(ctrl_fmu, plant_fmu, mode, ctrl_params=ctrl_params)
    n = int(round(DURATION / loop.ts)) + 1
    res = loop.run(step, n)
    loop.free()
    return res


@pytest.fixture(scope="module")
def runs(ctrl_fmu, plant_fmu):
    out = {}
    for mode in MODES:
        for step in STEPS_M:
            out[mode, step] = run_loop(ctrl_fmu, plant_fmu, mode, step)
    for step in STEPS_M:
        out["FFIDZ-wide", step] = run_loop(ctrl_fmu, plant_fmu, "FFIDZ", step, WIDE_BAND)
    return out


def two_pole_rise(zeta, wn):
    """10–90 % rise time of the continuous step response with real poles −ωn (ζ ∓ √(ζ² − 1))."""
    r = np.sqrt(zeta * zeta - 1.0)
    p1, p2 = wn * (zeta - r), wn * (zeta + r)
    t = np.linspace(0.0, 20.0 / p1, 400001)
    y = 1.0 - (p2 * np.exp(-p1 * t) - p1 * np.exp(-p2 * t)) / (p2 - p1)
    return t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]


def exact_integrator(fmu):
    """The default model with its integrator root put exactly at z = 1 (a_3 = −1 − a_1 − a_2, so
    A(1) = 0 to rounding), set in both FMUs. The shipped model is identified with A(1) held at 0
    already, so this only guards the test against a model file identified freely (--free-arx): its
    root lies a hair outside (1.0005), the model then drifts away from y0 at ≈ 0.05 /s × (y − y0)
    with the valve in its dead band, and where a stalled loop ends within the 3 s window depends on
    when that drift carries it across the target. With the exact integrator a stall is a stall."""
    a1, a2 = (float(fmu.vars[f"a[{i}]"].start) for i in (1, 2))
    return {"a[3]": -1.0 - a1 - a2}


@pytest.fixture(scope="module")
def stall_runs(ctrl_fmu, plant_fmu):
    out = {}
    for step in STEPS_M:
        for key, mode, extra in [("PP", "PP", {}), ("NGIDZ", "NGIDZ", {}), ("FFIDZ", "FFIDZ", {}), ("FFIDZ-wide", "FFIDZ", WIDE_BAND)]:
            loop = Loop(ctrl_fmu, plant_fmu, mode, ctrl_params={**exact_integrator(ctrl_fmu), **extra},
                        plant_params=exact_integrator(plant_fmu))
            out[key, step] = loop.run(step, int(round(DURATION / loop.ts)) + 1)
            loop.free()
    return out


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("step", STEPS_M)
def test_fmpy_loop_equals_native_loop(runs, mode, step):
    fmu = runs[mode, step]
    nat = native_loop(mode, step, DURATION)
    assert len(nat["time"]) == len(fmu["time"])
    np.testing.assert_allclose(fmu["time"], nat["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fmu["y"], nat["y"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fmu["u"], nat["u"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("step", [0.025, 0.2])
def test_fmpy_loop_equals_native_loop_with_parameters_set(runs, step):
    nat = native_loop("FFIDZ", step, DURATION, sets=WIDE_BAND.items())
    np.testing.assert_allclose(runs["FFIDZ-wide", step]["y"], nat["y"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("step", STEPS_M)
def test_step_metrics_are_sane(runs, ctrl_fmu, step):
    u_max = float(ctrl_fmu.vars["u_max"].start)
    for key in MODES + ["FFIDZ-wide"]:
        r = runs[key, step]
        assert np.all(np.isfinite(r["y"])) and np.all(np.abs(r["u"]) <= u_max + 1e-12), key
        m = stepinfo(r["time"], r["y"], r_final=step)
        # Gets most of the way (PP stalls in the dead band, a few mm short at most), without
        # overshoot beyond 5 % of the step.
        assert m["yf"] >= step - 0.01 and np.max(r["y"]) <= step * 1.05 + 1e-12, (key, m)


@pytest.mark.parametrize("step", STEPS_M)
def test_dead_band_stall_and_its_compensation(stall_runs, step):
    metrics = {key: stepinfo(r["time"], r["y"], r_final=step) for key, r in
               ((k, stall_runs[k, step]) for k in MODES + ["FFIDZ-wide"])}
    ng = metrics["NGIDZ"]
    # On its own model, the inverse dead-zone cancels the nonlinearity: the linear design is reached.
    assert ng["sse_mm"] < 0.5, ng
    # The default design (tuned on the virtual rig, ωn = 9 rad/s, ζ = 2: DEFAULT_WN and DEFAULT_ZETA
    # in src/control/spec.rs) rises as the continuous two-pole response of those poles, to within a
    # sample (10 ms).
    want = two_pole_rise(2.0, 9.0)
    assert abs(ng["rise_s"] - want) < 0.01 and ng["settling_s"] < 3.0 and ng["overshoot_pct"] < 5.0, (ng, want)
    pp, ff, ffw = metrics["PP"], metrics["FFIDZ"], metrics["FFIDZ-wide"]
    # PP stalls in the dead-zone short of the target.
    assert pp["sse_mm"] > 1.0 and pp["yf"] < step, pp
    # FFIDZ never does worse than PP (the paper's ordering on the rig: tests/experiment_paper.rs).
    assert ff["sse_mm"] <= pp["sse_mm"] + 1e-9, (ff, pp)
    assert ffw["sse_mm"] < pp["sse_mm"], (ffw, pp)


def test_substeps_equal_repeated_steps(plant_fmu, ctrl_fmu):
    """doStep(t, 3·Ts) with u held is three doStep(t, Ts)."""
    a, b = plant_fmu.instance("a"), plant_fmu.instance("b")
    for s in (a, b):
        start(s, plant_fmu)
    ts, vr = plant_fmu.ts, plant_fmu.vr
    ya, yb = [], []
    for k in range(20):
        u = 3.0 * np.sin(0.7 * k) + 1.0
        a.setReal([vr["u"]], [u])
        b.setReal([vr["u"]], [u])
        a.doStep(3 * k * ts, 3 * ts)
        for j in range(3):
            b.doStep((3 * k + j) * ts, ts)
        ya.append(a.getReal([vr["y"]])[0])
        yb.append(b.getReal([vr["y"]])[0])
    assert ya == yb and max(abs(v) for v in ya) > 0
    for s in (a, b):
        s.freeInstance()


def test_calculated_parameters_are_the_rst_design(ctrl_fmu):
    """F[0] = 1 and the Diophantine A F + B G = T holds with the exposed coefficients, T monic of
    the right degree with the dominant pair from (zeta, wn) and the other roots at the origin."""
    c = ctrl_fmu.instance("design")
    start(c, ctrl_fmu)
    g = lambda name: c.getReal([ctrl_fmu.vr[name]])[0]
    na = max(i for i in range(1, 5) if g(f"a[{i}]") != 0.0)
    nb = max(i for i in range(1, 5) if g(f"b[{i}]") != 0.0)
    nk = c.getInteger([ctrl_fmu.vr["nk"]])[0]
    A = np.array([1.0] + [g(f"a[{i}]") for i in range(1, na + 1)])
    B = np.array([0.0] * nk + [g(f"b[{i}]") for i in range(1, nb + 1)])
    F = np.array([g(f"F[{i}]") for i in range(0, 8)])
    G = np.array([g(f"G[{i}]") for i in range(0, 4)])
    H = g("H")
    assert F[0] == pytest.approx(1.0, abs=1e-12)  # monic (the design may leave rounding in F[0])
    assert np.all(F[nb + nk:] == 0.0) and np.all(G[na:] == 0.0)
    T = np.polymul(A[::-1], F[: nb + nk][::-1])[::-1]  # coefficients by power of q^-1
    BG = np.convolve(B, G[:na])
    n = max(len(T), len(BG))
    T = np.pad(T, (0, n - len(T))) + np.pad(BG, (0, n - len(BG)))
    ts, zeta, wn = g("Ts"), g("poles.zeta"), g("poles.wn")
    if zeta < 1.0:  # complex pair
        s = complex(-zeta * wn, wn * np.sqrt(1 - zeta ** 2))
        z1, z2 = np.exp(s * ts), np.exp(s.conjugate() * ts)
    else:  # two real poles -wn (zeta -+ sqrt(zeta^2 - 1))
        r = np.sqrt(zeta ** 2 - 1)
        z1, z2 = np.exp(-wn * (zeta - r) * ts), np.exp(-wn * (zeta + r) * ts)
    expected = np.real(np.poly([z1, z2]))  # 1 - (z1+z2) q^-1 + z1 z2 q^-2
    np.testing.assert_allclose(T[:3], expected, atol=1e-9)
    np.testing.assert_allclose(T[3:], 0.0, atol=1e-9)
    # Unit static gain r -> y: H = T(1) / B(1).
    assert H == pytest.approx(np.sum(expected) / np.sum(B), rel=1e-9)
    c.freeInstance()
