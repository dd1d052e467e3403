//! The shared library inside furuta's FMUs: the FMI 2.0 co-simulation functions, written in
//! Rust, for every shipped model (compiled in) and for model files (interpreted from the FMU's
//! resources).
//!
//! `furuta fmu MODEL|FILE.rs --out model.fmu` zips this library as
//! `binaries/linux64/<modelIdentifier>.so` with a `modelDescription.xml` and the run settings in
//! `resources/` ([`furuta::fmu::Config`]): which model, the integrator (LGVI or RK4) and its
//! step. `fmi2Instantiate` reads them; `fmi2DoStep` integrates on the manifold at a fixed
//! internal step of at most the configured one, with the inputs held over the communication
//! step. See `docs/fmu.md` for the variables and for using the FMU in Simulink, OpenModelica and
//! FMPy.
//!
//! Every call checks its arguments and the instance's phase and returns `fmi2Error` with a
//! message to the importer's logger when they are wrong (a NULL or unknown pointer, an unknown
//! value reference, a non-finite value, a parameter out of its kind's range, a step before
//! initialisation or of negative size); a refused call changes nothing. Panics are caught at the
//! C boundary.
//!
//! The [`ffi`] functions are also callable from Rust (the tests and the benchmark do, without
//! loading the library):
//!
//! ```
//! use std::ffi::CString;
//! use furuta_fmu::ffi::*;
//! use furuta_fmu::fmi2::{CallbackFunctions, Status, CO_SIMULATION};
//!
//! // The resources of an FMU of the conventional pendulum, as `furuta fmu` writes them.
//! let dir = std::env::temp_dir().join(format!("furuta-fmu-doc-{}", std::process::id()));
//! let guid = furuta_fmu::testing::write_resources(&dir, "conventional", "lgvi", 1e-3).unwrap();
//! let callbacks = CallbackFunctions {
//!     logger: None,
//!     allocate_memory: None,
//!     free_memory: None,
//!     step_finished: None,
//!     component_environment: std::ptr::null_mut(),
//! };
//! let (name, guid) = (CString::new("doc").unwrap(), CString::new(guid).unwrap());
//! let location = CString::new(format!("file://{}", dir.display())).unwrap();
//! unsafe {
//!     let c = fmi2Instantiate(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), location.as_ptr(),
//!                             &callbacks, 0, 0);
//!     assert!(!c.is_null());
//!     assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
//!     assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
//!     assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), Status::Ok);
//!     // A negative step is refused, and the instance lives on.
//!     assert_eq!(fmi2DoStep(c, 0.01, -0.01, 1), Status::Error);
//!     let mut t = 0.0;
//!     assert_eq!(fmi2GetRealStatus(c, furuta_fmu::fmi2::LAST_SUCCESSFUL_TIME, &mut t), Status::Ok);
//!     assert_eq!(t, 0.01);
//!     fmi2FreeInstance(c);
//! }
//! # std::fs::remove_dir_all(&dir).ok();
//! ```

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

pub mod ffi;
pub mod fmi2;
pub mod instance;
pub mod load;
pub mod sim;
pub mod state;
pub mod testing;
