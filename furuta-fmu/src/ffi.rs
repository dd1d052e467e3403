//! The FMI 2.0 functions of a co-simulation FMU (`fmi2Functions.h`), exported unmangled.
//!
//! # Safety
//!
//! Each function takes the pointers the standard describes: a component from `fmi2Instantiate`
//! (any other pointer, NULL or freed, is refused), strings that are NUL-terminated, arrays of the
//! length given beside them. NULL arrays and strings are refused; an array that is shorter than
//! its stated length cannot be detected.

#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::fmi2::{
    Boolean, Byte, CallbackFunctions, Component, FmiString, FmuState, FmuType, Integer, Real,
    Status, StatusKind, ValueReference, CO_SIMULATION, DO_STEP_STATUS, LAST_SUCCESSFUL_TIME,
    TERMINATED,
};
use crate::instance::{call, send, Instance, Phase, CATEGORIES};
use crate::load::{load, resource_dir};
use crate::state;

/// The slice at `p` of `n` elements (empty for `n = 0`, whatever `p`).
///
/// # Safety
/// `p` is NULL or points to `n` valid elements.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL (with {n} elements)"));
    }
    // SAFETY: non-NULL, `n` elements by the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The mutable slice at `p` of `n` elements.
///
/// # Safety
/// `p` is NULL or points to `n` valid elements that nothing else references.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL (with {n} elements)"));
    }
    // SAFETY: non-NULL, `n` elements by the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The string at `p`.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn text(p: FmiString, what: &str) -> Result<String, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's promise.
    Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// A reference to `*p`, refusing NULL.
///
/// # Safety
/// `p` is NULL or valid for writes.
unsafe fn out<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, String> {
    // SAFETY: valid when non-NULL, by the caller's promise.
    unsafe { p.as_mut() }.ok_or_else(|| format!("{what} is NULL"))
}

/// `fmi2GetTypesPlatform`: `"default"`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: logging on or off, for the given categories (all when none).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    n_categories: usize,
    categories: *const FmiString,
) -> Status {
    call(c, "fmi2SetDebugLogging", |inst| {
        // SAFETY: the importer's array of `n_categories` strings.
        let list = unsafe { slice(categories, n_categories, "categories") }?;
        let mut names = Vec::new();
        for &p in list {
            // SAFETY: the importer's string.
            let name = unsafe { text(p, "a category") }?;
            if !CATEGORIES.contains(&name.as_str()) {
                return Err(format!(
                    "unknown log category '{name}'; the categories are {}",
                    CATEGORIES.join(", ")
                ));
            }
            names.push(name);
        }
        inst.logging = logging_on != 0;
        inst.categories = names;
        Ok(Status::Ok)
    })
}

/// The instance `fmi2Instantiate` makes, or the message why not.
///
/// # Safety
/// As `fmi2Instantiate`.
unsafe fn instantiate(
    name: &CString,
    fmu_type: FmuType,
    guid: FmiString,
    location: FmiString,
    functions: &CallbackFunctions,
    logging_on: Boolean,
) -> Result<Component, String> {
    if fmu_type != CO_SIMULATION {
        return Err(format!(
            "fmuType {fmu_type}: this FMU is for co-simulation only (fmi2CoSimulation = 1)"
        ));
    }
    // SAFETY: the importer's strings.
    let guid = unsafe { text(guid, "fmuGUID") }?;
    // SAFETY: as above.
    let location = unsafe { text(location, "fmuResourceLocation") }?;
    let loaded = load(&resource_dir(&location)?, &guid)?;
    let instance = Instance::new(
        name.clone(),
        functions.logger,
        functions.component_environment,
        logging_on != 0,
        loaded.sim,
        guid,
    );
    instance.log(
        Status::Ok,
        "logAll",
        &format!(
            "instantiated: {} steps of at most {} s",
            loaded.config.integrator.name(),
            loaded.config.dt
        ),
    );
    Ok(instance.register())
}

