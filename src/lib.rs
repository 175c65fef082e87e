//! avc-tui: active vibration control of a flexible robot link with PZT patches.
//!
//! The crate is one core and thin clients:
//!
//! ```text
//!  profile ──► model (FE modes, couplings, FRFs, sampled loop)
//!     │            │
//!     │            ▼
//!     └──► bench (trait; SimBench = modal plant + signal chain)
//!                  │
//!          control (controller, clock, loop runner, commands/telemetry)
//!                  │                  ▲
//!          measure (settling, decrease, FRF, damping)  robot (DH, IK, motions → base excitation)
//!                  │
//!     clients: headless (plans → summary.json, CSV, SVG)   [TUI: later issue]
//! ```
//!
//! Nothing below `headless` and `cli` knows about terminals. See
//! `docs/architecture.md` for the data flow and the sign conventions.

pub mod bench;
pub mod control;
pub mod excitation;
pub mod experiment;
pub mod headless;
pub mod measure;
pub mod model;
pub mod profile;
pub mod report;
pub mod robot;
