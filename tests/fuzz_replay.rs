//! Replays the fuzz corpus (fuzz/corpus/TARGET) and every crash found so far
//! (fuzz/regressions/TARGET) through the fuzz targets' code on stable: none may panic.
//! scripts/fuzz runs the fuzzers themselves (nightly).

use std::path::PathBuf;

fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(kind)
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| {
            d.map(|e| e.unwrap().path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn every_corpus_and_regression_input_returns_without_panicking() {
    for target in cage::fuzzing::TARGETS {
        let corpus = inputs("corpus", target);
        assert!(!corpus.is_empty(), "fuzz/corpus/{target} is empty");
        let regressions = inputs("regressions", target);
        for path in corpus.iter().chain(&regressions) {
            let data = std::fs::read(path).unwrap();
            let outcome = std::panic::catch_unwind(|| cage::fuzzing::run(target, &data));
            assert!(outcome.is_ok(), "{target}: {} panicked", path.display());
        }
    }
}

#[test]
fn the_seed_inputs_are_real_files_that_load() {
    // The seeds (the named files; libFuzzer names what it adds by hash) must exercise the
    // readers past their first check: the bundled scenes load, the meshes read.
    let seeds = |target: &str, ext: &[&str]| -> Vec<PathBuf> {
        inputs("corpus", target)
            .into_iter()
            .filter(|p| p.extension().is_some_and(|e| ext.iter().any(|x| e == *x)))
            .collect()
    };
    let dir = cage::fuzzing::scenes_dir();
    let scenes = seeds("scene", &["toml"]);
    assert_eq!(scenes.len(), 7);
    for f in scenes {
        let text = std::fs::read_to_string(&f).unwrap();
        let s = cage::scene::Scene::from_toml(
            &text,
            dir.join(f.file_name().unwrap()),
            &Default::default(),
        );
        assert!(s.is_ok(), "{}: {}", f.display(), s.err().unwrap());
    }
    let meshes = seeds("mesh", &["stl", "obj", "dae"]);
    assert_eq!(meshes.len(), 4);
    for f in meshes {
        let data = std::fs::read(&f).unwrap();
        let ext = ["stl", "obj", "dae"][(data[0] % 3) as usize];
        let m = cage::geometry::load_mesh_bytes(
            &data[1..],
            std::path::Path::new(&format!("seed.{ext}")),
            [1.0; 3],
        );
        assert!(
            m.as_ref().is_ok_and(|(v, f)| v.len() >= 8 && f.len() == 12),
            "{}: {:?}",
            f.display(),
            m.err()
        );
    }
}
