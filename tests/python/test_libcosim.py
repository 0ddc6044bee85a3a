"""The FMUs in libcosim (DNV's co-simulation library, built on FMI Library, through libcosimpy):
a second, independent C++ master. Its fixed-step algorithm is Jacobi (every instance steps, then
the connections carry the outputs), it ignores the Enumeration `mode` (so the default, FFIDZ, is
what runs) and it steps instances on a thread pool. The loop must be the native loop with one
sample of sensor delay, sample for sample, and settle on the target."""

import numpy as np
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from epa_fmu import fmu_path, native_loop, stepinfo

NS = 10_000_000  # Ts = 10 ms in libcosim's nanoseconds
N = 300
STEP = 0.1


def run_in_libcosim(step):
    log_output_level(CosimLogLevel.ERROR)  # it warns that it ignores the Enumeration `mode`
    ex = CosimExecution.from_step_size(step_size=NS)
    slaves = [CosimLocalSlave(fmu_path=str(fmu_path(i)), instance_name=i) for i in ("EpaController", "EpaPlant")]
    c, p = (ex.add_local_slave(s) for s in slaves)
    cv = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
    assert "mode" not in cv, "libcosim was expected to drop the Enumeration"
    assert ex.connect_real_variables(p, pv["y"], c, cv["y"]) == 0  # a C status: 0 is success
    assert ex.connect_real_variables(c, cv["u"], p, pv["u"]) == 0
    assert ex.real_initial_value(c, cv["r"], step)
    series = CosimObserver.create_time_series()
    ex.add_observer(series)
    for slave, vr in ((p, pv["y"]), (c, cv["u"])):
        assert series.start_time_series(slave, vr, CosimVariableType.REAL)
    assert ex.simulate_until(target_time=N * NS)
    times, steps_y, y = series.time_series_real_samples(p, pv["y"], from_step=0, sample_count=N + 1)
    _, steps_u, u = series.time_series_real_samples(c, cv["u"], from_step=0, sample_count=N + 1)
    assert len(steps_y) >= N and list(steps_y) == list(range(len(steps_y))) == list(steps_u)
    return np.array(times) * 1e-9, np.array(u), np.array(y)


def test_libcosim_runs_the_native_loop_with_one_sample_of_sensor_delay():
    t, u, y = run_in_libcosim(STEP)
    nat = {k: v[: len(t)] for k, v in native_loop("FFIDZ", STEP, N * 0.01, jacobi=True).items()}
    np.testing.assert_allclose(t, nat["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(y, nat["y"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(u, nat["u"], rtol=0, atol=1e-9)
    info = stepinfo(t, y, STEP)
    assert abs(y[-1] - STEP) < 0.005 and info["overshoot_pct"] < 5.0, (y[-1], info)
