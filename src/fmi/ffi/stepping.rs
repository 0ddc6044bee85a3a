//! fmi2DoStep and the status queries; the capabilities this FMU does not have, refused.

use super::*;

// ---------------------------------------------------------------- capabilities we do not have

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let func = "fmi2GetDirectionalDerivative";
    let _ = (vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
    with(c, func, |comp| match comp.fmu.check(func, Call::DirectionalDerivative) {
        Err(s) => s,
        Ok(()) => comp.fmu.fail(func, "not provided (providesDirectionalDerivative = false)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let func = "fmi2SetRealInputDerivatives";
    let _ = (vr, order, value);
    with(c, func, |comp| match comp.fmu.check(func, Call::SetRealInputDerivatives) {
        Err(s) => s,
        Ok(()) if nvr == 0 => fmi2Status::Ok,
        Ok(()) => comp.fmu.fail(func, "inputs are held constant over a step (canInterpolateInputs = false)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let func = "fmi2GetRealOutputDerivatives";
    let _ = (vr, order, value);
    with(c, func, |comp| match comp.fmu.check(func, Call::GetRealOutputDerivatives) {
        Err(s) => s,
        Ok(()) if nvr == 0 => fmi2Status::Ok,
        Ok(()) => comp.fmu.fail(func, "no output derivatives (maxOutputDerivativeOrder = 0)"),
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    let func = "fmi2CancelStep";
    with(c, func, |comp| match comp.fmu.check(func, Call::CancelStep) {
        Err(s) => s,
        Ok(()) => comp.fmu.fail(func, "no asynchronous step is in progress"),
    })
}

// ---------------------------------------------------------------- stepping and status

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let _ = noSetFMUStatePriorToCurrentPoint; // states are cheap: nothing to release
    with(c, "fmi2DoStep", |comp| hot!(comp, |f| f.do_step(currentCommunicationPoint, communicationStepSize)))
}

const DO_STEP_STATUS: i32 = 0;
const PENDING_STATUS: i32 = 1;
const LAST_SUCCESSFUL_TIME: i32 = 2;
const TERMINATED: i32 = 3;

/// Common part of the fmi2Get*Status functions: state check, NULL check, kind check.
unsafe fn status_query<T>(
    c: fmi2Component,
    func: &str,
    kind: StatusKindArg,
    value: *mut T,
    answer: impl FnOnce(&mut Component, i32) -> Option<T>,
) -> fmi2Status {
    with(c, func, |comp| {
        if let Err(s) = comp.fmu.check(func, Call::GetStatus) {
            return s;
        }
        if value.is_null() {
            return null_arg(comp, func, "value", 1);
        }
        if !(0..=3).contains(&kind.0) {
            return comp.fmu.fail(func, &format!("{} is not an fmi2StatusKind", kind.0));
        }
        match answer(comp, kind.0) {
            Some(v) => {
                *value = v;
                fmi2Status::Ok
            }
            // The standard's answer for status information the slave does not provide.
            None => fmi2Status::Discard,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2Status) -> fmi2Status {
    // Steps are synchronous and never fail softly: the last step's status is fmi2OK.
    status_query(c, "fmi2GetStatus", s, value, |_, k| (k == DO_STEP_STATUS).then_some(fmi2Status::Ok))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2Real) -> fmi2Status {
    status_query(c, "fmi2GetRealStatus", s, value, |comp, k| (k == LAST_SUCCESSFUL_TIME).then(|| comp.fmu.time()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: StatusKindArg,
    value: *mut fmi2Integer,
) -> fmi2Status {
    status_query(c, "fmi2GetIntegerStatus", s, value, |_, _| None)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: StatusKindArg,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // The slave never asks to end the simulation.
    status_query(c, "fmi2GetBooleanStatus", s, value, |_, k| (k == TERMINATED).then_some(0))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, s: StatusKindArg, value: *mut fmi2String) -> fmi2Status {
    let _ = PENDING_STATUS; // no asynchronous steps, so no pending-status text either
    status_query(c, "fmi2GetStringStatus", s, value, |_, _| None)
}

/// Register an instance as fmi2Instantiate would (unit tests of the C boundary with test models).
#[cfg(test)]
pub(crate) fn register_for_test(fmu: Box<dyn Fmu>) -> fmi2Component {
    let ptr = Box::into_raw(Box::new(Component { fmu, model: Concrete::Other, states: Vec::new() })) as fmi2Component;
    register(ptr);
    ptr
}

/// Whether any instance of this library is alive (tests check that freeing leaves nothing).
pub fn live_instances() -> usize {
    let overflow = registry();
    SLOT.iter().filter(|s| s.load(Ordering::Relaxed) != 0).count() + overflow.len()
}
