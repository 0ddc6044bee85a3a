//! Inquiry, logging and the lifecycle: instantiate, set up, initialise, terminate, reset, free.

use super::*;

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    let func = "fmi2SetDebugLogging";
    with(c, func, |comp| {
        let Some(cats) = slice(categories, nCategories) else { return null_arg(comp, func, "categories", nCategories) };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match text(p) {
                Some(s) => names.push(s),
                None => return comp.fmu.fail(func, "a category name is NULL"),
            }
        }
        comp.fmu.set_debug_logging(loggingOn != 0, &names)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: FmuTypeArg,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let _ = (fmuResourceLocation, visible); // no resources; NULL is accepted (libcosim passes NULL)
    let r = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            stderr_line(format_args!("fmi2Instantiate: the callback functions pointer is NULL"));
            return std::ptr::null_mut();
        }
        // Read the logger as a nullable pointer of the header's (variadic) type: a host may pass NULL.
        let callback: Option<VariadicLogger> =
            std::ptr::read((&raw const (*functions).logger) as *const Option<VariadicLogger>);
        let env = (*functions).componentEnvironment;
        let name = text(instanceName).unwrap_or_default();
        let log = Logger::new(callback, env, if name.is_empty() { "?" } else { &name }, loggingOn != 0);
        if name.is_empty() {
            log.error("fmi2Instantiate: instanceName is NULL or empty");
            return std::ptr::null_mut();
        }
        if fmuType.0 != 1 {
            log.error(&format!(
                "fmi2Instantiate: fmuType = {} ({}) but this FMU supports Co-Simulation only (fmi2CoSimulation = 1)",
                fmuType.0,
                if fmuType.0 == 0 { "fmi2ModelExchange" } else { "not an fmi2Type" }
            ));
            return std::ptr::null_mut();
        }
        let Some(guid) = text(fmuGUID).filter(|g| !g.is_empty()) else {
            log.error("fmi2Instantiate: fmuGUID is NULL or empty");
            return std::ptr::null_mut();
        };
        let Some(entry) = crate::fmus::MODELS.iter().find(|m| (m.guid)() == guid) else {
            let known: Vec<String> =
                crate::fmus::MODELS.iter().map(|m| format!("{} {}", (m.info)().identifier, (m.guid)())).collect();
            log.error(&format!(
                "fmi2Instantiate: GUID {guid} matches none of the models in this binary ({}): the modelDescription.xml does not belong to this binary",
                known.join(", ")
            ));
            return std::ptr::null_mut();
        };
        let comp = Box::new(Component {
            fmu: (entry.create)(log),
            model: Concrete::of((entry.type_id)()),
            states: Vec::new(),
        });
        let ptr = Box::into_raw(comp) as fmi2Component;
        register(ptr);
        ptr
    }));
    r.unwrap_or_else(|p| {
        stderr_line(format_args!("fmi2Instantiate: internal error (panic: {})", panic_text(p.as_ref())));
        std::ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return; // the standard: a NULL instance is ignored
    }
    let removed = unregister(c);
    if !removed {
        stderr_line(format_args!(
            "fmi2FreeInstance: {c:p} is not a live instance of this FMU (already freed?); ignored"
        ));
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` was live and is now out of the registry: we own it.
        let comp = Box::from_raw(c as *mut Component);
        comp.fmu.logger().debug(|| "fmi2FreeInstance".into());
        for s in &comp.states {
            drop(Box::from_raw(*s));
        }
        drop(comp);
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |comp| {
        comp.fmu.setup_experiment(
            (toleranceDefined != 0).then_some(tolerance),
            startTime,
            (stopTimeDefined != 0).then_some(stopTime),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |comp| comp.fmu.enter_initialization_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |comp| comp.fmu.exit_initialization_mode())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |comp| comp.fmu.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |comp| comp.fmu.reset())
}