/// `fmi2Instantiate`: reads the settings from the resources; NULL (with a logged message) when
/// they are missing, malformed, for another GUID, or `fmuType` is not co-simulation.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: FmiString,
    fmu_type: FmuType,
    guid: FmiString,
    resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    // SAFETY: the importer's callbacks, or NULL.
    let Some(functions) = (unsafe { functions.as_ref() }).copied() else {
        return std::ptr::null_mut();
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the importer's string.
        let name = match unsafe { text(instance_name, "instanceName") } {
            Ok(n) => CString::new(n).unwrap_or_default(),
            Err(e) => return (CString::new("?").unwrap_or_default(), Err(e)),
        };
        // SAFETY: the importer's arguments.
        let made = unsafe {
            instantiate(
                &name,
                fmu_type,
                guid,
                resource_location,
                &functions,
                logging_on,
            )
        };
        (name, made)
    }));
    let (name, message) = match result {
        Ok((_, Ok(c))) => return c,
        Ok((name, Err(e))) => (name, e),
        Err(_) => (CString::default(), "internal error".to_string()),
    };
    send(
        functions.logger,
        functions.component_environment,
        &name,
        Status::Error,
        "logStatusError",
        &format!("fmi2Instantiate: {message}"),
    );
    std::ptr::null_mut()
}

/// `fmi2FreeInstance`: frees the instance and its saved states (nothing for a pointer that is
/// not a live instance).
#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: Component) {
    let _ = catch_unwind(|| Instance::free(c));
}

/// `fmi2SetupExperiment`: the start time (the tolerance is unused: the steps are fixed).
#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: Real,
    start_time: Real,
    stop_time_defined: Boolean,
    stop_time: Real,
) -> Status {
    call(c, "fmi2SetupExperiment", |inst| {
        inst.expect(&[Phase::Instantiated])?;
        if !start_time.is_finite() {
            return Err(format!("startTime {start_time} is not finite"));
        }
        if stop_time_defined != 0 && (stop_time.is_nan() || stop_time < start_time) {
            return Err(format!(
                "stopTime {stop_time} is before startTime {start_time}"
            ));
        }
        inst.t = start_time;
        Ok(Status::Ok)
    })
}

/// `fmi2EnterInitializationMode`.
#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    call(c, "fmi2EnterInitializationMode", |inst| {
        inst.expect(&[Phase::Instantiated])?;
        inst.phase = Phase::Initialization;
        Ok(Status::Ok)
    })
}

/// `fmi2ExitInitializationMode`: the start values of `q` and `q̇` become the initial state
/// (projected onto the manifold when within 10⁻³ of it, with a warning; refused farther).
#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    call(c, "fmi2ExitInitializationMode", |inst| {
        inst.expect(&[Phase::Initialization])?;
        let notes = inst.sim.initialize()?;
        inst.phase = Phase::Step;
        for n in &notes {
            inst.log(Status::Warning, "logStatusWarning", n);
        }
        Ok(if notes.is_empty() {
            Status::Ok
        } else {
            Status::Warning
        })
    })
}

/// `fmi2Terminate`.
#[no_mangle]
pub extern "C" fn fmi2Terminate(c: Component) -> Status {
    call(c, "fmi2Terminate", |inst| {
        inst.expect(&[Phase::Step])?;
        inst.phase = Phase::Terminated;
        Ok(Status::Ok)
    })
}

/// `fmi2Reset`: back to the instantiated state, the defaults and the start values.
#[no_mangle]
pub extern "C" fn fmi2Reset(c: Component) -> Status {
    call(c, "fmi2Reset", |inst| {
        inst.sim.reset();
        inst.t = 0.0;
        inst.phase = Phase::Instantiated;
        Ok(Status::Ok)
    })
}

/// `fmi2GetReal`.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut Real,
) -> Status {
    call(c, "fmi2GetReal", |inst| {
        inst.expect(&[
            Phase::Initialization,
            Phase::Step,
            Phase::Terminated,
            Phase::Failed,
        ])?;
        // SAFETY: the importer's arrays of `nvr` elements.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        for (r, v) in vr.iter().zip(value) {
            *v = inst.sim.get(*r)?;
        }
        Ok(Status::Ok)
    })
}

/// `fmi2SetReal`: parameters (tunable), inputs, and before `fmi2ExitInitializationMode` the
/// start values of `q` and `q̇`. All or nothing: a refused value leaves every variable as it was.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const Real,
) -> Status {
    call(c, "fmi2SetReal", |inst| {
        inst.expect(&[Phase::Instantiated, Phase::Initialization, Phase::Step])?;
        let before_init = inst.phase != Phase::Step;
        // SAFETY: the importer's arrays of `nvr` elements.
        let (vr, value) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        let saved = inst.sim.save();
        for (r, v) in vr.iter().zip(value) {
            if let Err(e) = inst.sim.set(*r, *v, before_init) {
                inst.sim.restore(&saved)?;
                return Err(e);
            }
        }
        Ok(Status::Ok)
    })
}

