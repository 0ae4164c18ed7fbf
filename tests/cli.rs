//! The `asv` commands as an operator runs them: outputs that numpy reads, PNGs, and clear errors
//! for bad input.
#![allow(clippy::unwrap_used)]

mod common;

use common::asv;
use serde_json::Value;
use std::path::Path;

fn stderr_of(args: &[&str], cwd: &Path) -> (bool, String) {
    let out = asv().args(args).current_dir(cwd).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn scenario_and_dataset_outputs_are_read_by_numpy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let npy = d.join("s.npy");
    let png = d.join("pics/s.png");
    let out = asv()
        .args(["scenario", "--seed", "8589934599", "--out"])
        .arg(&npy)
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("(split test)"), "{stdout}");
    assert!(is_png(&png));

    let data = d.join("data");
    let out = asv()
        .args([
            "dataset",
            "--split",
            "val",
            "--count",
            "6",
            "--masks-per-field",
            "3",
            "--out",
        ])
        .arg(&data)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(is_png(&data.join("preview.png")));
    let report = common::run_peer("check_dataset.py", &[npy.as_os_str(), data.as_os_str()]);
    assert!(report.starts_with("ok:"), "{report}");

    // The dataset's fields are the scenarios `asv scenario` gives for the same seeds.
    let first = d.join("first.npy");
    let out = asv()
        .args(["scenario", "--seed", "4294967296", "--out"])
        .arg(&first)
        .output()
        .unwrap();
    assert!(out.status.success());
    let fields = std::fs::read(data.join("fields.npy")).unwrap();
    let one = std::fs::read(&first).unwrap();
    let (_, all) = sensor_sim::dataset::read_npy_f32(&fields).unwrap();
    let (_, single) = sensor_sim::dataset::read_npy_f32(&one).unwrap();
    assert_eq!(&all[..10_000], &single[..]);

    // Neither writes over what is there: the files stay as they were.
    let again = [
        vec!["scenario", "--seed", "1", "--out", first.to_str().unwrap()],
        vec!["dataset", "--split", "val", "--count", "1", "--out", "data"],
    ];
    for args in again {
        let (ok, err) = stderr_of(&args, d);
        assert!(
            !ok && (err.contains("exists; choose another --out") || err.contains("already holds")),
            "{args:?}: {err}"
        );
    }
    assert_eq!(std::fs::read(&first).unwrap(), one);
    assert_eq!(std::fs::read(data.join("fields.npy")).unwrap(), fields);
}

#[test]
fn policy_masks_are_the_cells_a_planner_read_on_water_only() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let out = asv()
        .args([
            "dataset",
            "--split",
            "train",
            "--count",
            "2",
            "--masks-per-field",
            "2",
            "--mask-kinds",
            "policy",
            "--policy-budget-cells",
            "120",
            "--out",
        ])
        .arg(&data)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let masks = std::fs::read(data.join("masks.npy")).unwrap();
    let (shape, masks) = sensor_sim::dataset::read_npy_u8(&masks).unwrap();
    assert_eq!(shape, vec![2, 2, 100, 100]);
    let water = std::fs::read(data.join("water.npy")).unwrap();
    let (_, water) = sensor_sim::dataset::read_npy_u8(&water).unwrap();
    let mut sizes = Vec::new();
    for mask in masks.chunks(10_000) {
        let cells: Vec<usize> = (0..10_000).filter(|&i| mask[i] == 1).collect();
        assert!(!cells.is_empty(), "an empty policy mask");
        assert!(
            cells.iter().all(|&i| water[i] == 1),
            "a policy mask on land"
        );
        // At most the budget's worth of cells, and connected to the start like a vessel's track:
        // some read cell is next to the start cell (50, 50).
        assert!(cells.len() <= 121 + 2 * 120, "{} cells", cells.len());
        assert!(
            cells
                .iter()
                .any(|&i| (i / 100).abs_diff(50) <= 1 && (i % 100).abs_diff(50) <= 1),
            "not a track from the start"
        );
        sizes.push(cells.len());
    }
    // Value greedy and epsilon greedy in turn, each cut at a random decision: not all alike.
    assert!(
        masks
            .chunks(10_000)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
            > 1,
        "{sizes:?}"
    );
    let meta = std::fs::read_to_string(data.join("meta.json")).unwrap();
    assert!(meta.contains("\"policy\""), "{meta}");
    // An unknown kind is named.
    let out = asv()
        .args([
            "dataset",
            "--split",
            "train",
            "--count",
            "1",
            "--mask-kinds",
            "path,spiral",
            "--out",
        ])
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("spiral"), "{err}");
}

