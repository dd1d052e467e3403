//! An FMU instance: its simulation, where it is in the FMI 2.0 co-simulation state machine, its
//! logger, and the saved states it handed out; the registry of live instances that lets every
//! call refuse a pointer that is not one.

use std::collections::HashSet;
use std::ffi::{c_int, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, PoisonError};

use crate::fmi2::{Component, ComponentEnvironment, FmuState, Logger, Status};
use crate::sim::Simulation;

/// Where an instance is in the co-simulation state machine (FMI 2.0, section 4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`: parameters and start values may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Stepping.
    Step,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an internal error: only `fmi2Reset`, `fmi2SetFMUstate` and `fmi2FreeInstance`.
    Failed,
}

impl Phase {
    /// The phase's number in a serialized state.
    pub fn code(self) -> u8 {
        match self {
            Phase::Instantiated => 0,
            Phase::Initialization => 1,
            Phase::Step => 2,
            Phase::Terminated => 3,
            Phase::Failed => 4,
        }
    }

    /// The phase of a number from [`code`](Phase::code).
    pub fn from_code(c: u8) -> Option<Phase> {
        [
            Phase::Instantiated,
            Phase::Initialization,
            Phase::Step,
            Phase::Terminated,
            Phase::Failed,
        ]
        .into_iter()
        .find(|p| p.code() == c)
    }

    /// How a message names the phase.
    pub fn describe(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated (before fmi2EnterInitializationMode)",
            Phase::Initialization => "in initialization mode",
            Phase::Step => "stepping (after fmi2ExitInitializationMode)",
            Phase::Terminated => "terminated",
            Phase::Failed => "failed after an internal error (fmi2Reset it)",
        }
    }
}

/// A saved state (`fmi2FMUstate`).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The phase.
    pub phase: Phase,
    /// The time.
    pub t: f64,
    /// What [`Simulation::save`] gave.
    pub values: Vec<f64>,
}

/// The log categories of the description, in order.
pub const CATEGORIES: [&str; 3] = ["logStatusError", "logStatusWarning", "logAll"];

/// One instance.
pub struct Instance {
    /// The importer's name for it.
    pub name: CString,
    logger: Option<Logger>,
    env: ComponentEnvironment,
    /// Whether `loggingOn`: messages of status OK are sent only then.
    pub logging: bool,
    /// Categories switched on by `fmi2SetDebugLogging` (all when empty).
    pub categories: Vec<String>,
    /// The phase.
    pub phase: Phase,
    /// The simulation.
    pub sim: Box<dyn Simulation>,
    /// The time.
    pub t: f64,
    /// The GUID (serialized states carry its hash).
    pub guid: String,
    /// The saved states handed out and not yet freed.
    pub states: HashSet<usize>,
}

/// The live instances, by address.
static INSTANCES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);

fn registry<T>(f: impl FnOnce(&mut HashSet<usize>) -> T) -> T {
    let mut guard = INSTANCES.lock().unwrap_or_else(PoisonError::into_inner);
    f(guard.get_or_insert_with(HashSet::new))
}

/// Escapes a message for the `printf`-like logger: `%` as `%%`, and `#` (which FMI 2.0 reserves
/// for value references, `#r12#`) as `##`.
pub fn escape(message: &str) -> CString {
    let text = message
        .replace('%', "%%")
        .replace('#', "##")
        .replace('\0', " ");
    CString::new(text).unwrap_or_default()
}

/// Sends a message to a logger.
pub(crate) fn send(
    logger: Option<Logger>,
    env: ComponentEnvironment,
    name: &CString,
    status: Status,
    category: &str,
    message: &str,
) {
    let Some(logger) = logger else { return };
    let category = CString::new(category).unwrap_or_default();
    let message = escape(message);
    // SAFETY: the importer's logger, called as fmi2CallbackLogger with valid strings (no
    // arguments after the format, which has no conversions left after escaping).
    unsafe {
        logger(
            env,
            name.as_ptr(),
            status as c_int,
            category.as_ptr(),
            message.as_ptr(),
        );
    }
}

impl Instance {
    /// A new instance (not yet registered).
    pub fn new(
        name: CString,
        logger: Option<Logger>,
        env: ComponentEnvironment,
        logging: bool,
        sim: Box<dyn Simulation>,
        guid: String,
    ) -> Instance {
        Instance {
            name,
            logger,
            env,
            logging,
            categories: Vec::new(),
            phase: Phase::Instantiated,
            sim,
            t: 0.0,
            guid,
            states: HashSet::new(),
        }
    }

