//! Profiles: a bench, its calibration and an experiment plan, in TOML.
//!
//! [`schema`] holds the serde types (every table is `deny_unknown_fields`);
//! [`load`] finds a profile by name in `profiles/`, among the [`builtin`]
//! ones or by path, parses it
//! strictly and reports errors with file, line and column; [`validate`]
//! applies the range checks and names the field and the allowed range.

pub mod builtin;
pub mod load;
pub mod schema;
pub mod validate;

pub use load::{load_profile, resolve_profile_path, ProfileError};
pub use schema::*;