#[test]
fn the_same_seed_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.npy"), dir.path().join("b.npy"));
    for p in [&a, &b] {
        assert!(
            asv()
                .args(["scenario", "--seed", "77", "--out"])
                .arg(p)
                .status()
                .unwrap()
                .success()
        );
    }
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}

#[test]
fn bad_parameters_fail_with_the_key_and_file_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases = [
        (
            "unknown.yaml",
            "sensor_sim:\n  ros__parameters:\n    scenario:\n      difusivity_m2_per_s: 1.0\n",
            "scenario.difusivity_m2_per_s",
        ),
        (
            "typed.yaml",
            "sensor_sim:\n  ros__parameters:\n    scenario:\n      grid_cells: large\n",
            "scenario.grid_cells",
        ),
        (
            "range.yaml",
            "sensor_sim:\n  ros__parameters:\n    scenario:\n      diffusivity_m2_per_s: -2.0\n",
            "scenario.diffusivity_m2_per_s",
        ),
        (
            "zero.yaml",
            "sensor_sim:\n  ros__parameters:\n    scenario:\n      grid_cells: 0\n",
            "scenario.grid_cells",
        ),
        (
            "noise.yaml",
            "sensor_sim:\n  ros__parameters:\n    sensor:\n      noise_std: -0.1\n",
            "sensor.noise_std",
        ),
        ("notyaml.yaml", "sensor_sim: [unclosed\n", "not valid YAML"),
        (
            "layout.yaml",
            "scenario:\n  grid_cells: 100\n",
            "ros__parameters",
        ),
    ];
    for (file, text, expected) in cases {
        std::fs::write(d.join(file), text).unwrap();
        let (ok, err) = stderr_of(
            &[
                "scenario", "--seed", "1", "--params", file, "--out", "x.npy",
            ],
            d,
        );
        assert!(!ok, "{file} was accepted");
        assert!(
            err.contains(expected) && err.contains(file),
            "{file}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!d.join("x.npy").exists());
    }
    let (ok, err) = stderr_of(
        &[
            "scenario",
            "--seed",
            "1",
            "--params",
            "missing.yaml",
            "--out",
            "x.npy",
        ],
        d,
    );
    assert!(!ok && err.contains("missing.yaml"), "{err}");
    let (ok, err) = stderr_of(&["scenario", "--seed", "1", "--out", "x.txt"], d);
    assert!(!ok && err.contains("x.txt"), "{err}");
    let (ok, err) = stderr_of(
        &[
            "dataset", "--split", "holdout", "--count", "1", "--out", "o",
        ],
        d,
    );
    assert!(!ok && err.contains("holdout"), "{err}");
    // A parameter source that is missing, holds no parameter file or no node's section, or a
    // bad value is named, never run on the defaults.
    std::fs::create_dir(d.join("empty")).unwrap();
    std::fs::write(
        d.join("other.yaml"),
        "talker:\n  ros__parameters:\n    rate: 1\n",
    )
    .unwrap();
    for (params, expected) in [
        ("paramz", "paramz: no such file or directory"),
        ("unknown.yaml", "scenario.difusivity_m2_per_s"),
        ("other.yaml", "other.yaml: has no section for sensor_sim"),
        ("empty", "empty: holds none of the parameter files"),
    ] {
        // The node set refuses them as the in-process mission does, before any node starts.
        // (`asv launch` takes the source as its argument, as `ros2 launch` does.)
        for args in [
            ["mission", "--budget", "5", "--out", "m", "--params", params],
            ["launch", "--budget", "5", "--out", "m", "--", params],
        ] {
            let command = args[0];
            let (ok, err) = stderr_of(&args, d);
            assert!(!ok && err.contains(expected), "{command} {params:?}: {err}");
            assert_eq!(err.matches(expected).count(), 1, "said twice: {err}");
            assert!(
                !d.join("m").exists(),
                "{command} {params:?} wrote a mission"
            );
        }
    }
    // One ROS 2 parameter file with a section per node is taken as a directory is.
    std::fs::write(
        d.join("one.yaml"),
        "field_estimator:\n  ros__parameters:\n    model: myopic\n\
         planner:\n  ros__parameters:\n    algorithm: value_greedy\n",
    )
    .unwrap();
    let args = [
        "mission", "--budget", "3", "--out", "one", "--params", "one.yaml",
    ];
    let (ok, err) = stderr_of(&args, d);
    assert!(ok, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("one/summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        (summary["model"].as_str(), summary["planner"].as_str()),
        (Some("myopic"), Some("value_greedy")),
        "{summary}"
    );
    // A map origin off the Earth is refused by its parameter name.
    for (lat, lon, key) in [
        ("95.0", "-6.95", "map_origin.latitude_deg"),
        ("37.0", "200.0", "map_origin.longitude_deg"),
        (".nan", "-6.95", "map_origin.latitude_deg"),
    ] {
        let geo = d.join("geo");
        std::fs::create_dir_all(&geo).unwrap();
        std::fs::write(
            geo.join("planner.yaml"),
            format!(
                "planner:\n  ros__parameters:\n    map_origin:\n      latitude_deg: {lat}\n      longitude_deg: {lon}\n"
            ),
        )
        .unwrap();
        let args = ["mission", "--budget", "5", "--out", "g", "--params", "geo"];
        let (ok, err) = stderr_of(&args, d);
        assert!(!ok && err.contains(key), "{lat} {lon}: {err}");
        assert!(!d.join("g").exists());
    }
}

/// Run from outside the repository, `asv` finds the shipped parameters and weights (the
/// repository of its executable, or `$ASV_MODELS`) and says so; weights that are nowhere are an
/// error listing every place looked.
#[test]
fn the_shipped_parameters_and_weights_are_found_from_any_directory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, err) = stderr_of(&["mission", "--budget", "3", "--out", "m"], d);
    assert!(ok, "{err}");
    assert!(
        err.contains("params is not in the working directory; using")
            && err.contains("weights_dir models/ensemble is not in the working directory"),
        "{err}"
    );
    let s: Value =
        serde_json::from_slice(&std::fs::read(d.join("m/summary.json")).unwrap()).unwrap();
    assert_eq!(s["model"], "ensemble", "{s}");

    // Weights under $ASV_MODELS.
    let models = d.join("vessel_models");
    std::fs::create_dir(&models).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/ensemble");
    std::os::unix::fs::symlink(&shipped, models.join("spill_net")).unwrap();
    let params = d.join("p");
    std::fs::create_dir(&params).unwrap();
    std::fs::write(
        params.join("field_estimator.yaml"),
        "field_estimator:\n  ros__parameters:\n    weights_dir: models/spill_net\n",
    )
    .unwrap();
    let run = |out: &str, env: &Path| {
        let o = asv()
            .args(["mission", "--budget", "3", "--params", "p", "--out", out])
            .env("ASV_MODELS", env)
            .current_dir(d)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (ok, err) = run("m2", &models);
    assert!(ok && err.contains("vessel_models/spill_net"), "{err}");
    let (ok, err) = run("m3", &d.join("nowhere"));
    assert!(
        !ok && err.contains("no ensemble at weights_dir models/spill_net")
            && err.contains("nowhere/spill_net")
            && err.contains("ASV_MODELS"),
        "{err}"
    );
    assert!(!d.join("m3").exists());
}

