//! FMU states: get, set, free, serialise and de-serialise, owned per instance.

use super::*;

fn known_state(comp: &Component, s: fmi2FMUstate) -> bool {
    comp.states.contains(&(s as *mut StateBox))
}

/// Puts `snapshot` into the host's `*FMUstate`: into the state object it names (reused, as the
/// standard suggests) or, when that is NULL, into a new one this instance owns until it is freed.
/// The caller has checked that a non-NULL `*FMUstate` is [`known_state`].
unsafe fn store_state(comp: &mut Component, FMUstate: *mut fmi2FMUstate, snapshot: Box<dyn Any>) {
    let existing = *FMUstate;
    if existing.is_null() {
        let b = Box::into_raw(Box::new(StateBox { snapshot }));
        comp.states.push(b);
        *FMUstate = b as fmi2FMUstate;
    } else {
        (*(existing as *mut StateBox)).snapshot = snapshot;
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    let func = "fmi2GetFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let existing = *FMUstate;
        if !existing.is_null() && !known_state(comp, existing) {
            return comp.fmu.fail(func, "*FMUstate is neither NULL nor an FMU state of this instance");
        }
        let snapshot = match comp.fmu.get_fmu_state() {
            Ok(s) => s,
            Err(status) => return status,
        };
        store_state(comp, FMUstate, snapshot);
        fmi2Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    let func = "fmi2SetFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        if !known_state(comp, FMUstate) {
            return comp
                .fmu
                .fail(func, "FMUstate is not an FMU state of this instance (freed, or from another instance)");
        }
        let snap: &dyn Any = (*(FMUstate as *mut StateBox)).snapshot.as_ref();
        comp.fmu.set_fmu_state(snap)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    let func = "fmi2FreeFMUstate";
    with(c, func, |comp| {
        if let Err(s) = comp.fmu.check(func, Call::FreeFmuState) {
            return s;
        }
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let s = *FMUstate;
        if s.is_null() {
            return fmi2Status::Ok; // nothing to free
        }
        let Some(i) = comp.states.iter().position(|&p| p == s as *mut StateBox) else {
            return comp.fmu.fail(func, "*FMUstate is not an FMU state of this instance (already freed?)");
        };
        drop(Box::from_raw(comp.states.swap_remove(i)));
        *FMUstate = std::ptr::null_mut();
        fmi2Status::Ok
    })
}

unsafe fn serialized(comp: &mut Component, func: &str, s: fmi2FMUstate) -> Result<Vec<u8>, fmi2Status> {
    if s.is_null() {
        return Err(null_arg(comp, func, "FMUstate", 1));
    }
    if !known_state(comp, s) {
        return Err(comp.fmu.fail(func, "FMUstate is not an FMU state of this instance"));
    }
    let snap: &dyn Any = (*(s as *mut StateBox)).snapshot.as_ref();
    comp.fmu.serialize_fmu_state(func, snap)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let func = "fmi2SerializedFMUstateSize";
    with(c, func, |comp| {
        if size.is_null() {
            return null_arg(comp, func, "size", 1);
        }
        match serialized(comp, func, FMUstate) {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2Status::Ok
            }
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let func = "fmi2SerializeFMUstate";
    with(c, func, |comp| {
        let bytes = match serialized(comp, func, FMUstate) {
            Ok(b) => b,
            Err(s) => return s,
        };
        if size < bytes.len() {
            return comp.fmu.fail(func, &format!("buffer of {size} bytes is too small ({} needed)", bytes.len()));
        }
        let Some(buf) = slice_mut(serializedState, size) else { return null_arg(comp, func, "serializedState", size) };
        buf[..bytes.len()].copy_from_slice(&bytes);
        buf[bytes.len()..].fill(b' '); // trailing JSON whitespace: a larger buffer still deserialises
        fmi2Status::Ok
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    let func = "fmi2DeSerializeFMUstate";
    with(c, func, |comp| {
        if FMUstate.is_null() {
            return null_arg(comp, func, "FMUstate", 1);
        }
        let Some(bytes) = slice(serializedState, size) else { return null_arg(comp, func, "serializedState", size) };
        let existing = *FMUstate;
        if !existing.is_null() && !known_state(comp, existing) {
            return comp.fmu.fail(func, "*FMUstate is neither NULL nor an FMU state of this instance");
        }
        let snapshot = match comp.fmu.deserialize_fmu_state(bytes) {
            Ok(s) => s,
            Err(status) => return status,
        };
        store_state(comp, FMUstate, snapshot);
        fmi2Status::Ok
    })
}
