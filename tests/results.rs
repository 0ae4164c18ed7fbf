//! The figures RESULTS.md reports are those of the runs recorded under results/: Tables I and II of
//! both presets' full experiments as the runs' table.md has them (and the paper preset's claims,
//! row for row; README.md its lookahead-against-greedy claims), and each table.md as its own
//! episodes give it, recomputed by an independent numpy peer (tests/peers/check_results.py). A
//! rerun of the full experiment whose tables are not carried into RESULTS.md, or a table edited
//! by hand, fails here; so does a change of the code or the parameter files that moves the first
//! test scenario's episodes away from the recorded ones.
#![allow(clippy::unwrap_used)]

mod common;

use serde_json::Value;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The cells of a markdown table row, trimmed, bold marks removed; `None` for a line that is no
/// table row or is a header's separator.
fn cells(line: &str) -> Option<Vec<String>> {
    let inner = line.trim().strip_prefix('|')?.strip_suffix('|')?;
    if inner.chars().all(|c| matches!(c, '-' | '|' | ' ' | ':')) {
        return None;
    }
    Some(
        inner
            .split('|')
            .map(|c| c.replace("**", "").trim().to_string())
            .collect(),
    )
}

/// The text from the first line starting with `heading` to the next line starting with "## ".
fn section<'a>(md: &'a str, heading: &str) -> &'a str {
    let start = md
        .find(&format!("\n{heading}"))
        .unwrap_or_else(|| panic!("no heading `{heading}`"))
        + 1;
    let rest = &md[start..];
    let end = rest[1..].find("\n## ").map_or(rest.len(), |i| i + 1);
    &rest[..end]
}

/// The body rows (header row left out) of the first table in `text`.
fn first_table(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .skip_while(|l| cells(l).is_none())
        .take_while(|l| l.trim_start().starts_with('|'))
        .filter_map(cells)
        .skip(1)
        .collect()
}

/// A run's Table I (model, median, mean ± std) and Table II (policy, nRMSE, paper, IoU, paper).
fn run_tables(dir: &str) -> (Vec<Vec<String>>, Vec<Vec<String>>) {
    let md = read(&format!("{dir}/table.md"));
    let t1 = first_table(section(&md, "## Table I:"));
    let t2 = first_table(section(&md, "## Table II:"));
    assert_eq!(t1.len(), 3, "{dir}: three models");
    assert_eq!(t2.len(), 5, "{dir}: five policies");
    (t1, t2)
}

/// "0.2716 ± 0.1470" -> (0.2716, 0.1470).
fn mean_std(cell: &str) -> (f64, f64) {
    let (m, s) = cell
        .split_once('±')
        .unwrap_or_else(|| panic!("`{cell}` is no mean ± std"));
    (m.trim().parse().unwrap(), s.trim().parse().unwrap())
}

#[test]
fn results_md_reports_the_recorded_full_experiments() {
    let results = read("RESULTS.md");

    // The paper preset: the tables at the top of RESULTS.md are results/full's, row for row.
    let md = read("results/full/table.md");
    for heading in ["## Table I", "## Table II", "## The paper's claims"] {
        let recorded = first_table(section(&md, heading));
        let reported = first_table(section(&results, heading));
        assert!(!recorded.is_empty(), "results/full/table.md: `{heading}`");
        assert_eq!(
            reported, recorded,
            "RESULTS.md's `{heading}` is not results/full/table.md's"
        );
    }

    // README.md's headline: the lookahead planners against uncertainty greedy, as claimed.
    let readme = read("README.md")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    for claim in first_table(section(&md, "## The paper's claims")) {
        if claim[0].contains("vs uncertainty greedy") {
            assert!(
                readme.contains(&claim[2]),
                "README.md does not say `{}`: {}",
                claim[0],
                claim[2]
            );
        }
    }

    // The authors' code preset: its section's first two tables hold results/full_authors_code's
    // figures (with the run before in brackets and a median column beside them).
    let authors = section(&results, "## The authors' code preset");
    let (t1, t2) = run_tables("results/full_authors_code");
    let rows: Vec<Vec<String>> = authors.lines().filter_map(cells).collect();
    let row_of = |key: &str| {
        rows.iter()
            .find(|r| r[0].split_whitespace().next() == Some(key) && r.len() >= 4)
            .unwrap_or_else(|| panic!("RESULTS.md's authors' code preset: no row for `{key}`"))
    };
    for r in &t2 {
        let reported = row_of(&r[0]);
        assert!(
            reported[1].starts_with(&r[1]) && reported[3].starts_with(&r[3]),
            "authors' preset, {}: RESULTS.md has {reported:?}, the run {r:?}",
            r[0]
        );
    }
    for r in &t1 {
        let reported = row_of(&r[0]);
        assert!(
            reported[1].starts_with(&r[1]) && reported[2] == r[2],
            "authors' preset, {}: RESULTS.md has {reported:?}, the run {r:?}",
            r[0]
        );
    }
}