#[test]
fn the_shipped_parameter_file_is_valid_and_gives_the_defaults() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p: sensor_sim::SensorSimParams =
        asv_runtime::params::load_file(&root.join("params/scenario.yaml")).unwrap();
    assert_eq!(p, sensor_sim::SensorSimParams::default());
    let f: waypoint_follower::WaypointFollowerParams =
        asv_runtime::params::load_file(&root.join("params/waypoint_follower.yaml")).unwrap();
    assert_eq!(f, waypoint_follower::WaypointFollowerParams::default());
}

/// Each preset's shipped ensemble was trained on the preset's own scenario family and sensor
/// noise, on training seeds only (`dataset.json`: the training data's meta.json, kept beside the
/// weights), so the held-out test scenarios `asv eval` runs (from the test partition's first
/// seed) are never in its training data.
#[test]
fn each_presets_ensemble_was_trained_on_its_own_family_and_training_seeds_only() {
    use asv_core::Split;
    for preset in ["params", "params/authors_code"] {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(preset);
        let sim: sensor_sim::SensorSimParams =
            asv_runtime::params::load_file(&dir.join("scenario.yaml")).unwrap();
        let fe: field_estimator::FieldEstimatorParams =
            asv_runtime::params::load_file(&dir.join("field_estimator.yaml")).unwrap();
        let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join(&fe.weights_dir);
        let read = |f: &str| -> serde_json::Value {
            let path = weights.join(f);
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{preset}: {}: {e}", path.display()));
            serde_json::from_str(&text).unwrap()
        };
        let (data, report) = (read("dataset.json"), read("report.json"));
        assert_eq!(data["split"], "train", "{preset}");
        let first = data["first_seed"].as_u64().unwrap();
        let end = first + data["count"].as_u64().unwrap();
        assert_eq!(Split::of_seed(first), Some(Split::Train), "{preset}");
        assert_eq!(Split::of_seed(end - 1), Some(Split::Train), "{preset}");
        assert!(
            end <= Split::Val.base(),
            "{preset}: training seeds {first}..{end}"
        );
        assert_eq!(Split::of_seed(Split::Test.base()), Some(Split::Test));
        assert_eq!(
            report["fields"].as_u64(),
            data["count"].as_u64(),
            "{preset}: the report's training data is this dataset"
        );
        let family: sensor_sim::ScenarioParams =
            serde_json::from_value(data["params"]["scenario"].clone()).unwrap();
        assert_eq!(
            family, sim.scenario,
            "{preset}: trained on another scenario family"
        );
        assert_eq!(
            report["train"]["noise_std"].as_f64(),
            Some(sim.sensor.noise_std),
            "{preset}: trained for another sensor noise"
        );
    }
}

