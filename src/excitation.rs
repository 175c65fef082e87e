//! TODO(skeleton): excitation sources.
