"""Seeded random sequences of fmi2 calls against the shipped binary, through fmpy's ctypes
functions: any function, in any state, with good and bad arguments (unknown value references,
wrong types, NaN and infinite values, bad step sizes, stale or foreign FMU states, truncated
serialised states). Whatever the order:
- every call answers OK, Warning, Discard or Error, never Fatal, and the process survives;
- every Error comes with a logged reason that names the function;
- an instance that took the abuse, once reset, runs exactly like a fresh one;
- a closed loop stepped between the calls, in instances of the same library, is bit for bit the
  loop run on its own."""

import ctypes
import faulthandler

import numpy as np
import pytest
from fmpy.fmi2 import fmi2FMUstate

from epa_fmu import Loop, start

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
VR, REAL, INT, SIZE = ctypes.c_uint32, ctypes.c_double, ctypes.c_int32, ctypes.c_size_t
CALLS = 3000
R, K_STEP = 0.1, 50


def arr(t, values):
    return (t * len(values))(*values)


class Abuser:
    """One victim instance and the random calls made on it."""

    def __init__(self, fmu, log, rng, foreign_states=()):
        self.fmu, self.log, self.rng = fmu, log, rng
        self.slave = fmu.instance("victim", log)
        self.c, self.dll = self.slave.component, self.slave.dll
        by_type = {}
        for v in fmu.md.modelVariables:
            by_type.setdefault(v.type, []).append(v)
        self.reals = by_type.get("Real", [])
        self.ints = by_type.get("Integer", []) + by_type.get("Enumeration", [])
        self.states = []  # (handle, phase when taken) from the FMU, some freed since (then stale)
        self.blobs = []  # (bytes, phase)
        self.restored = None
        # Handles of other instances (same model and the other model): never this instance's.
        self.foreign = list(foreign_states)
        self.foreign_tries = {}  # status -> count of fmi2SetFMUstate with a foreign handle
        self.ts = fmu.ts
        self.phase = "instantiated"

    def pick(self, seq):
        return seq[self.rng.integers(len(seq))]

    def vrs(self, variables, n):
        vrs = [self.pick(variables).valueReference for _ in range(n)]
        if self.rng.random() < 0.1:
            vrs[self.rng.integers(n)] = 9999  # not a variable
        return vrs

    def real_value(self, v):
        choice = self.rng.integers(6)
        if choice == 0:
            return float(self.pick([np.nan, np.inf, -np.inf, -1e300]))
        if choice == 1 and v.start is not None:
            return float(v.start)
        return float(self.rng.normal(0.0, 0.5))

    def now(self):
        """The instance's time when it is running (fmi2LastSuccessfulTime), else a guess."""
        t = REAL()
        if self.phase == "running" and self.dll.fmi2GetRealStatus(self.c, 2, ctypes.byref(t)) == OK:
            return t.value
        return float(self.rng.uniform(0.0, 1.0))

    # one method per kind of call; each returns (function name, status)
    def setup(self):
        start_t = float(self.pick([0.0, 0.0, 0.5, np.nan]))
        stop = float(self.pick([1.0, 10.0, -1.0]))
        return "fmi2SetupExperiment", self.dll.fmi2SetupExperiment(
            self.c, INT(int(self.rng.integers(2))), REAL(1e-6), REAL(start_t), INT(int(self.rng.integers(2))),
            REAL(stop))

    def enter(self):
        return "fmi2EnterInitializationMode", self.dll.fmi2EnterInitializationMode(self.c)

    def exit(self):
        return "fmi2ExitInitializationMode", self.dll.fmi2ExitInitializationMode(self.c)

    def terminate(self):
        return "fmi2Terminate", self.dll.fmi2Terminate(self.c)

    def reset(self):
        return "fmi2Reset", self.dll.fmi2Reset(self.c)

    def do_step(self):
        t = self.now() if self.rng.random() < 0.8 else float(self.rng.uniform(-1.0, 2.0))
        h = float(self.pick([self.ts, self.ts, self.ts, 2 * self.ts, self.ts / 2, 0.0, -self.ts, np.nan, 1e9]))
        return "fmi2DoStep", self.dll.fmi2DoStep(self.c, REAL(t), REAL(h), INT(1))

    def get_real(self):
        n = int(self.rng.integers(1, 4))
        out = (REAL * n)()
        return "fmi2GetReal", self.dll.fmi2GetReal(self.c, arr(VR, self.vrs(self.reals, n)), SIZE(n), out)

    def set_real(self):
        n = int(self.rng.integers(1, 3))
        vs = [self.pick(self.reals) for _ in range(n)]
        vrs = [v.valueReference for v in vs]
        if self.rng.random() < 0.05:
            vrs[0] = 9999
        values = arr(REAL, [self.real_value(v) for v in vs])
        return "fmi2SetReal", self.dll.fmi2SetReal(self.c, arr(VR, vrs), SIZE(n), values)

    def get_integer(self):
        pool = self.ints or self.reals  # a Real VR read as Integer: refused
        out = (INT * 1)()
        return "fmi2GetInteger", self.dll.fmi2GetInteger(self.c, arr(VR, self.vrs(pool, 1)), SIZE(1), out)

    def set_integer(self):
        pool = self.ints if self.ints and self.rng.random() < 0.8 else self.reals
        value = int(self.rng.integers(-1, 6))
        return "fmi2SetInteger", self.dll.fmi2SetInteger(self.c, arr(VR, self.vrs(pool, 1)), SIZE(1),
                                                         arr(INT, [value]))

    def set_boolean(self):
        return "fmi2SetBoolean", self.dll.fmi2SetBoolean(self.c, arr(VR, self.vrs(self.reals, 1)), SIZE(1),
                                                         arr(INT, [1]))

    def get_string(self):
        out = (ctypes.c_char_p * 1)()
        return "fmi2GetString", self.dll.fmi2GetString(self.c, arr(VR, self.vrs(self.reals, 1)), SIZE(1), out)

    def input_derivatives(self):
        one = arr(VR, [self.pick(self.reals).valueReference])
        return "fmi2SetRealInputDerivatives", self.dll.fmi2SetRealInputDerivatives(
            self.c, one, SIZE(1), arr(INT, [1]), arr(REAL, [0.5]))

    def output_derivatives(self):
        one = arr(VR, [self.pick(self.reals).valueReference])
        return "fmi2GetRealOutputDerivatives", self.dll.fmi2GetRealOutputDerivatives(
            self.c, one, SIZE(1), arr(INT, [1]), (REAL * 1)())

    def get_boolean(self):
        out = (INT * 1)()
        return "fmi2GetBoolean", self.dll.fmi2GetBoolean(self.c, arr(VR, self.vrs(self.reals, 1)), SIZE(1), out)

    def set_string(self):
        values = (ctypes.c_char_p * 1)(b"x")
        return "fmi2SetString", self.dll.fmi2SetString(self.c, arr(VR, self.vrs(self.reals, 1)), SIZE(1), values)

    def debug_logging(self):
        cats = (ctypes.c_char_p * 1)(self.pick([b"logAll", b"logStatusError", b"bogus%s"]))
        return "fmi2SetDebugLogging", self.dll.fmi2SetDebugLogging(self.c, INT(int(self.rng.integers(2))),
                                                                  SIZE(1), cats)

    def get_state(self):
        st = fmi2FMUstate()
        status = self.dll.fmi2GetFMUstate(self.c, ctypes.byref(st))
        if status == OK:
            self.states.append((st.value, self.phase))
        return "fmi2GetFMUstate", status

    def set_state(self):
        if not self.states:
            return self.get_state()
        pool = self.states + [(h, "running") for h in self.foreign] if self.rng.random() < 0.2 else self.states
        handle, self.restored = self.pick(pool)
        status = self.dll.fmi2SetFMUstate(self.c, fmi2FMUstate(handle))
        if handle in self.foreign:
            self.foreign_tries[status] = self.foreign_tries.get(status, 0) + 1
        return "fmi2SetFMUstate", status

    def free_state(self):
        if not self.states:
            return self.get_state()
        if self.foreign and self.rng.random() < 0.2:
            st = fmi2FMUstate(self.pick(self.foreign))  # another instance's: refused, left alone
        else:
            st = fmi2FMUstate(self.pick(self.states)[0])  # may already be freed: refused, no crash
        return "fmi2FreeFMUstate", self.dll.fmi2FreeFMUstate(self.c, ctypes.byref(st))

    def serialize(self):
        if not self.states:
            return self.get_state()
        handle, phase = self.pick(self.states)
        st = fmi2FMUstate(handle)
        size = SIZE()
        status = self.dll.fmi2SerializedFMUstateSize(self.c, st, ctypes.byref(size))
        if status != OK:
            return "fmi2SerializedFMUstateSize", status
        buf = ctypes.create_string_buffer(size.value)
        status = self.dll.fmi2SerializeFMUstate(self.c, st, buf, SIZE(size.value))
        if status == OK:
            self.blobs.append((buf.raw, phase))
        return "fmi2SerializeFMUstate", status

    def deserialize(self):
        if not self.blobs:
            return self.serialize()
        blob, phase = self.pick(self.blobs)
        if self.rng.random() < 0.3:
            blob = blob[: int(self.rng.integers(len(blob)))]  # truncated
        out = fmi2FMUstate()
        buf = ctypes.create_string_buffer(blob, max(len(blob), 1))
        status = self.dll.fmi2DeSerializeFMUstate(self.c, buf, SIZE(len(blob)), ctypes.byref(out))
        if status == OK:
            self.states.append((out.value, phase))
        return "fmi2DeSerializeFMUstate", status

    def status_query(self):
        kind = INT(int(self.rng.integers(0, 4)))
        name, value = self.pick([("fmi2GetStatus", INT()), ("fmi2GetRealStatus", REAL()),
                                 ("fmi2GetIntegerStatus", INT()), ("fmi2GetBooleanStatus", INT()),
                                 ("fmi2GetStringStatus", ctypes.c_char_p())])
        return name, getattr(self.dll, name)(self.c, kind, ctypes.byref(value))

    def cancel(self):
        return "fmi2CancelStep", self.dll.fmi2CancelStep(self.c)

    def directional_derivative(self):
        one = arr(VR, [self.pick(self.reals).valueReference])
        return "fmi2GetDirectionalDerivative", self.dll.fmi2GetDirectionalDerivative(
            self.c, one, SIZE(1), one, SIZE(1), arr(REAL, [1.0]), (REAL * 1)())

    def random_call(self):
        """Mostly the call a sensible host would make next (as far as the answers so far tell),
        so that the victim reaches every state and runs; else any call."""
        if self.rng.random() < 0.7:
            sensible = {
                "instantiated": [self.setup, self.enter, self.set_real],
                "initialization": [self.set_real, self.get_real, self.exit, self.exit],
                "running": [self.do_step, self.do_step, self.set_real, self.get_real, self.get_state],
                "terminated": [self.reset, self.get_real],
                "error": [self.reset, self.reset, self.set_state],
            }[self.phase]
            name, status = self.pick(sensible)()
        else:
            name, status = self.any_call()
        self.phase = self.phase_after(name, status)
        return name, status

    def phase_after(self, name, status):
        if status == ERROR:
            return "error"
        if status != OK:
            return self.phase
        return {
            "fmi2EnterInitializationMode": "initialization",
            "fmi2ExitInitializationMode": "running",
            "fmi2Terminate": "terminated",
            "fmi2Reset": "instantiated",
            "fmi2SetFMUstate": self.restored,
        }.get(name, self.phase)

    def any_call(self):
        ops = [self.setup, self.enter, self.enter, self.exit, self.exit, self.exit, self.terminate,
               self.reset, self.do_step, self.do_step, self.do_step, self.do_step, self.get_real,
               self.get_real, self.set_real, self.set_real, self.set_real, self.get_integer,
               self.set_integer, self.get_boolean, self.set_boolean, self.get_string, self.set_string,
               self.input_derivatives, self.output_derivatives, self.debug_logging, self.get_state,
               self.set_state, self.free_state, self.serialize, self.deserialize, self.status_query,
               self.cancel, self.directional_derivative]
        return self.pick(ops)()

    def free(self):
        for h, _ in self.states:
            st = fmi2FMUstate(h)
            self.dll.fmi2FreeFMUstate(self.c, ctypes.byref(st))  # stale ones are refused: fine
        self.slave.freeInstance()