#[test]
fn the_authors_code_preset_loads_and_holds_the_authors_settings() {
    use planner::params::{FinalChoice, RadiusFrom, Rollout};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("params/authors_code");
    let sim: sensor_sim::SensorSimParams =
        asv_runtime::params::load_file(&dir.join("scenario.yaml")).unwrap();
    let sc = &sim.scenario;
    assert_eq!(sc.origin, sensor_sim::OriginKind::Diagonal);
    assert_eq!(sc.wind_direction, sensor_sim::WindDirection::Fixed);
    assert_eq!(sc.wind_speed_min_mps, sc.wind_speed_max_mps);
    assert_eq!(sc.tide, sensor_sim::TideDraw::Fixed);
    assert_eq!(sc.tide_speed_min_mps, sc.tide_speed_max_mps);
    assert_eq!(sc.land_mask, sensor_sim::LandMaskKind::Border);
    assert_eq!(sim.sensor.noise_std, 0.01);
    assert_eq!(sim.sensor.sampling, asv_core::Sampling::LongerAxis);
    let pl: planner::PlannerParams =
        asv_runtime::params::load_file(&dir.join("planner.yaml")).unwrap();
    assert_eq!(pl.sensor_sampling, sim.sensor.sampling);
    assert_eq!(pl.uncertainty_source, planner::UncertaintySource::TotalStd);
    assert!(pl.eps_greedy.inverted && pl.value_greedy.times_uncertainty);
    assert_eq!(pl.orienteering.starts, 1);
    assert_eq!(pl.mcts.radius_from, RadiusFrom::InformationMap);
    assert_eq!(pl.mcts.rollout, Rollout::Random);
    assert_eq!(pl.mcts.final_choice, FinalChoice::BestMean);
    assert!(
        !pl.search_until_oil,
        "the authors' lookahead planners plan from the start"
    );
    let fe: field_estimator::FieldEstimatorParams =
        asv_runtime::params::load_file(&dir.join("field_estimator.yaml")).unwrap();
    assert_ne!(
        fe.weights_dir, "models/ensemble",
        "each preset has its own ensemble"
    );
    // The other keys are the paper preset's: only what the comments name differs.
    let paper: planner::PlannerParams = asv_runtime::params::load_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("params/planner.yaml"),
    )
    .unwrap();
    assert_eq!(pl.mcts.simulations, paper.mcts.simulations);
    assert_eq!(pl.budget_cells, paper.budget_cells);
    // A mission runs on the preset, with a baseline and with its ensemble.
    for model in ["myopic", "ensemble"] {
        let out = tempfile::tempdir().unwrap();
        let run = asv()
            .args([
                "mission",
                "--model",
                model,
                "--planner",
                "value_greedy",
                "--budget",
                "20",
            ])
            .arg("--params")
            .arg(&dir)
            .arg("--out")
            .arg(out.path().join("m"))
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
}

