//! Image sequences for `--video`: a folder, or a file-name pattern with `*` and `?`.
//!
//! `frames/*.png` lists the files of `frames/` whose names match (`*` any run of characters,
//! `?` one character, everything else literally, case-sensitive); a folder alone lists all its
//! files. Wildcards are allowed in the file-name part only. Names starting with a dot are left
//! out unless the pattern starts with one. The files come in natural order of their names
//! (`crate::io::natural_sort`: `f2` before `f10`).

use crate::error::{DrapeError, Result};
use crate::io::natural_sort::sort_paths;
use std::path::{Path, PathBuf};

/// True when `name` matches `pattern` (`*` and `?` wildcards, see the module docs).
pub fn matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut i, mut j) = (0, 0);
    // Position of the last `*` in the pattern and of the name when it was met.
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || (p[i] != '*' && p[i] == n[j])) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            // Let the last star swallow one more character.
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// The files named by `pattern` (see the module docs), in natural order. Errors name the folder:
/// missing, unreadable, a wildcard in a folder name, or nothing matching.
pub fn expand(pattern: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(pattern);
    let bad = |p: &Path, message: String| DrapeError::Sequence {
        path: p.to_path_buf(),
        message,
    };
    let wild = |s: &str| s.contains(['*', '?']);
    let (dir, name_pattern) = if path.is_dir() {
        (path.to_path_buf(), "*".to_string())
    } else {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| bad(path, "not a file pattern".into()))?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        (dir.to_path_buf(), name)
    };
    if wild(&dir.to_string_lossy()) {
        return Err(bad(
            &dir,
            "wildcards are only allowed in the file name, not in folder names".into(),
        ));
    }
    if !dir.is_dir() {
        return Err(bad(&dir, "folder does not exist".into()));
    }
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(|e| DrapeError::io(&dir, e))? {
        let p = entry.map_err(|e| DrapeError::io(&dir, e))?.path();
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let hidden = name.starts_with('.') && !name_pattern.starts_with('.');
        if !hidden && p.is_file() && matches(&name_pattern, &name) {
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err(bad(&dir, format!("no file matches '{name_pattern}'")));
    }
    sort_paths(&mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(matches("*.png", "f1.png"));
        assert!(matches("f?.png", "f1.png"));
        assert!(!matches("f?.png", "f10.png"));
        assert!(matches("f*0.png", "f10.png"));
        assert!(matches("*a*b*", "xaybz"));
        assert!(!matches("*a*b", "xaybz"));
        assert!(matches("*", ""));
        assert!(!matches("?", ""));
        assert!(matches("a**b", "ab"));
        assert!(!matches("*.png", "f1.PNG"));
        assert!(matches("日?.png", "日本.png"));
    }

    #[test]
    fn expands_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["f10.png", "f2.png", "f1.png", "notes.txt", ".f3.png"] {
            std::fs::write(dir.path().join(n), b"x").unwrap();
        }
        let pat = format!("{}/f*.png", dir.path().display());
        let names: Vec<String> = expand(&pat)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["f1.png", "f2.png", "f10.png"]);
        assert_eq!(expand(&dir.path().display().to_string()).unwrap().len(), 4);
        assert!(expand(&format!("{}/*.gif", dir.path().display())).is_err());
        assert!(expand(&format!("{}/*/x.png", dir.path().display())).is_err());
        assert!(expand("/nonexistent-drape-folder/*.png").is_err());
    }
}
