//! Reinforcement-learning episodes over the simulation: configuration ([`config`]),
//! observation layout ([`observation`]), reward ([`reward`]), one episode ([`episode`]) and a
//! parallel batch with autoreset ([`batch`]). The Python Gymnasium envs are thin views of a
//! [`Batch`].

pub mod batch;
pub mod config;
pub mod episode;
pub mod observation;
pub mod pool;
pub mod randomisation;
pub mod reset_bank;
pub mod reward;

pub use batch::{Autoreset, Batch, EnvInfo};
pub use config::{ActionMode, EnvConfig, RewardWeights, Scenario, ScenarioSi, Task};
pub use episode::{Episode, EpisodeParams, EpisodeSnapshot, ResetOptions, StepRecord};
pub use randomisation::Randomisation;
pub use reset_bank::ResetBank;