#[test]
fn train_writes_a_loadable_ensemble_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = d.join("data");
    let out = asv()
        .args([
            "dataset",
            "--split",
            "train",
            "--count",
            "8",
            "--masks-per-field",
            "1",
            "--out",
        ])
        .arg(&data)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let models = d.join("models");
    let train = |extra: &[&str]| {
        let epochs = if extra.contains(&"--epochs") {
            &[][..]
        } else {
            &["--epochs", "1"][..]
        };
        asv()
            .args([
                "train",
                "--members",
                "2",
                "--base-channels",
                "2",
                "--depth",
                "2",
            ])
            .args(epochs)
            .arg("--data")
            .arg(&data)
            .arg("--out")
            .arg(&models)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = train(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Not on a terminal (no bar drawn): the progress as lines.
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("training: 2/2 member-epochs after"), "{said}");
    for f in [
        "ensemble.json",
        "member_0.safetensors",
        "member_1.safetensors",
        "report.json",
    ] {
        assert!(models.join(f).exists(), "{f}");
    }
    assert!(is_png(&models.join("training.png")));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(models.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["members"].as_array().unwrap().len(), 2);
    assert!(
        report["members"][0]["curve"][0]["val_rmse"]
            .as_f64()
            .unwrap()
            .is_finite()
    );

    // The field estimator loads it by its weights_dir parameter and produces finite maps.
    let params = field_estimator::FieldEstimatorParams {
        model: field_estimator::ModelKind::Ensemble,
        weights_dir: models.display().to_string(),
        ..Default::default()
    };
    let mut model = field_estimator::build(&params).unwrap();
    let maps = model
        .estimate(
            &[field_estimator::Sample {
                cell: (50, 50),
                value: 0.5,
            }],
            100,
        )
        .unwrap();
    assert!(
        maps.mean
            .iter()
            .chain(&maps.epistemic)
            .all(|v| v.is_finite())
    );

    // A second run finds the members done and skips them.
    let out = train(&[]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("already trained"));
    // Asking for more epochs resumes each member after its finished one.
    let out = train(&["--epochs", "2", "--jobs", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let log = std::fs::read_to_string(models.join("member_0.log")).unwrap();
    assert!(log.contains("resuming after epoch 1"), "{log}");
    let member: serde_json::Value =
        serde_json::from_slice(&std::fs::read(models.join("member_0.json")).unwrap()).unwrap();
    assert_eq!(member["epochs_done"], 2);
    assert_eq!(member["curve"].as_array().unwrap().len(), 2);
    // Other settings on the same directory: refused, not silently mixed.
    let out = train(&["--epochs", "2", "--learning-rate", "0.01"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("other data or settings"));
    // A missing dataset is named.
    let out = asv()
        .args(["train", "--data", "/nonexistent/data", "--out"])
        .arg(&models)
        .output()
        .unwrap();
    assert!(
        !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("/nonexistent/data")
    );
}

#[test]
fn a_mission_in_process_writes_metrics_and_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (model, planner, budget) in [("myopic", "uncertainty_greedy", "40"), ("gp", "mcts", "6")] {
        let out = dir.path().join(format!("{model}_{planner}"));
        let result = asv()
            .args([
                "mission",
                "--model",
                model,
                "--planner",
                planner,
                "--budget",
                budget,
                "--params",
            ])
            .arg(root.join("params"))
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["model"], model);
        assert!(
            summary["distance_cells"].as_f64().unwrap() <= budget.parse::<f64>().unwrap() + 1e-9
        );
        let iou = summary["final_iou"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&iou));
        let csv = std::fs::read_to_string(out.join("steps.csv")).unwrap();
        let first = csv.lines().nth(1).unwrap();
        assert_eq!(first.split(',').nth(8), Some("1.000000"), "{first}");
        for png in ["mission.png", "estimate.png", "uncertainty.png"] {
            assert!(is_png(&out.join(png)), "{png}");
        }
    }
    let (ok, err) = stderr_of(&["mission", "--planner", "astar", "--out", "x"], root);
    assert!(!ok && err.contains("astar"), "{err}");
    // A run is never overwritten: not by the same command again, not by the node set (whose
    // directory is refused by the in-process mission in turn), whatever the other options.
    let first = dir.path().join("myopic_uncertainty_greedy");
    let before = std::fs::read(first.join("summary.json")).unwrap();
    let launched = dir.path().join("launched");
    std::fs::create_dir(&launched).unwrap();
    std::fs::write(
        launched.join("metadata.yaml"),
        "rosbag2_bagfile_information: {}\n",
    )
    .unwrap();
    for (command, out, marker) in [
        ("mission", &first, "summary.json"),
        ("launch", &first, "summary.json"),
        ("mission", &launched, "metadata.yaml"),
    ] {
        let mut c = asv();
        c.args([command, "--model", "myopic", "--budget", "3", "--out"])
            .arg(out);
        if command == "mission" {
            c.arg("--params");
        }
        let o = c.arg(root.join("params")).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(&format!("already holds a run ({marker})")),
            "{command} into {}: {err}",
            out.display()
        );
    }
    assert_eq!(std::fs::read(first.join("summary.json")).unwrap(), before);
    assert_eq!(std::fs::read_dir(&launched).unwrap().count(), 1);
}

