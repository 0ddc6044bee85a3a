"""Helpers for the FMU tests: locate the built FMUs and the native reference loop, open FMUs with
fmpy's FMU2Slave, run the Gauss-Seidel closed loop, compute MATLAB-stepinfo step metrics."""

import atexit
import ctypes
import json
import os
import pathlib
import shutil
import subprocess
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

REPO = pathlib.Path(__file__).resolve().parents[2]


def target_dir() -> pathlib.Path:
    if "CARGO_TARGET_DIR" in os.environ:
        return pathlib.Path(os.environ["CARGO_TARGET_DIR"])
    try:
        out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=REPO,
                             check=True, capture_output=True, text=True).stdout
        return pathlib.Path(json.loads(out)["target_directory"])
    except (OSError, subprocess.CalledProcessError):
        return REPO / "target"


def fmu_path(identifier: str) -> pathlib.Path:
    d = pathlib.Path(os.environ.get("EPA_FMU_DIR", target_dir() / "fmu"))
    p = d / f"{identifier}.fmu"
    if not p.is_file():
        raise FileNotFoundError(f"{p} not found: run ./fmu-build/build.sh first")
    return p


def native_loop_binary() -> pathlib.Path:
    p = target_dir() / "release" / "examples" / "native_loop"
    if not p.is_file():
        subprocess.run(["cargo", "build", "--release", "--example", "native_loop"], cwd=REPO, check=True)
    return p


def native_loop(mode: str, step: float, duration: float, sets=(), jacobi=False) -> dict:
    """Run examples/native_loop.rs and return its columns time, r, u, y (`jacobi`: the controller
    sees the previous sample's y, as under a Jacobi master)."""
    cmd = [str(native_loop_binary()), "--mode", mode, "--step", repr(step), "--duration", repr(duration)]
    if jacobi:
        cmd.append("--jacobi")
    for k, v in sets:
        cmd += ["--set", f"{k}={v!r}"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    data = np.genfromtxt(out.splitlines(), delimiter=",", names=True)
    return {k: np.asarray(data[k]) for k in ("time", "r", "u", "y")}


class Log:
    """An fmi2 logger (through fmpy's C proxy, which formats the variadic arguments) that keeps
    every message: (instance, status, category, text)."""

    def __init__(self):
        self.messages = []

        def cb(env, instance, status, category, message):
            self.messages.append((instance.decode(), status, category.decode(), message.decode()))

        self._cb = fmi2CallbackLoggerTYPE(cb)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._cb
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(ctypes.CDLL(None).calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(ctypes.CDLL(None).free)
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(self.callbacks))

    def errors(self):
        return [m for m in self.messages if m[1] == 3]

    def clear(self):
        self.messages.clear()


class Fmu:
    """One extracted FMU: its model description, value references by name, and new instances."""

    _extracted = {}

    def __init__(self, identifier: str):
        path = fmu_path(identifier)
        if identifier not in Fmu._extracted:
            unpacked = tempfile.mkdtemp(prefix=f"{identifier}-")
            # Removed when the test process ends (the library may stay loaded until then).
            atexit.register(shutil.rmtree, unpacked, ignore_errors=True)
            Fmu._extracted[identifier] = extract(str(path), unpacked)
        self.dir = Fmu._extracted[identifier]
        self.path = path
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.ts = float(self.vars["Ts"].start)

    def instance(self, name=None, log: Log = None, logging_on=False) -> FMU2Slave:
        s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                      modelIdentifier=self.md.coSimulation.modelIdentifier,
                      instanceName=name or self.md.modelName)
        s.instantiate(callbacks=log.callbacks if log else None, loggingOn=logging_on)
        return s


def start(slave: FMU2Slave, fmu: Fmu, params=None):
    """setupExperiment, initialisation with parameters {name: value} set in initialisation mode."""
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for name, value in (params or {}).items():
        v = fmu.vars[name]
        if v.type in ("Integer", "Enumeration"):
            slave.setInteger([v.valueReference], [int(value)])
        else:
            slave.setReal([v.valueReference], [float(value)])
    slave.exitInitializationMode()


