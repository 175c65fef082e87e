//! The terminal UI: one more client of the core, like headless. The control
//! loop runs on its own thread (`control::thread`), paced by the wall
//! clock; this module only sends `Command`s and folds `Telemetry`.
//!
//! The shape of the best ratatui apps: one state ([`app::App`]), one
//! `update(&mut App, Message) -> Vec<Effect>` ([`update`]) that keys and
//! telemetry both go through, a keymap ([`keymap`]) from keys to actions,
//! and pure render functions, one file per panel ([`render`]). [`run`]
//! owns the terminal: setup and restore, the `select!` loop over key
//! input, telemetry, signals and the frame tick, and every way out
//! (q, Ctrl-C, SIGTERM/SIGHUP/SIGINT, a panic in either thread) leaves the
//! loop disarmed with the actuators at 0 V and the terminal restored.
//!
//! Nothing in the core imports this module or a terminal crate.

pub mod actuator_log;
pub mod app;
pub mod fold;
pub mod frf;
pub mod headless_result;
pub mod keymap;
pub mod measure;
pub mod predict;
pub mod record;
pub mod render;
pub mod run;
pub mod trigger;
pub mod update;

pub use app::{App, Config, Theme};
pub use predict::{Prediction, Predictor};
pub use update::{update, Effect, Message};