    /// Logs `message`: errors and warnings always, other messages when logging is on and the
    /// category is switched on.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        let wanted = matches!(status, Status::Error | Status::Fatal | Status::Warning)
            || (self.logging
                && (self.categories.is_empty()
                    || self
                        .categories
                        .iter()
                        .any(|c| c == category || c == "logAll")));
        if wanted {
            send(self.logger, self.env, &self.name, status, category, message);
        }
    }

    /// Logs an error and returns `fmi2Error`.
    pub fn error(&self, message: &str) -> Status {
        self.log(Status::Error, "logStatusError", message);
        Status::Error
    }

    /// Requires one of `phases`.
    ///
    /// # Errors
    /// A message naming the phase the instance is in.
    pub fn expect(&self, phases: &[Phase]) -> Result<(), String> {
        if phases.contains(&self.phase) {
            Ok(())
        } else {
            Err(format!(
                "not allowed while the instance is {}",
                self.phase.describe()
            ))
        }
    }

    /// Registers the instance and hands its address to the importer.
    pub fn register(self) -> Component {
        let ptr = Box::into_raw(Box::new(self));
        registry(|r| r.insert(ptr as usize));
        ptr.cast()
    }

    /// Removes `c` from the registry and frees it, with its saved states; nothing for a pointer
    /// that is not a live instance.
    pub fn free(c: Component) {
        if registry(|r| r.remove(&(c as usize))) {
            // SAFETY: `c` was registered by `register` (a leaked Box<Instance>) and is removed
            // from the registry, so it is freed once.
            let instance = unsafe { Box::from_raw(c.cast::<Instance>()) };
            for s in &instance.states {
                // SAFETY: every address in `states` is a leaked Box<Snapshot> of this instance.
                drop(unsafe { Box::from_raw(*s as *mut Snapshot) });
            }
        }
    }

    /// Registers a saved state of this instance.
    pub fn keep(&mut self, s: Snapshot) -> FmuState {
        let ptr = Box::into_raw(Box::new(s));
        self.states.insert(ptr as usize);
        ptr.cast()
    }

    /// The saved state at `s`, when it is one of this instance's.
    pub fn snapshot(&self, s: FmuState) -> Result<&Snapshot, String> {
        if s.is_null() || !self.states.contains(&(s as usize)) {
            return Err("the FMU state is not one this instance saved (or it was freed)".into());
        }
        // SAFETY: a live Box<Snapshot> of this instance (checked above).
        Ok(unsafe { &*s.cast::<Snapshot>() })
    }

    /// The saved state at `s`, mutable.
    pub fn snapshot_mut(&mut self, s: FmuState) -> Result<&mut Snapshot, String> {
        self.snapshot(s)?;
        // SAFETY: as in `snapshot`; `&mut self` makes this the only reference.
        Ok(unsafe { &mut *s.cast::<Snapshot>() })
    }

    /// Frees a saved state of this instance.
    pub fn release(&mut self, s: FmuState) -> Result<(), String> {
        self.snapshot(s)?;
        self.states.remove(&(s as usize));
        // SAFETY: a live Box<Snapshot> of this instance, now unregistered: freed once.
        drop(unsafe { Box::from_raw(s.cast::<Snapshot>()) });
        Ok(())
    }

    /// The current state.
    pub fn save(&self) -> Snapshot {
        Snapshot {
            phase: self.phase,
            t: self.t,
            values: self.sim.save(),
        }
    }

    /// Puts a saved state back.
    ///
    /// # Errors
    /// When its numbers do not fit this instance's model.
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), String> {
        self.sim.restore(&s.values)?;
        self.phase = s.phase;
        self.t = s.t;
        Ok(())
    }
}

/// Runs `f` on the instance at `c`, for the FMI function `function`: `fmi2Error` for a pointer
/// that is not a live instance (nothing to log to); an `Err` logged as the call's error; a panic
/// caught, logged, and the instance marked [`Phase::Failed`].
pub fn call(
    c: Component,
    function: &str,
    f: impl FnOnce(&mut Instance) -> Result<Status, String>,
) -> Status {
    if c.is_null() || !registry(|r| r.contains(&(c as usize))) {
        return Status::Error;
    }
    let ptr = c.cast::<Instance>();
    // SAFETY: a live registered instance; FMI calls on one instance do not overlap, so this is
    // the only reference while the call runs.
    let result = catch_unwind(AssertUnwindSafe(|| f(unsafe { &mut *ptr })));
    // SAFETY: as above; the closure and its borrow have ended.
    let instance = unsafe { &mut *ptr };
    match result {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => instance.error(&format!("{function}: {message}")),
        Err(panic) => {
            instance.phase = Phase::Failed;
            instance.error(&format!(
                "{function}: internal error ({}); the instance must be reset",
                furuta::panic_message(panic.as_ref())
            ))
        }
    }
}