#[test]
fn a_small_evaluation_has_its_files_schema_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = |out: &Path| {
        let result = asv()
            .args([
                "eval",
                "--models",
                "gp,myopic",
                "--policies",
                "uncertainty_greedy,eps_greedy",
            ])
            .args(["--episodes", "2", "--budget", "12", "--params"])
            .arg(root.join("params"))
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(&a);
    run(&b);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 2);
    assert_eq!(summary["budget"], 12.0);
    assert!(summary["seed_base"].as_u64().is_some());
    let results = summary["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    for r in results {
        for key in [
            "nrmse_mean",
            "nrmse_std",
            "iou_mean",
            "iou_std",
            "plan_ms_median",
            "model_ms_median",
        ] {
            assert!(r[key].as_f64().is_some_and(f64::is_finite), "{key} in {r}");
        }
        assert!(r["model"].is_string() && r["policy"].is_string() && r["n"] == 2);
        let iou = r["iou_mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&iou));
    }
    // Every episode starts at nRMSE exactly 1; IoU stays in [0, 1]; the same numbers twice
    // (timings excluded).
    let rows = |dir: &Path| -> Vec<Vec<String>> {
        std::fs::read_to_string(dir.join("episodes.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(14).map(String::from).collect())
            .collect()
    };
    let ra = rows(&a);
    assert!(!ra.is_empty());
    for r in &ra {
        let iou: f64 = r[11].parse().unwrap();
        assert!((0.0..=1.0).contains(&iou), "{r:?}");
        if r[4] == "0" {
            assert_eq!(r[10], "1.000000", "{r:?}");
        }
    }
    assert_eq!(ra, rows(&b));
    // The aggregation, by hand from episodes.csv: each episode's last row; population std (as
    // numpy's default); the median of an even count is the mean of the middle two.
    let finals = |model: &str, policy: Option<&str>| -> Vec<f64> {
        let mut last: std::collections::BTreeMap<(String, String), f64> = Default::default();
        for r in &ra {
            if r[0] == model && policy.is_none_or(|p| r[1] == p) {
                last.insert((r[1].clone(), r[2].clone()), r[10].parse().unwrap());
            }
        }
        last.into_values().collect()
    };
    let by_hand = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let median = if s.len() % 2 == 1 {
            s[s.len() / 2]
        } else {
            0.5 * (s[s.len() / 2 - 1] + s[s.len() / 2])
        };
        (mean, std, median)
    };
    let close = |a: &serde_json::Value, b: f64, what: &str| {
        let a = a.as_f64().unwrap();
        // episodes.csv holds 6 decimals.
        assert!((a - b).abs() < 2e-6, "{what}: summary {a}, by hand {b}");
    };
    for r in results {
        let v = finals(r["model"].as_str().unwrap(), r["policy"].as_str());
        assert_eq!(v.len(), 2);
        let (mean, std, median) = by_hand(&v);
        close(&r["nrmse_mean"], mean, "nrmse_mean");
        close(&r["nrmse_std"], std, "nrmse_std");
        close(&r["nrmse_median"], median, "nrmse_median");
    }
    for t in summary["table1"].as_array().unwrap() {
        let v = finals(t["model"].as_str().unwrap(), None);
        assert_eq!(v.len(), 4, "two policies x two episodes pooled");
        let (mean, std, median) = by_hand(&v);
        close(&t["nrmse_mean"], mean, "table1 nrmse_mean");
        close(&t["nrmse_std"], std, "table1 nrmse_std");
        close(&t["nrmse_median"], median, "table1 nrmse_median");
    }
    // Golden values: the summary without timings, stored in tests/golden/eval_small.json, so that
    // a change on any machine that moves an evaluation is seen. `ASV_GOLDEN_WRITE=1 cargo test
    // --test cli a_small_evaluation` rewrites it after a deliberate change; say why in the commit.
    let mut golden = summary.clone();
    for r in golden["results"].as_array_mut().unwrap() {
        let r = r.as_object_mut().unwrap();
        r.remove("plan_ms_median");
        r.remove("model_ms_median");
    }
    let file = root.join("tests/golden/eval_small.json");
    if std::env::var_os("ASV_GOLDEN_WRITE").is_some() {
        std::fs::create_dir_all(file.parent().unwrap()).unwrap();
        std::fs::write(&file, serde_json::to_string_pretty(&golden).unwrap() + "\n").unwrap();
    }
    let stored: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(stored, golden, "the golden evaluation moved");
    let table = std::fs::read_to_string(a.join("table.md")).unwrap();
    assert!(table.contains("Table I"), "{table}");
    for png in ["boxplot.png", "curves.png", "trajectories.png"] {
        assert!(is_png(&a.join(png)), "{png}");
    }
    // A second run onto the same output is refused; the first run's files stay.
    let out = a.to_str().unwrap();
    let (good, err) = stderr_of(&["eval", "--episodes", "1", "--out", out], root);
    assert!(!good && err.contains("already holds a run"), "{err}");
    assert_eq!(ra, rows(&a));
}

/// `asv eval --shard K/N` then `asv eval merge`: the same summary, episodes and tables as the
/// unsharded run, timings aside; a missing, repeated or foreign shard is refused by name.
#[test]
fn two_shards_merged_are_the_unsharded_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let eval = |extra: &[&str], out: &str| {
        let o = asv()
            // Spaces after the commas, as an operator may type them.
            .args(["eval", "--models", "gp, myopic", "--policies"])
            .args([
                "uncertainty_greedy, value_greedy",
                "--episodes",
                "3",
                "--budget",
                "12",
            ])
            .arg("--params")
            .arg(root.join("params"))
            .args(extra)
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    eval(&[], "whole");
    eval(&["--shard", "1/2"], "s1");
    eval(&["--shard", "2/2"], "s2");
    eval(&["--shard", "2/2", "--seed-base", "8589934700"], "other");
    let merge = |shards: &[&str], out: &str| {
        asv()
            .args(["eval", "merge"])
            .args(shards.iter().map(|s| d.join(s)))
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap()
    };
    let o = merge(&["s2", "s1"], "merged");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let untimed = |out: &str| {
        let mut v: Value =
            serde_json::from_slice(&std::fs::read(d.join(out).join("summary.json")).unwrap())
                .unwrap();
        for r in v["results"].as_array_mut().unwrap() {
            let r = r.as_object_mut().unwrap();
            r.remove("plan_ms_median");
            r.remove("model_ms_median");
        }
        let csv = std::fs::read_to_string(d.join(out).join("episodes.csv")).unwrap();
        // The last two columns are plan_ms and model_ms.
        let rows: Vec<String> = csv
            .lines()
            .map(|l| l.rsplitn(3, ',').nth(2).unwrap().to_owned())
            .collect();
        let table = std::fs::read_to_string(d.join(out).join("table.md")).unwrap();
        let table: Vec<String> = table.lines().skip(3).map(String::from).collect();
        (v, rows, table)
    };
    let (whole, merged) = (untimed("whole"), untimed("merged"));
    assert_eq!(whole.0, merged.0, "summary.json");
    assert_eq!(whole.1.len(), merged.1.len());
    assert_eq!(whole.1, merged.1, "episodes.csv");
    assert_eq!(whole.2, merged.2, "table.md");
    for png in ["boxplot.png", "curves.png", "trajectories.png"] {
        assert!(is_png(&d.join("merged").join(png)), "{png}");
    }
    for (shards, expected) in [
        (&["s1"][..], "shard 2/2 is missing"),
        (&["s1", "s1"][..], "shard 1/2 twice"),
        (&["s1", "other"][..], "another evaluation"),
        (&["whole"][..], "not an `asv eval --shard` output"),
    ] {
        let o = merge(shards, "bad");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(expected),
            "{shards:?}: {err}"
        );
        assert!(!d.join("bad/summary.json").exists());
    }
    let (ok, err) = stderr_of(&["eval", "--shard", "3/2", "--out", "x"], d);
    assert!(!ok && err.contains("1 <= K <= N"), "{err}");
}