class Loop:
    """The Gauss-Seidel closed loop of a controller and a plant FMU instance (DESIGN.md §4):
    get plant y -> set controller r, y -> get controller u -> set plant u -> doStep both."""

    def __init__(self, ctrl_fmu: Fmu, plant_fmu: Fmu, mode="FFIDZ", ctrl_params=None, plant_params=None,
                 name="loop", log=None):
        self.c_fmu, self.p_fmu = ctrl_fmu, plant_fmu
        self.ctrl = ctrl_fmu.instance(f"{name}.controller", log)
        self.plant = plant_fmu.instance(f"{name}.plant", log)
        modes = {"PP": 1, "NGIDZ": 2, "FFIDZ": 3}
        start(self.ctrl, ctrl_fmu, {"mode": modes[mode], **(ctrl_params or {})})
        start(self.plant, plant_fmu, plant_params)
        self.ts = float(self.ctrl.getReal([ctrl_fmu.vr["Ts"]])[0])
        self.k = 0
        self.rows = []

    def sample(self, r: float):
        """One communication step at t_k = k·Ts; returns (t, r, u, y)."""
        c, p = self.c_fmu.vr, self.p_fmu.vr
        t = self.k * self.ts
        y = self.plant.getReal([p["y"]])[0]
        self.ctrl.setReal([c["r"], c["y"]], [r, y])
        u = self.ctrl.getReal([c["u"]])[0]
        self.plant.setReal([p["u"]], [u])
        self.ctrl.doStep(t, self.ts)
        self.plant.doStep(t, self.ts)
        self.k += 1
        row = (t, r, u, y)
        self.rows.append(row)
        return row

    def run(self, r: float, n: int) -> dict:
        for _ in range(n):
            self.sample(r)
        return self.result()

    def result(self) -> dict:
        a = np.array(self.rows)
        return {"time": a[:, 0], "r": a[:, 1], "u": a[:, 2], "y": a[:, 3]}

    def free(self):
        for s in (self.ctrl, self.plant):
            s.terminate()
            s.freeInstance()


def stepinfo(t, y, r_final, t_step=0.0, final_fraction=0.1, band=0.02):
    """Step metrics with MATLAB stepinfo conventions (DESIGN.md §2): y0 = y at the step, yf = mean
    of the last 10 % of the window, rise 10->90 % of yf - y0 (interpolated), settling = last exit
    from the 2 % band, overshoot in % of yf - y0, sse = |r - yf| in mm. Undefined figures are NaN."""
    t, y = np.asarray(t), np.asarray(y)
    k0 = int(np.nonzero(t <= t_step + 1e-9)[0][-1])
    t, y = t[k0:] - t_step, y[k0:]
    y0 = y[0]
    tail = max(1, int(np.ceil(final_fraction * len(y))))
    yf = float(np.mean(y[-tail:]))
    d = yf - y0
    out = {"y0": y0, "yf": yf, "sse_mm": abs(r_final - yf) * 1e3}
    if d == 0:
        return {**out, "rise_s": np.nan, "settling_s": np.nan, "overshoot_pct": 0.0}
    s = (y - y0) / d

    def crossing(level):
        i = np.nonzero(s >= level)[0]
        if len(i) == 0:
            return np.nan
        i = i[0]
        if i == 0:
            return t[0]
        return t[i - 1] + (level - s[i - 1]) / (s[i] - s[i - 1]) * (t[i] - t[i - 1])

    out["rise_s"] = crossing(0.9) - crossing(0.1)
    outside = np.nonzero(np.abs(y - yf) > band * abs(d))[0]
    out["settling_s"] = 0.0 if len(outside) == 0 else (t[outside[-1] + 1] if outside[-1] + 1 < len(t) else np.nan)
    out["overshoot_pct"] = max(0.0, (np.max(s) - 1.0) * 100.0)
    return out