#[test]
fn the_recorded_tables_are_their_episodes() {
    for dir in ["results/full", "results/full_authors_code"] {
        let out = common::run_peer("check_results.py", &[root().join(dir).as_os_str()]);
        let peer: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(peer["episodes"], 1500, "{dir}: 3 models x 5 policies x 100");
        let (t1, t2) = run_tables(dir);
        // Four decimals in the table, six in episodes.csv.
        let close = |what: String, table: f64, peer: &Value| {
            let p = peer
                .as_f64()
                .unwrap_or_else(|| panic!("{dir}: {what}: {peer}"));
            assert!(
                (table - p).abs() <= 6e-5,
                "{dir}: {what}: the table says {table}, its episodes {p}"
            );
        };
        for r in &t1 {
            let p = &peer["table1"][&r[0]];
            let (mean, std) = mean_std(&r[2]);
            close(format!("{} median", r[0]), r[1].parse().unwrap(), &p[0]);
            close(format!("{} mean", r[0]), mean, &p[1]);
            close(format!("{} std", r[0]), std, &p[2]);
        }
        for r in &t2 {
            let p = &peer["table2"][&r[0]];
            let (n, n_std) = mean_std(&r[1]);
            let (iou, iou_std) = mean_std(&r[3]);
            close(format!("{} nRMSE", r[0]), n, &p[0]);
            close(format!("{} nRMSE std", r[0]), n_std, &p[1]);
            close(format!("{} IoU", r[0]), iou, &p[2]);
            close(format!("{} IoU std", r[0]), iou_std, &p[3]);
        }
    }
}

#[test]
fn the_table_reader_sees_a_changed_figure() {
    let md = "intro\n## Table I: x\n\n| model | median |\n|---|---|\n| ensemble | **0.2292** |\n\n## Next\n";
    assert_eq!(
        first_table(section(md, "## Table I")),
        vec![vec!["ensemble".to_string(), "0.2292".to_string()]]
    );
    let changed = md.replace("0.2292", "0.2293");
    assert_ne!(
        first_table(section(&changed, "## Table I")),
        first_table(section(md, "## Table I"))
    );
    assert_eq!(mean_std("0.2716 ± 0.1470"), (0.2716, 0.1470));
}

/// The recorded runs are what the code gives today: the first test scenario of each preset's full
/// experiment (every model and policy, `asv eval --episodes 1`) run again, its every row equal to
/// the recorded episode 0 but for the timings. A change of the code, the weights or the parameter
/// files that moves the results fails here until the full experiment is rerun and recorded.
#[test]
fn the_recorded_runs_are_what_the_code_gives_now() {
    let tmp = tempfile::tempdir().unwrap();
    for (params, recorded) in [
        ("params", "results/full"),
        ("params/authors_code", "results/full_authors_code"),
    ] {
        let out = tmp.path().join(recorded.replace('/', "_"));
        let run = common::asv()
            .current_dir(root())
            .args(["eval", "--params", params, "--episodes", "1", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "asv eval --params {params}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let peer = common::run_peer(
            "same_episodes.py",
            &[
                out.as_os_str(),
                root().join(recorded).as_os_str(),
                "0".as_ref(),
            ],
        );
        let same: Value = serde_json::from_str(&peer).unwrap();
        let rows = same["rows"][1].as_u64().unwrap();
        assert!(rows > 100, "{recorded}: episode 0 has {rows} rows");
        assert_eq!(
            same["rows"][0], same["rows"][1],
            "{recorded}: {}",
            same["first_differences"]
        );
        assert_eq!(
            same["equal"].as_u64(),
            Some(rows),
            "{recorded} is not what {params} gives now (rerun the full experiment, RESULTS.md): {}",
            same["first_differences"]
        );
    }
}