/// deploy/slurm_eval.sh under a stand-in `sbatch` (it runs each array task, then the dependent
/// merge): the shards and their merge come out as a single run's files.
#[test]
fn the_slurm_job_array_script_runs_the_shards_and_merges_them() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bin = d.join("bin");
    std::fs::create_dir(&bin).unwrap();
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        r#"#!/usr/bin/env bash
array=""; wrap=""; parsable=0
for a in "$@"; do
  case "$a" in --array=*) array=${a#--array=};; --wrap=*) wrap=${a#--wrap=};; --parsable) parsable=1;; esac
done
if [ -n "$array" ]; then
  for i in $(seq "${array%-*}" "${array#*-}"); do SLURM_ARRAY_TASK_ID=$i bash -c "$wrap" || exit 1; done
else
  bash -c "$wrap" || exit 1
fi
if [ "$parsable" = 1 ]; then echo 4242; else echo "Submitted batch job 4243"; fi
"#,
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let out = d.join("eval");
    let o = std::process::Command::new(root.join("deploy/slurm_eval.sh"))
        .args([
            "--models",
            "gp",
            "--policies",
            "uncertainty_greedy,value_greedy",
        ])
        .args(["--episodes", "2", "--budget", "12"])
        .current_dir(root)
        .env("PATH", path)
        .env("SHARDS", "3")
        .env("OUT", &out)
        .env("ASV", env!("CARGO_BIN_EXE_asv"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("merged/summary.json")).unwrap()).unwrap();
    let n: Vec<u64> = summary["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["n"].as_u64().unwrap())
        .collect();
    assert_eq!(n, [2, 2], "{summary}");
    for k in 1..=3 {
        assert!(out.join(format!("shard_{k}/runs.jsonl")).is_file());
    }
}

#[test]
fn calibrate_fits_a_variance_scale_that_the_ensemble_then_applies() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A copy of the shipped ensemble and parameter files that point at it.
    let models = d.join("models");
    std::fs::create_dir_all(&models).unwrap();
    for e in std::fs::read_dir(root.join("models/ensemble")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, models.join(p.file_name().unwrap())).unwrap();
    }
    let params = d.join("params");
    std::fs::create_dir_all(&params).unwrap();
    for f in ["scenario.yaml", "planner.yaml", "waypoint_follower.yaml"] {
        std::fs::copy(root.join("params").join(f), params.join(f)).unwrap();
    }
    let fe = std::fs::read_to_string(root.join("params/field_estimator.yaml"))
        .unwrap()
        .replace(
            "weights_dir: models/ensemble",
            &format!("weights_dir: {}", models.display()),
        );
    std::fs::write(params.join("field_estimator.yaml"), fe).unwrap();
    let calibrate = |out: &str, extra: &[&str]| -> Value {
        let o = asv()
            .args(["calibrate", "--models", "ensemble,myopic", "--maps", "2"])
            .args(extra)
            .arg("--params")
            .arg(&params)
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for f in ["calibration.md", "reliability.png", "prior_epistemic.png"] {
            assert!(d.join(out).join(f).is_file(), "{out}/{f}");
        }
        serde_json::from_slice(&std::fs::read(d.join(out).join("calibration.json")).unwrap())
            .unwrap()
    };
    let manifest_of = || -> Value {
        serde_json::from_slice(&std::fs::read(models.join("ensemble.json")).unwrap()).unwrap()
    };
    let shipped = manifest_of()["variance_scale"].as_f64().unwrap_or(1.0);
    let fit = calibrate("fit", &["--fit-scale", "--write-scale"]);
    let rows = fit["results"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["model"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 6, "{names:?}");
    assert!(names[2].starts_with("ensemble x ") && names[2].ends_with(", fitted intervals"));
    let fitted = &rows[1];
    assert!(names[1].starts_with("ensemble x ") && names[1].ends_with("(fitted)"));
    let scale = fitted["variance_scale"].as_f64().unwrap();
    assert!((1e-3..=10.0).contains(&scale), "{scale}");
    let rough = rows[0]["prior_epistemic_roughness"].as_f64().unwrap();
    assert!((0.0..2.0).contains(&rough), "{rough}");
    // The factor is stored in the ensemble's manifest, times the one it had ...
    let stored = manifest_of()["variance_scale"].as_f64().unwrap();
    assert!(
        (stored - shipped * scale).abs() <= 1e-12 * stored,
        "{stored} vs {shipped} x {scale}"
    );
    // ... and applied by every estimate: the ensemble as loaded now is the fitted row.
    let again = calibrate("again", &[]);
    let now = &again["results"][0];
    for key in ["ece", "nll", "uce"] {
        let (a, b) = (now[key].as_f64().unwrap(), fitted[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-3 * b.abs().max(1e-3),
            "{key}: {a} vs {b}"
        );
    }
    assert!(now.get("intervals").is_none(), "{now}");
    // --write-intervals stores the UCE factor and the intervals; the ensemble as loaded is then
    // that row: its own intervals, scored as fitted.
    let fit2 = calibrate("fit2", &["--fit-scale", "--write-intervals"]);
    let row = &fit2["results"][2];
    let u = row["variance_scale"].as_f64().unwrap();
    let m = manifest_of();
    let now_stored = m["variance_scale"].as_f64().unwrap();
    assert!(
        (now_stored - stored * u).abs() <= 1e-12 * stored * u,
        "{now_stored} vs {stored} x {u}"
    );
    assert_eq!(m["intervals"], row["intervals"], "{m}");
    assert_eq!(m["intervals"].as_array().unwrap().len(), 9);
    let again2 = calibrate("again2", &[]);
    let now = &again2["results"][0];
    assert_eq!(now["intervals"], row["intervals"]);
    for key in ["ece", "ece_gaussian", "nll", "uce"] {
        let (a, b) = (now[key].as_f64().unwrap(), row[key].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 1e-3 * b.abs().max(1e-3),
            "{key}: {a} vs {b}"
        );
    }
    // --write-scale without the ensemble is refused, naming what is missing.
    let o = asv()
        .args([
            "calibrate",
            "--models",
            "myopic",
            "--maps",
            "1",
            "--fit-scale",
            "--write-scale",
        ])
        .arg("--params")
        .arg(&params)
        .arg("--out")
        .arg(d.join("bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("ensemble"), "{err}");
    // A second calibration onto an earlier one's output is refused; its report stays.
    let before = std::fs::read(d.join("again/calibration.json")).unwrap();
    let o = asv()
        .args(["calibrate", "--models", "myopic", "--maps", "1", "--params"])
        .arg(&params)
        .arg("--out")
        .arg(d.join("again"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("already holds a run"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(d.join("again/calibration.json")).unwrap(),
        before
    );
}
