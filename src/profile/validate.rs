//! TODO(skeleton): range checks.