/// The refusal of a call on variables of a type this FMU has none of.
fn none_of(kind: &str, nvr: usize, vr: *const ValueReference) -> Result<Status, String> {
    if nvr == 0 {
        return Ok(Status::Ok);
    }
    // SAFETY: the importer's array of `nvr` elements.
    let vr = unsafe { slice(vr, nvr, "vr") }?;
    Err(format!(
        "this FMU has no {kind} variables (value reference {})",
        vr[0]
    ))
}

/// `fmi2GetInteger`: the FMU has no Integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *mut Integer,
) -> Status {
    call(c, "fmi2GetInteger", |_| none_of("Integer", nvr, vr))
}

/// `fmi2GetBoolean`: the FMU has no Boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *mut Boolean,
) -> Status {
    call(c, "fmi2GetBoolean", |_| none_of("Boolean", nvr, vr))
}

/// `fmi2GetString`: the FMU has no String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *mut FmiString,
) -> Status {
    call(c, "fmi2GetString", |_| none_of("String", nvr, vr))
}

/// `fmi2SetInteger`: the FMU has no Integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *const Integer,
) -> Status {
    call(c, "fmi2SetInteger", |_| none_of("Integer", nvr, vr))
}

/// `fmi2SetBoolean`: the FMU has no Boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *const Boolean,
) -> Status {
    call(c, "fmi2SetBoolean", |_| none_of("Boolean", nvr, vr))
}

/// `fmi2SetString`: the FMU has no String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    _value: *const FmiString,
) -> Status {
    call(c, "fmi2SetString", |_| none_of("String", nvr, vr))
}

/// `fmi2GetFMUstate`: saves the state into `*state` (a new one when `*state` is NULL).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuState) -> Status {
    call(c, "fmi2GetFMUstate", |inst| {
        // SAFETY: the importer's pointer.
        let slot = unsafe { out(state, "FMUstate") }?;
        let saved = inst.save();
        if slot.is_null() {
            *slot = inst.keep(saved);
        } else {
            *inst.snapshot_mut(*slot)? = saved;
        }
        Ok(Status::Ok)
    })
}

/// `fmi2SetFMUstate`: puts a saved state back.
#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: Component, state: FmuState) -> Status {
    call(c, "fmi2SetFMUstate", |inst| {
        let saved = inst.snapshot(state)?.clone();
        inst.restore(&saved)?;
        Ok(Status::Ok)
    })
}

/// `fmi2FreeFMUstate`: frees a saved state and sets `*state` to NULL (nothing for NULL).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuState) -> Status {
    call(c, "fmi2FreeFMUstate", |inst| {
        // SAFETY: the importer's pointer.
        let slot = unsafe { out(state, "FMUstate") }?;
        if !slot.is_null() {
            inst.release(*slot)?;
            *slot = std::ptr::null_mut();
        }
        Ok(Status::Ok)
    })
}

/// `fmi2SerializedFMUstateSize`.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    state: FmuState,
    size: *mut usize,
) -> Status {
    call(c, "fmi2SerializedFMUstateSize", |inst| {
        let n = state::size(inst.snapshot(state)?);
        // SAFETY: the importer's pointer.
        *unsafe { out(size, "size") }? = n;
        Ok(Status::Ok)
    })
}

/// `fmi2SerializeFMUstate`: `size` must be what `fmi2SerializedFMUstateSize` said.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    state: FmuState,
    serialized: *mut Byte,
    size: usize,
) -> Status {
    call(c, "fmi2SerializeFMUstate", |inst| {
        let bytes = state::serialize(inst.snapshot(state)?, &inst.guid);
        if size != bytes.len() {
            return Err(format!(
                "size {size}: the serialized state has {} bytes",
                bytes.len()
            ));
        }
        // SAFETY: the importer's array of `size` bytes.
        let dest = unsafe { slice_mut(serialized, size, "serializedState") }?;
        for (d, b) in dest.iter_mut().zip(&bytes) {
            *d = *b as Byte;
        }
        Ok(Status::Ok)
    })
}

