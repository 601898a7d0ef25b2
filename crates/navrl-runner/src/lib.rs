//! The navrl runner as a library: everything a front end calls. The `navrl` CLI is argument
//! parsing over this crate, and so is the Python package; a sweep worker on another machine
//! runs the same code and writes the same run folder.
//!
//! | module | job |
//! |---|---|
//! | [`config`] | the TOML run config and its checks |
//! | [`toml_error`] | file:line:column and field names for config errors |
//! | [`import_cfg`] | the report's INI `config.cfg` to TOML |
//! | [`setup`] | environment and agent from a config |
//! | [`runner`] | train and evaluate loops, seeds |
//! | [`metrics`] | `metrics.csv`, `evals.csv`, `eval.json`, atomic writes |
//! | [`checkpoint`] | the checkpoint folder |
//! | [`plots`] | return, length and success charts |
//! | [`train`] | `navrl train`: a run folder from a config, or a resumed one |
//! | [`evaluate`] | `navrl eval`: a run folder's agent, greedily, on its task or another |
//! | [`render`] | `navrl render`: an episode drawn on its map |
//! | [`report`] | `navrl report`: the HTML page of run folders |
//! | [`maps`] | `navrl maps generate`: generated worlds as ROS maps with stored pairs |
//! | [`planner`] | Theta* on an inflated occupancy grid, waypoints |
//! | [`task_planner`] | the mission's automaton as a task planner over a map's places |
//! | [`export`] | `navrl export`: a run folder's actor as an ONNX model |
//! | [`experiment`] | `navrl experiment mapless`, `sapientino` and `missions`: the studies end to end |
//! | [`sweep`] | `navrl sweep`: seeds x a grid of config values, locally or on a Ray cluster |
//! | [`error`] | the error type and the exit code each kind maps to |
//!
//! Option structs (`TrainArgs`, `EvalArgs`, ...) are plain structs; with the `clap` feature
//! they also derive the CLI's argument parsers, so the CLI and the library cannot drift apart.

pub mod checkpoint;
pub mod config;
pub mod error;
pub mod evaluate;
pub mod experiment;
pub mod export;
pub mod import_cfg;
pub mod maps;
pub mod metrics;
pub mod parallel;
pub mod planner;
pub mod plots;
pub mod render;
pub mod report;
pub mod runner;
pub mod setup;
pub mod sweep;
pub mod task_planner;
pub mod toml_error;
pub mod train;

pub use error::CliError;