def standard_run(slave, fmu, inputs, outputs, n=60):
    """Initialise with the defaults, then n samples of fixed inputs; the outputs read each sample."""
    start(slave, fmu)
    vr_in = [fmu.vr[name] for name in inputs]
    vr_out = [fmu.vr[name] for name in outputs]
    rows = []
    for k in range(n):
        slave.setReal(vr_in, [0.02 * np.sin(0.1 * k * (i + 1)) for i in range(len(vr_in))])
        rows.append(slave.getReal(vr_out))
        slave.doStep(k * fmu.ts, fmu.ts)
    return rows


def donor_states(fmus, log):
    """Running instances of each model and one FMU state of each: foreign to the victim."""
    donors, states = [], []
    for fmu in fmus:
        d = fmu.instance("donor", log)
        start(d, fmu)
        st = fmi2FMUstate()
        assert d.dll.fmi2GetFMUstate(d.component, ctypes.byref(st)) == OK
        donors.append((d, st))
        states.append(st.value)
    return donors, states


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("model", ["EpaController", "EpaPlant"])
def test_random_call_sequences_are_answered_and_leave_nothing_behind(model, seed, ctrl_fmu, plant_fmu, log):
    # A call that never returns fails the run (with a traceback) instead of stalling it.
    faulthandler.dump_traceback_later(120, exit=True)
    fmu = ctrl_fmu if model == "EpaController" else plant_fmu
    inputs, outputs = (["r", "y"], ["u"]) if model == "EpaController" else (["u"], ["y"])
    reference = Loop(ctrl_fmu, plant_fmu, "FFIDZ", name="alone")
    alone = [reference.sample(R if k >= K_STEP else 0.0) for k in range(CALLS)]
    reference.free()

    donors, foreign = donor_states((ctrl_fmu, plant_fmu), log)
    bystander = Loop(ctrl_fmu, plant_fmu, "FFIDZ", name="bystander")
    abuser = Abuser(fmu, log, np.random.default_rng(seed), foreign)
    fresh = fmu.instance("fresh", log)
    try:
        seen = {}
        beside = []
        for k in range(CALLS):
            before = len(log.messages)
            name, status = abuser.random_call()
            seen[name, status] = seen.get((name, status), 0) + 1
            assert status in (OK, WARNING, DISCARD, ERROR), f"call {k}: {name} answered {status}"
            if status == ERROR:
                reasons = [m for m in log.messages[before:]
                           if m[0] == "victim" and m[1] == ERROR and m[3].startswith(name + ":")]
                assert reasons, f"call {k}: {name} failed without a reason: {log.messages[before:]}"
            beside.append(bystander.sample(R if k >= K_STEP else 0.0))
        assert beside == alone, "the loop beside the abused instance is not the loop run alone"

        # The sequences reach both outcomes of the calls that matter.
        for name in ("fmi2DoStep", "fmi2SetReal", "fmi2ExitInitializationMode", "fmi2SetFMUstate"):
            assert seen.get((name, OK), 0) > 0 and seen.get((name, ERROR), 0) > 0, (name, seen)

        # The donors' states were refused by the victim and are still good where they belong.
        assert set(abuser.foreign_tries) == {ERROR}, abuser.foreign_tries
        for d, st in donors:
            assert d.dll.fmi2SetFMUstate(d.component, st) == OK

        assert abuser.dll.fmi2Reset(abuser.c) == OK
        after_abuse = standard_run(abuser.slave, fmu, inputs, outputs)
        assert after_abuse == standard_run(fresh, fmu, inputs, outputs)
    finally:
        faulthandler.cancel_dump_traceback_later()
        bystander.free()
        fresh.freeInstance()
        abuser.free()
        for d, st in donors:
            d.dll.fmi2FreeFMUstate(d.component, ctypes.byref(st))
            d.freeInstance()