/// `fmi2DeSerializeFMUstate`: a new saved state from bytes of `fmi2SerializeFMUstate`.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    serialized: *const Byte,
    size: usize,
    state: *mut FmuState,
) -> Status {
    call(c, "fmi2DeSerializeFMUstate", |inst| {
        // SAFETY: the importer's array of `size` bytes.
        let bytes = unsafe { slice(serialized, size, "serializedState") }?;
        let bytes: Vec<u8> = bytes.iter().map(|&b| b as u8).collect();
        let expected = inst.sim.save().len();
        let saved = state::deserialize(&bytes, &inst.guid, expected)?;
        // SAFETY: the importer's pointer.
        let slot = unsafe { out(state, "FMUstate") }?;
        *slot = inst.keep(saved);
        Ok(Status::Ok)
    })
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative="false"`).
#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const ValueReference,
    _n_unknown: usize,
    _known: *const ValueReference,
    _n_known: usize,
    _dv_known: *const Real,
    _dv_unknown: *mut Real,
) -> Status {
    call(c, "fmi2GetDirectionalDerivative", |_| {
        Err("this FMU provides no directional derivatives".into())
    })
}

/// `fmi2SetRealInputDerivatives`: refused (`canInterpolateInputs="false"`: inputs are held).
#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *const Real,
) -> Status {
    call(c, "fmi2SetRealInputDerivatives", |_| {
        Err("this FMU holds its inputs over a step; it takes no input derivatives".into())
    })
}

/// `fmi2GetRealOutputDerivatives`: refused (`maxOutputDerivativeOrder="0"`).
#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *mut Real,
) -> Status {
    call(c, "fmi2GetRealOutputDerivatives", |_| {
        Err("this FMU provides no output derivatives".into())
    })
}

/// How far a communication point may be from the FMU's time, relative to `max(1, |t|)`.
const TIME_TOLERANCE: f64 = 1e-9;

/// `fmi2DoStep`: integrates from `current` (the FMU's time) over `step` ≥ 0 with the inputs
/// held; refused before initialisation, for a negative or non-finite step, or from another time.
/// A failed integration (the implicit step not converging, the state blowing up) is refused
/// with the state as before.
#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: Component,
    current: Real,
    step: Real,
    _no_set_fmu_state_prior: Boolean,
) -> Status {
    call(c, "fmi2DoStep", |inst| {
        inst.expect(&[Phase::Step])?;
        if !(step.is_finite() && step >= 0.0) {
            return Err(format!(
                "communicationStepSize {step}: a step must be finite and not negative"
            ));
        }
        if !(current.is_finite()
            && (current - inst.t).abs() <= TIME_TOLERANCE * inst.t.abs().max(1.0))
        {
            return Err(format!(
                "currentCommunicationPoint {current} is not the FMU's time {}",
                inst.t
            ));
        }
        let n = inst.sim.step(current, step)?;
        inst.t = current + step;
        inst.log(
            Status::Ok,
            "logAll",
            &format!("stepped to t = {} in {n} steps", inst.t),
        );
        Ok(Status::Ok)
    })
}

/// `fmi2CancelStep`: refused (steps are never asynchronous).
#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: Component) -> Status {
    call(c, "fmi2CancelStep", |_| {
        Err("fmi2DoStep never returns fmi2Pending; there is no step to cancel".into())
    })
}

fn status_kind(kind: StatusKind) -> Result<(), String> {
    Err(format!(
        "status kind {kind} is not one this function reports"
    ))
}

/// `fmi2GetStatus`: `fmi2DoStepStatus` is `fmi2OK` (steps finish before they return).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Component,
    kind: StatusKind,
    value: *mut c_int,
) -> Status {
    call(c, "fmi2GetStatus", |_| {
        if kind != DO_STEP_STATUS {
            status_kind(kind)?;
        }
        // SAFETY: the importer's pointer.
        *unsafe { out(value, "value") }? = Status::Ok as c_int;
        Ok(Status::Ok)
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` is the FMU's time.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Component,
    kind: StatusKind,
    value: *mut Real,
) -> Status {
    call(c, "fmi2GetRealStatus", |inst| {
        if kind != LAST_SUCCESSFUL_TIME {
            status_kind(kind)?;
        }
        // SAFETY: the importer's pointer.
        *unsafe { out(value, "value") }? = inst.t;
        Ok(Status::Ok)
    })
}

/// `fmi2GetIntegerStatus`: no integer status.
#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    kind: StatusKind,
    _value: *mut Integer,
) -> Status {
    call(c, "fmi2GetIntegerStatus", |_| {
        status_kind(kind)?;
        Ok(Status::Error)
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` is false (the FMU never asks to stop).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: StatusKind,
    value: *mut Boolean,
) -> Status {
    call(c, "fmi2GetBooleanStatus", |_| {
        if kind != TERMINATED {
            status_kind(kind)?;
        }
        // SAFETY: the importer's pointer.
        *unsafe { out(value, "value") }? = 0;
        Ok(Status::Ok)
    })
}

/// `fmi2GetStringStatus`: no string status.
#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: Component,
    kind: StatusKind,
    _value: *mut FmiString,
) -> Status {
    call(c, "fmi2GetStringStatus", |_| {
        status_kind(kind)?;
        Ok(Status::Error)
    })
}
