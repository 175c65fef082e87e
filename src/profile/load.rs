//! Finding and parsing profiles. TODO(skeleton): strict loading with file, line and column.

use std::path::{Path, PathBuf};

use super::Profile;

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

pub fn resolve_profile_path(name: &str) -> Result<PathBuf, ProfileError> {
    let p = Path::new(name);
    if p.exists() {
        return Ok(p.to_path_buf());
    }
    let candidate = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles").join(format!("{name}.toml"));
    if candidate.exists() {
        return Ok(candidate);
    }
    Err(ProfileError::Invalid { path: p.to_path_buf(), message: "no such profile".into() })
}

pub fn load_profile(name: &str) -> Result<Profile, ProfileError> {
    let path = resolve_profile_path(name)?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| ProfileError::Invalid { path: path.clone(), message: e.to_string() })?;
    toml::from_str(&text).map_err(|e| ProfileError::Invalid { path, message: e.to_string() })
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_bench_shaker_parses() {
        let p = super::load_profile("bench_shaker").expect("bench_shaker parses");
        assert_eq!(p.patches.len(), 2);
    }
}
