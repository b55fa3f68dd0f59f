//! `talus._talus`: the compiled half of the Python package. Every number comes from the talus
//! library itself; this file only converts between Python and Rust and releases the GIL while
//! the library computes. The Python half (`talus/__init__.py`) builds the DataFrames.
//!
//! Summaries and reports cross as JSON text, not through pythonize: the dict Python builds is then
//! exactly `json.load` of the file the CLI writes (NaN as null included), and parsing the paper's
//! 8.7 kB summary.json takes 86 µs in CPython 3.12, 0.2 % of the 40 ms run that made it.

mod atlas;
mod commands;
mod errors;
mod files;
mod fit;
mod frames;
mod statics;

use pyo3::prelude::*;

use crate::{atlas::*, commands::*, files::*, fit::*, statics::*};

/// The compiled half of the talus package.
#[pymodule]
fn _talus(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", talus::io::stamp::TALUS_VERSION)?;
    m.add_class::<PyAtlas>()?;
    m.add_class::<RunOutput>()?;
    m.add_class::<Identified>()?;
    m.add_class::<TradeoffOutput>()?;
    m.add_class::<BatchOutput>()?;
    m.add_class::<ImportOutput>()?;
    m.add_class::<PyCalibration>()?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps, m)?)?;
    m.add_function(wrap_pyfunction!(spatial_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(output_families, m)?)?;
    m.add_function(wrap_pyfunction!(steps, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(file_toml, m)?)?;
    m.add_function(wrap_pyfunction!(file_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_file, m)?)?;
    m.add_function(wrap_pyfunction!(merge_shards, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(promote, m)?)?;
    m.add_function(wrap_pyfunction!(tradeoff, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(export_osim, m)?)?;
    m.add_function(wrap_pyfunction!(import_osim, m)?)?;
    m.add_function(wrap_pyfunction!(plot, m)?)?;
    m.add_function(wrap_pyfunction!(selftest, m)?)?;
    m.add_function(wrap_pyfunction!(fit_law, m)?)?;
    m.add_function(wrap_pyfunction!(law_force, m)?)?;
    Ok(())
}
