//! The layering of ARCHITECTURE.md ("Layers"), as a test: a crate depends only on crates of
//! lower layers — in its `[dependencies]` and in every `kinanim_*` path of its non-test
//! sources — and the dev-only crates are nobody's dependency.
//!
//! A deliberately wrong import is caught: kinanim-io (layer 1) importing the renderer (layer 4),
//!
//! ```text
//! // crates/kinanim-io/src/lib.rs
//! use kinanim_render::plot::Plot;
//! ```
//!
//! is reported as `kinanim-io (layer 1) uses kinanim-render (layer 4) in src/lib.rs:1`
//! (checked below by `a_wrong_import_is_reported`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Crate name → layer (`None`: dev-only), from ARCHITECTURE.md's `- layer N: a, b` lines.
fn layers() -> BTreeMap<String, Option<usize>> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md")).unwrap();
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let Some(rest) = line.trim().strip_prefix("- ") else { continue };
        let (level, names) = match rest.split_once(':') {
            Some((l, n)) if l.starts_with("layer ") => (l["layer ".len()..].trim().parse::<usize>().ok(), n),
            Some((l, n)) if l == "dev-only" => (None, n),
            _ => continue,
        };
        for name in names.split(',') {
            let name = name.trim().trim_matches('`').to_string();
            assert!(out.insert(name.clone(), level).is_none(), "{name} is in two layers");
        }
    }
    out
}

/// Every place `source` (a file's text) names a kinanim crate as a path, outside its
/// `#[cfg(test)]` part:
/// (crate name with dashes, line number).
fn uses_in(source: &str) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    for (k, line) in source.lines().enumerate() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("kinanim_") {
            let tail = &rest[i..];
            let end = tail.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(tail.len());
            let ident = &tail[..end];
            let before = rest[..i].chars().last();
            // A path (`kinanim_io::…`) or an import (`use kinanim_io;`), not a field or key
            // that happens to start so (`kinanim_shard: 1`).
            let is_path = tail[end..].starts_with("::") || code.trim_start().starts_with("use ");
            if is_path && !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                out.push((ident.replace('_', "-"), k + 1));
            }
            rest = &tail[end..];
        }
    }
    out
}

/// What breaks the layering for one crate: its dependencies and the uses in its sources.
fn violations(
    layers: &BTreeMap<String, Option<usize>>,
    krate: &str,
    deps: &[String],
    sources: &[(String, String)],
) -> Vec<String> {
    let mut out = Vec::new();
    let Some(&Some(mine)) = layers.get(krate) else {
        return vec![format!("{krate} has no layer in ARCHITECTURE.md (or is dev-only with dependencies)")];
    };
    let check = |other: &str, place: &str, out: &mut Vec<String>| match layers.get(other) {
        Some(Some(l)) if *l < mine => {}
        Some(Some(l)) => out.push(format!("{krate} (layer {mine}) uses {other} (layer {l}) in {place}")),
        Some(None) => out.push(format!("{krate} (layer {mine}) uses the dev-only {other} in {place}")),
        None => out.push(format!("{krate} uses {other}, which has no layer, in {place}")),
    };
    for d in deps {
        check(d, "Cargo.toml [dependencies]", &mut out);
    }
    for (file, text) in sources {
        for (other, line) in uses_in(text) {
            if other != krate {
                check(&other, &format!("{file}:{line}"), &mut out);
            }
        }
    }
    out
}

/// The non-test `.rs` files under `dir/src` (a `tests` folder or `tests.rs` is a test).
fn sources(dir: &Path) -> Vec<(String, String)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(String, String)>) {
        let Ok(entries) = std::fs::read_dir(d) else { return };
        let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                if name != "tests" {
                    walk(root, &p, out);
                }
            } else if name.ends_with(".rs") && name != "tests.rs" {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
                out.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &dir.join("src"), &mut out);
    out
}

fn dependencies(manifest: &Path) -> Vec<String> {
    let table: toml::Table = toml::from_str(&std::fs::read_to_string(manifest).unwrap()).unwrap();
    ["dependencies", "build-dependencies"]
        .iter()
        .filter_map(|k| table.get(*k).and_then(|v| v.as_table()))
        .flat_map(|t| t.keys().filter(|k| k.starts_with("kinanim")).cloned().collect::<Vec<_>>())
        .collect()
}

#[test]
fn every_crate_uses_only_lower_layers() {
    let layers = layers();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut crates: Vec<(String, PathBuf)> = std::fs::read_dir(root.join("crates"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("Cargo.toml").is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), p))
        .collect();
    crates.push(("kinanim".into(), root.to_path_buf()));
    crates.push(("kinanim-python".into(), root.join("python")));
    crates.sort();
    let mut all = Vec::new();
    for (name, dir) in &crates {
        assert!(layers.contains_key(name), "{name} is not in ARCHITECTURE.md's layers");
        let deps = dependencies(&dir.join("Cargo.toml"));
        if layers[name].is_none() {
            // A dev-only crate depends on nothing kinanim's and is nobody's dependency.
            assert!(deps.is_empty(), "dev-only {name} depends on {deps:?}");
            continue;
        }
        all.extend(violations(&layers, name, &deps, &sources(dir)));
    }
    assert!(all.is_empty(), "layering broken:\n{}", all.join("\n"));
    assert_eq!(layers.len(), crates.len(), "ARCHITECTURE.md lists a crate that does not exist: {layers:?}");
}

/// The checker reports the deliberately wrong import of this file's doc comment.
#[test]
fn a_wrong_import_is_reported() {
    let layers = layers();
    let wrong = vec![("src/lib.rs".to_string(), "use kinanim_render::plot::Plot;\n".to_string())];
    let v = violations(&layers, "kinanim-io", &["kinanim-core".into()], &wrong);
    assert_eq!(v, ["kinanim-io (layer 1) uses kinanim-render (layer 4) in src/lib.rs:1"]);
    // A dev-only crate as a dependency, and a same-layer one.
    let v = violations(&layers, "kinanim-io", &["kinanim-testkit".into(), "kinanim-signal".into()], &[]);
    assert_eq!(v.len(), 2, "{v:?}");
    // A test module's imports are a test's business.
    let test_only = vec![("src/lib.rs".to_string(), "#[cfg(test)]\nmod t { use kinanim_pipeline::x; }\n".to_string())];
    assert!(violations(&layers, "kinanim-io", &[], &test_only).is_empty());
}
