//! fmi2Get/Set for Real, Integer, Boolean and String: C arrays to slices, then the instance.

use super::*;

// Written out (no macro) so that cbindgen sees every exported function.

#[inline(always)]
unsafe fn getter<T>(
    c: fmi2Component,
    func: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    get: impl FnOnce(&mut Component, &[u32], &mut [T]) -> fmi2Status,
) -> fmi2Status {
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        let Some(out) = slice_mut(value, nvr) else { return null_arg(comp, func, "value", nvr) };
        get(comp, vr, out)
    })
}

#[inline(always)]
unsafe fn setter<T>(
    c: fmi2Component,
    func: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    set: impl FnOnce(&mut Component, &[u32], &[T]) -> fmi2Status,
) -> fmi2Status {
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        let Some(vals) = slice(value, nvr) else { return null_arg(comp, func, "value", nvr) };
        set(comp, vr, vals)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    getter(c, "fmi2GetReal", vr, nvr, value, |c, v, o| hot!(c, |f| f.get_real(v, o)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    getter(c, "fmi2GetInteger", vr, nvr, value, |c, v, o| c.fmu.get_integer(v, o))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    getter(c, "fmi2GetBoolean", vr, nvr, value, |c, v, o| c.fmu.get_boolean(v, o))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    setter(c, "fmi2SetReal", vr, nvr, value, |c, v, x| hot!(c, |f| f.set_real(v, x)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    setter(c, "fmi2SetInteger", vr, nvr, value, |c, v, x| c.fmu.set_integer(v, x))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    setter(c, "fmi2SetBoolean", vr, nvr, value, |c, v, x| c.fmu.set_boolean(v, x))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    let func = "fmi2GetString";
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        if slice_mut(value, nvr).is_none() {
            return null_arg(comp, func, "value", nvr);
        }
        comp.fmu.no_strings(func, Call::Get, vr)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    let func = "fmi2SetString";
    with(c, func, |comp| {
        let Some(vr) = slice(vr, nvr) else { return null_arg(comp, func, "vr", nvr) };
        if slice(value, nvr).is_none() {
            return null_arg(comp, func, "value", nvr);
        }
        comp.fmu.no_strings(func, Call::Set, vr)
    })
}
