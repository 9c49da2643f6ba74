//! `scraper_sim.Simulation`: the model stepped from Python, a closed loop without the bus. The
//! caller is the controller: it reads `.outputs` and answers with the next tick's inputs.

use crate::outputs::{to_dict, verdict_text};
use crate::value_error;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use sim_core::snapshot::Snapshot;
use sim_core::transducers::{CHANNELS, ChannelSpec, channel_specs};
use sim_core::{Inputs, Outputs};

#[pyclass(module = "scraper_sim")]
pub struct Simulation {
    sim: sim_core::Simulation,
    specs: [ChannelSpec; CHANNELS],
}

#[pymethods]
impl Simulation {
    /// A simulation at tick 0 with `config` (None = the bundled joy-bls, a bundled name, or a
    /// TOML file), `overrides` (`{"section.key": value}`) and the noise `seed`.
    #[new]
    #[pyo3(signature = (config=None, overrides=None, seed=None))]
    fn new(
        config: Option<String>,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let seed: u64 = match seed {
            None => 1,
            Some(s) => s
                .extract()
                .map_err(|_| value_error(anyhow::anyhow!("seed {s}: expected an integer 0 ≤ seed < 2^64")))?,
        };
        let sets = crate::config::override_args(overrides)?;
        let params = crate::config::load(config.as_deref(), &sets).map_err(value_error)?;
        let specs = channel_specs(&params);
        Ok(Self { sim: sim_core::Simulation::new(params, seed), specs })
    }

    /// Applies `inputs` (see `scraper_sim.inputs()`) at the next tick, then steps `ticks` ticks
    /// (the controller's frame stays latched). Returns the commands' verdicts, in order.
    #[pyo3(signature = (inputs=None, ticks=1))]
    fn step(
        &mut self,
        py: Python<'_>,
        inputs: Option<&Bound<'_, PyDict>>,
        ticks: i64,
    ) -> PyResult<Vec<String>> {
        if ticks < 1 {
            return Err(value_error(anyhow::anyhow!("ticks {ticks}: expected an integer ≥ 1")));
        }
        let commands = match inputs {
            Some(d) => crate::inputs::commands(d, self.sim.state().control).map_err(value_error)?,
            None => Vec::new(),
        };
        let sim = &mut self.sim;
        let verdicts = py.detach(move || {
            let first = sim.step(&Inputs { commands: &commands });
            let verdicts: Vec<String> = first.verdicts().iter().map(verdict_text).collect();
            for _ in 1..ticks {
                sim.step(&Inputs { commands: &[] });
            }
            verdicts
        });
        Ok(verdicts)
    }

    /// The last tick's outputs: the CSV's columns and the switchgear status.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o: &Outputs = self.sim.outputs();
        to_dict(py, o, &self.specs)
    }

    /// Ticks stepped so far.
    #[getter]
    fn tick(&self) -> u64 {
        self.sim.tick()
    }

    /// Sim time now (s).
    #[getter]
    fn time_s(&self) -> f64 {
        self.sim.now_ns() as f64 / 1.0e9
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.sim.seed()
    }

    /// The whole state as bytes (the format of `scraper-hmi snapshot save`).
    fn snapshot<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &Snapshot::of(&mut self.sim).to_bytes())
    }

    /// Goes back to the state of `snapshot()`'s bytes (its params and seed too).
    fn restore(&mut self, data: &[u8]) -> PyResult<()> {
        let sim = Snapshot::from_bytes(data).and_then(Snapshot::restore).map_err(value_error)?;
        self.specs = channel_specs(sim.params());
        self.sim = sim;
        Ok(())
    }

    /// The scenarios S1–S8.
    #[staticmethod]
    fn scenarios(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
        crate::catalogue::scenarios(py)
    }

    /// The faults, with their magnitudes' units and ranges.
    #[staticmethod]
    fn faults(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
        crate::catalogue::faults(py)
    }

    /// The inputs `step` takes, with their units and ranges.
    #[staticmethod]
    fn inputs(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
        crate::catalogue::inputs(py)
    }
}
