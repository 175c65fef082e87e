//! avc-tui: active vibration control of a flexible robot link with PZT patches.
//!
//! The crate is one core and thin clients:
//!
//! ```text
//!  profile ──► model (FE modes, couplings, FRFs, sampled loop)
//!     │            │
//!     │            ▼
//!     ├──► excitation / robot ──► bench (trait; SimBench = modal plant + signal chain)
//!     │                                   │
//!     │                    control (controller, clock, loop runner, thread, channels)
//!     │                                   │ runs
//!     │                    experiment (settling, sustained, sweep) on measure
//!     ▼                                   │
//!  clients: headless (plans → summary.json, CSV, SVG via report), cli, tui (ratatui, live)
//! ```
//!
//! Nothing below the clients (`headless`, `tui`, the binary's `cli`) prints
//! or knows about terminals; only `tui` imports ratatui and crossterm. See `docs/architecture.md` for the data flow, the exit paths
//! and the sign conventions.

pub mod bench;
pub mod commission;
pub mod control;
pub mod excitation;
pub mod experiment;
pub mod headless;
pub mod identify;
pub mod measure;
pub mod model;
pub mod profile;
pub mod report;
pub mod robot;
pub mod signals;
pub mod tui;
