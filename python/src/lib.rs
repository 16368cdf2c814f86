//! `import chasles`: the chasles kinematics, dynamics and device client for Python,
//! on numpy arrays (PyO3 + rust-numpy; built with maturin, see python/README.md).
//!
//! Everything is a thin layer over `chasles-host` and `chasles-core`: the same
//! computations, checks and messages as the `chasles` CLI.

mod anyn;
mod arrays;
mod device;
mod errors;
mod ik;
mod plan;
mod robot;

use pyo3::prelude::*;

/// Serial-arm kinematics, dynamics and the chasles controller client, on numpy arrays.
#[pymodule]
fn chasles(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TWIST_ORDER", chasles_host::offline::TWIST_ORDER)?;
    m.add("MAX_JOINTS", chasles_host::MAX_JOINTS)?;
    errors::register(m)?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<ik::IkResult>()?;
    m.add_class::<plan::Trajectory>()?;
    m.add_class::<plan::LinePlan>()?;
    m.add_class::<device::Device>()?;
    m.add_class::<device::Frame>()?;
    m.add_class::<device::MoveResult>()?;
    m.add_class::<device::TelemetryStream>()?;
    Ok(())
}
