//! The bundled scenes (`assets/scenes`), found by name: what `cage plan manus-door` and
//! Python's `cage.scenes` use.
//!
//! Entry points: [`path`] (a bundled scene's file), [`names`], [`resolve`] (a file, or else
//! a bundled scene's name), [`dir`].
//!
//! The folder is the source tree's `assets/scenes`, found from where this crate was built,
//! or `$CAGE_ASSETS/scenes` when that variable is set (a copy of the assets elsewhere).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The folder holding the bundled scene files.
pub fn dir() -> PathBuf {
    match std::env::var_os("CAGE_ASSETS") {
        Some(a) if !a.is_empty() => PathBuf::from(a).join("scenes"),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes"),
    }
}

/// The bundled scenes' names (file stems), sorted; empty when the folder is missing.
pub fn names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir())
        .map(|rd| {
            rd.filter_map(|e| e.ok()?.file_name().into_string().ok())
                .filter_map(|n| n.strip_suffix(".toml").map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// The scene file of the bundled scene `name` (`"wam-easy"`); an unknown name is
/// [`Error::UnknownName`] listing the bundled ones.
pub fn path(name: &str) -> Result<PathBuf> {
    let is_name = !name.is_empty() && Path::new(name).components().count() == 1;
    let file = dir().join(format!("{name}.toml"));
    if is_name && file.is_file() {
        // Named in messages as a plain path, not through the crate's folder.
        return Ok(file.canonicalize().unwrap_or(file));
    }
    Err(Error::UnknownName {
        file: dir().display().to_string(),
        kind: "bundled scene",
        name: name.to_string(),
        known: names(),
    })
}

/// A scene argument as a file: the path itself when it exists, else the bundled scene of
/// that name (a bare name without an extension). Neither is [`Error::Io`] (not found),
/// listing the bundled scenes when the argument looks like a name.
pub fn resolve(scene: &Path) -> Result<PathBuf> {
    if scene.exists() {
        return Ok(scene.to_path_buf());
    }
    let is_name = scene.extension().is_none() && scene.components().count() == 1;
    if is_name && let Ok(p) = path(&scene.to_string_lossy()) {
        return Ok(p);
    }
    let names = names();
    let why = if names.is_empty() || !is_name {
        "no such file".to_string()
    } else {
        format!("no such file, nor a bundled scene ({})", names.join(", "))
    };
    Err(Error::Io {
        path: scene.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::NotFound, why),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_scenes_are_found_by_name_and_unknown_names_list_them() {
        let p = path("wam-easy").unwrap();
        assert!(p.is_file() && p.ends_with("wam-easy.toml"), "{p:?}");
        assert!(names().iter().any(|n| n == "manus-door"));
        let e = path("wam-eazy").unwrap_err().to_string();
        assert!(e.contains("wam-eazy") && e.contains("wam-easy"), "{e}");
        assert!(path("../scenes/wam-easy").is_err());
        assert_eq!(resolve(Path::new("wam-easy")).unwrap(), p);
        let e = resolve(Path::new("no-such-scene")).unwrap_err().to_string();
        assert!(
            e.contains("nor a bundled scene") && e.contains("manus-door"),
            "{e}"
        );
        let e = resolve(Path::new("x/no.toml")).unwrap_err().to_string();
        assert!(e.contains("no such file") && !e.contains("bundled"), "{e}");
    }
}
