//! Fuzzy inference engine with fuzzylite's semantics: Mamdani, Takagi–Sugeno, Tsukamoto and
//! hybrid engines, read from and written to the FuzzyLite Language (FLL).
//!
//! ```
//! let model = afrl_fuzzy::fll::parse(afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL).unwrap();
//! let mut engine = afrl_fuzzy::Engine::new(model).unwrap();
//! let mut out = [0.0];
//! engine.evaluate(&[0.0, 0.0], &mut out); // on target, vibrating: the safety lock
//! assert!(out[0] > 3.0);
//! ```

pub mod batch;
pub mod controllers;
mod defuzz;
pub mod engine;
pub mod expr;
pub mod fld;
pub mod fll;
pub mod hedge;
pub mod model;
pub mod norm;
pub mod ops;
pub mod rule;
pub mod term;

pub use batch::Batch;
pub use engine::{Compat, Engine};
pub use fll::FllError;
pub use model::Model;

/// Parses FLL text and builds an engine ready to evaluate, following C++ fuzzylite 7.
pub fn engine_from_fll(text: &str) -> Result<Engine, FllError> {
    let model = fll::parse(text)?;
    Engine::new(model).map_err(|message| FllError { line: 0, message })
}

/// Parses FLL text as the fuzzylite that `compat` names reads it and builds an engine that
/// follows it; also returns the reader's warnings (e.g. duplicate term names).
pub fn engine_from_fll_with(text: &str, compat: Compat) -> Result<(Engine, Vec<String>), FllError> {
    let parsed = fll::parse_with(text, compat)?;
    let engine = Engine::with_compat(parsed.model, compat).map_err(|message| FllError { line: 0, message })?;
    Ok((engine, parsed.warnings))
}
