//! The house's rules, read from the code: the node libraries import only the core crate and the
//! messages (no DDS, no other node), each node's executable adds the runtime, and the core crate
//! talks to nothing.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

const NODES: [&str; 4] = [
    "sensor_sim",
    "field_estimator",
    "planner",
    "waypoint_follower",
];
/// What only an executable may use: the runtime (DDS, parameter files, recording) and its stack.
const NODE_ONLY: [&str; 4] = ["asv_runtime", "rustdds", "ros2_client", "tokio"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The names under `[dependencies]` of a Cargo.toml (not dev-dependencies), with those of
/// `[dependencies.NAME]` and `[target.'...'.dependencies]` tables.
fn dependencies(manifest: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut inside = false;
    let mut names = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            let header = line.split('#').next().unwrap().trim();
            if let Some(name) = header
                .strip_prefix("[dependencies.")
                .and_then(|h| h.strip_suffix(']'))
            {
                names.push(name.replace('-', "_"));
                inside = false;
            } else {
                inside = header == "[dependencies]" || header.ends_with(".dependencies]");
            }
        } else if inside && !line.is_empty() && !line.starts_with('#') {
            let name = line.split(['.', '=', ' ']).next().unwrap();
            names.push(name.replace('-', "_"));
        }
    }
    names
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The crates a library source file names (`name::`, `use name;`, `use name as`, `extern crate
/// name`), comments and its unit tests (the file's closing `#[cfg(test)] mod`) left out.
fn crates_named(path: &Path, candidates: &[&str]) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let next_is_mod = lines.get(i + 1).is_some_and(|l| l.starts_with("mod "));
        if line.starts_with("#[cfg(test)]") && next_is_mod {
            break; // the unit tests close every file that has them
        }
        let code = line.trim_start();
        if code.starts_with("//") {
            continue;
        }
        for name in candidates {
            let whole = [
                format!("use {name};"),
                format!("use {name} as "),
                format!("extern crate {name}"),
            ];
            if whole.iter().any(|w| code.contains(w.as_str())) {
                found.push((i + 1, name.to_string()));
                continue;
            }
            let at = code.match_indices(&format!("{name}::")).any(|(k, _)| {
                k == 0
                    || !code.as_bytes()[k - 1].is_ascii_alphanumeric()
                        && code.as_bytes()[k - 1] != b'_'
            });
            if at {
                found.push((i + 1, name.to_string()));
            }
        }
    }
    found
}

#[test]
fn node_libraries_import_only_the_core_and_the_messages() {
    let mut broken = Vec::new();
    for node in NODES {
        let dir = root().join("nodes").join(node);
        let others: Vec<&str> = NODES.iter().copied().filter(|n| *n != node).collect();
        for dep in dependencies(&dir.join("Cargo.toml")) {
            if others.contains(&dep.as_str()) {
                broken.push(format!("{node}/Cargo.toml depends on the node {dep}"));
            }
        }
        let mut files = Vec::new();
        rust_files(&dir.join("src"), &mut files);
        assert!(!files.is_empty(), "no sources under {}", dir.display());
        let forbidden: Vec<&str> = NODE_ONLY.iter().chain(&others).copied().collect();
        for file in files {
            if file.file_name().is_some_and(|f| f == "main.rs") {
                continue; // the executable: DDS glue over the library
            }
            for (line, name) in crates_named(&file, &forbidden) {
                broken.push(format!("{}:{line} uses {name}", file.display()));
            }
        }
    }
    assert!(
        broken.is_empty(),
        "the house is broken:\n{}",
        broken.join("\n")
    );
}

#[test]
fn the_core_and_the_mission_crates_talk_to_no_network_and_every_node_builds_on_the_core() {
    let core = dependencies(&root().join("nodes/core/Cargo.toml"));
    for name in &core {
        assert!(
            [
                "asv_msgs",
                "libm",
                "map_3d",
                "rand",
                "rand_chacha",
                "serde",
                "thiserror"
            ]
            .contains(&name.as_str()),
            "the core crate depends on {name}"
        );
    }
    for node in NODES {
        let deps = dependencies(&root().join("nodes").join(node).join("Cargo.toml"));
        assert!(
            deps.iter().any(|d| d == "asv_core"),
            "{node} does not build on asv_core"
        );
    }
    // The in-process mission drives the node cores, never DDS.
    let mission = dependencies(&root().join("nodes/mission/Cargo.toml"));
    for name in NODE_ONLY {
        assert!(
            !mission.iter().any(|d| d == name),
            "asv_mission depends on {name}"
        );
    }
}

#[test]
fn the_house_test_sees_a_forbidden_import() {
    // The check above reads text: show that it finds what it looks for, and skips comments and
    // unit tests.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lib.rs");
    std::fs::write(
        &file,
        "// sensor_sim::generate in a comment\nuse asv_core::Cell;\nfn f() { let _ = sensor_sim::rng(); }\nuse my_tokio::x;\n#[cfg(test)]\nfn helper() {}\nuse asv_runtime as rt;\n#[cfg(test)]\nmod tests { use asv_runtime::params; }\n",
    )
    .unwrap();
    assert_eq!(
        crates_named(&file, &["sensor_sim", "tokio", "asv_runtime"]),
        [
            (3, "sensor_sim".to_string()),
            (7, "asv_runtime".to_string())
        ]
    );
    // A manifest's dependency tables of every form.
    let manifest = dir.path().join("Cargo.toml");
    std::fs::write(
        &manifest,
        "[package]\nname = \"x\"\n[dependencies] # ours\nasv_core.workspace = true\n[dependencies.rust-dds]\nversion = \"1\"\n[target.'cfg(unix)'.dependencies]\ntokio = \"1\"\n[dev-dependencies]\nsensor_sim.workspace = true\n",
    )
    .unwrap();
    assert_eq!(dependencies(&manifest), ["asv_core", "rust_dds", "tokio"]);
}
