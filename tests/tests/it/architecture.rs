//! docs/architecture.md's dependency table is the workspace's: for every
//! member of the workspace, the workspace crates it depends on (normal
//! dependencies: not dev-, not build-dependencies), as
//! `cargo metadata --format-version 1 --no-deps` reports them.
//!
//! The table is the one under the header
//! `| crate | depends on (workspace crates) | …`: the first backticked name
//! of the first column is the crate, the second column lists its
//! dependencies in backticks, comma-separated and sorted (`—` for none).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

type Graph = BTreeMap<String, BTreeSet<String>>;

const HEADER: &str = "| crate | depends on (workspace crates) |";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// Every workspace member's normal dependencies on other workspace members.
fn metadata_graph(root: &Path) -> Graph {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(root)
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON");

    let members: BTreeSet<&str> =
        meta["workspace_members"].as_array().expect("workspace_members").iter().filter_map(|m| m.as_str()).collect();
    let packages: Vec<&serde_json::Value> = meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .filter(|p| p["id"].as_str().is_some_and(|id| members.contains(id)))
        .collect();
    let names: BTreeSet<&str> = packages.iter().filter_map(|p| p["name"].as_str()).collect();

    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                // `kind` is null for normal dependencies, "dev" or "build" otherwise.
                .filter(|d| d["kind"].is_null())
                .filter_map(|d| d["name"].as_str())
                .filter(|n| names.contains(n))
                .map(str::to_owned)
                .collect();
            (p["name"].as_str().expect("package name").to_owned(), deps)
        })
        .collect()
}

/// The backticked names of a table cell, in order.
fn backticked(cell: &str) -> Vec<String> {
    cell.split('`').skip(1).step_by(2).map(str::to_owned).collect()
}

/// The dependency table of docs/architecture.md.
fn documented_graph(doc: &str) -> Graph {
    let mut lines = doc.lines().skip_while(|l| !l.starts_with(HEADER));
    assert!(lines.next().is_some(), "docs/architecture.md has no table with the header `{HEADER}`");
    let separator = lines.next().unwrap_or_default();
    assert!(separator.starts_with("|---"), "the dependency table's header is not followed by `|---|…`: {separator:?}");

    let mut graph = Graph::new();
    for row in lines.take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        // cells[0] is the empty text before the first `|`.
        assert!(cells.len() >= 3, "dependency table row without two columns: {row:?}");
        let krate = backticked(cells[1]).into_iter().next().unwrap_or_else(|| panic!("no `crate` name in {row:?}"));
        let deps: BTreeSet<String> = backticked(cells[2]).into_iter().collect();
        let listed = backticked(cells[2]);
        let mut sorted = listed.clone();
        sorted.sort();
        assert_eq!(listed, sorted, "the dependencies of `{krate}` in docs/architecture.md are not sorted");
        assert!(
            !deps.is_empty() || cells[2] == "—",
            "the dependencies of `{krate}` in docs/architecture.md are neither backticked names nor `—`: {:?}",
            cells[2]
        );
        assert!(graph.insert(krate.clone(), deps).is_none(), "`{krate}` appears twice in the dependency table");
    }
    graph
}

fn difference(meta: &Graph, doc: &Graph) -> String {
    let mut out = String::new();
    let names: BTreeSet<&String> = meta.keys().chain(doc.keys()).collect();
    for name in names {
        match (meta.get(name), doc.get(name)) {
            (Some(_), None) => out.push_str(&format!("- `{name}`: a workspace member missing from the table\n")),
            (None, Some(_)) => out.push_str(&format!("- `{name}`: in the table, not a workspace member\n")),
            (Some(m), Some(d)) if m != d => {
                let missing: Vec<&String> = m.difference(d).collect();
                let extra: Vec<&String> = d.difference(m).collect();
                out.push_str(&format!("- `{name}`: missing from the table {missing:?}, not dependencies {extra:?}\n"));
                let row: Vec<String> = m.iter().map(|n| format!("`{n}`")).collect();
                out.push_str(&format!("  the row should read: | `{name}` | {} |\n", row.join(", ")));
            }
            _ => {}
        }
    }
    out
}

#[test]
fn dependency_table_matches_cargo_metadata() {
    let root = workspace_root();
    let doc_path = root.join("docs/architecture.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap_or_else(|e| panic!("{}: {e}", doc_path.display()));
    let documented = documented_graph(&doc);
    let actual = metadata_graph(&root);
    assert!(actual.len() > 1, "cargo metadata lists {} workspace members", actual.len());
    assert!(
        documented == actual,
        "docs/architecture.md's dependency table differs from `cargo metadata` (normal dependencies \
         between workspace members):\n{}",
        difference(&actual, &documented)
    );
}

#[test]
fn table_parser_reads_names_and_dashes() {
    let doc = format!(
        "text\n\n{HEADER} what |\n|---|---|---|\n| `a` | — | x |\n| `b` (`b/`) | `a`, `c` | y |\n\nafter\n| `z` | `a` |\n"
    );
    let g = documented_graph(&doc);
    assert_eq!(g.len(), 2);
    assert!(g["a"].is_empty());
    assert_eq!(g["b"].iter().map(String::as_str).collect::<Vec<_>>(), ["a", "c"]);
}
