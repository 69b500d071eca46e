//! Path rules: manifest paths are relative and stay inside the manifest's folder.

use std::path::{Component, Path, PathBuf};

/// Resolves `relative` against `folder`, requiring that it is relative, stays inside `folder`
/// (lexically and after following links) and names an existing file.
///
/// Returns the joined path, or a sentence saying what was expected.
pub fn resolve_inside(folder: &Path, relative: &Path) -> Result<PathBuf, String> {
    if relative.as_os_str().is_empty() {
        return Err("a non-empty path".into());
    }
    if relative.is_absolute() || relative.components().any(|c| matches!(c, Component::Prefix(_) | Component::RootDir)) {
        return Err(format!("a path relative to the manifest's folder, found absolute `{}`", relative.display()));
    }
    let mut depth: i64 = 0;
    for c in relative.components() {
        match c {
            Component::ParentDir => depth -= 1,
            Component::Normal(_) => depth += 1,
            _ => {}
        }
        if depth < 0 {
            return Err(format!("a path inside the manifest's folder, found `{}` which escapes it", relative.display()));
        }
    }
    let joined = folder.join(relative);
    let meta = std::fs::metadata(&joined).map_err(|e| format!("an existing file, `{}`: {e}", joined.display()))?;
    if !meta.is_file() {
        return Err(format!("a file, `{}` is a folder", joined.display()));
    }
    let (real, base) = (joined.canonicalize(), folder.canonicalize());
    if let (Ok(real), Ok(base)) = (real, base) {
        if !real.starts_with(&base) {
            return Err(format!("a file inside the manifest's folder, `{}` links outside it", relative.display()));
        }
    }
    Ok(joined)
}
