//! Many independent evaluations at once, in structure-of-arrays layout.

use crate::engine::Engine;

/// N independent evaluations: one column of N values per variable.
///
/// Each row keeps its own output and previous values, so lock-previous and functions of output
/// variables behave per row exactly as N separate engines would. Made by [`Engine::new_batch`].
///
/// ```
/// use afrl_fuzzy::{controllers::STABILITY_SUPERVISOR_FLL, engine_from_fll};
/// let mut engine = engine_from_fll(STABILITY_SUPERVISOR_FLL).unwrap();
/// let (error, stability) = (engine.input_index("velocity_error").unwrap(), engine.input_index("stability_index").unwrap());
/// let mut batch = engine.new_batch(3);
/// batch.input_mut(error).copy_from_slice(&[0.0, 0.0, 0.9]);
/// batch.input_mut(stability).copy_from_slice(&[1.0, 0.0, 1.0]);
/// engine.process_batch(&mut batch);
/// let penalty = batch.output(engine.output_index("penalty_multiplier").unwrap());
/// assert!(penalty[0] < 1.0 && penalty[1] > 3.6 && penalty[2] > 3.6);
/// ```
#[derive(Clone, Debug)]
pub struct Batch {
    rows: usize,
    inputs: Vec<Vec<f64>>,
    outputs: Vec<Vec<f64>>,
    previous: Vec<Vec<f64>>,
}

impl Batch {
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Column of input variable `i`, one value per row.
    pub fn input_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.inputs[i]
    }
    pub fn input(&self, i: usize) -> &[f64] {
        &self.inputs[i]
    }
    /// Column of output variable `o` after the last evaluation.
    pub fn output(&self, o: usize) -> &[f64] {
        &self.outputs[o]
    }
}

impl Engine {
    pub fn new_batch(&self, rows: usize) -> Batch {
        let (ni, no) = (self.model.inputs.len(), self.model.outputs.len());
        Batch {
            rows,
            inputs: vec![vec![0.0; rows]; ni],
            outputs: vec![vec![f64::NAN; rows]; no],
            previous: vec![vec![f64::NAN; rows]; no],
        }
    }

    /// Evaluates every row of `batch` as its own engine instance would. Allocates nothing.
    ///
    /// # Panics
    /// If `batch` was made by an engine with other variables.
    pub fn process_batch(&mut self, batch: &mut Batch) {
        assert!(
            batch.inputs.len() == self.model.inputs.len() && batch.outputs.len() == self.model.outputs.len(),
            "batch made for another engine"
        );
        for r in 0..batch.rows {
            for (i, col) in batch.inputs.iter().enumerate() {
                self.set_input(i, col[r]);
            }
            for (o, col) in batch.outputs.iter().enumerate() {
                self.state.outputs[o] = col[r];
                self.state.previous[o] = batch.previous[o][r];
            }
            self.process();
            for (o, col) in batch.outputs.iter_mut().enumerate() {
                col[r] = self.state.outputs[o];
                batch.previous[o][r] = self.state.previous[o];
            }
        }
    }
}
