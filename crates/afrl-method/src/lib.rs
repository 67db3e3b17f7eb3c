//! The AF-RL method (paper section 3): a fuzzy stability supervisor sets each robot's penalty
//! multiplier from its velocity tracking error and a stability index, every policy step; a fuzzy
//! terrain controller (section 5.3) sets five reward scales per robot from the step height of
//! the tile it is on.
//!
//! The paper computes the stability index "from the variance of the action noise", but PPO's
//! action noise is one parameter shared by all robots, so it cannot tell one robot's vibration
//! from another's (see docs/method.md). afrl measures each robot's high-frequency motion instead:
//! the mean squared joint acceleration, averaged over a short window.

pub mod supervisor;
pub mod phases;
pub mod plateau;
pub mod terrain;

pub use supervisor::{StabilitySupervisor, SupervisorConfig, SupervisorError, SupervisorState, SupervisorVariant};
pub use plateau::{PlateauDetector, PlateauRule};
pub use terrain::{TerrainController, TerrainControllerConfig, TerrainControllerError};
