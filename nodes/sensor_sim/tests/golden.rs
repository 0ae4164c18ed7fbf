//! Golden values: the fields and readings of a few seeds, stored in tests/golden/fields.json, so
//! that a change of any machine, platform or dependency that moves a scenario is seen (the other
//! tests compare runs on one machine only). `ASV_GOLDEN_WRITE=1 cargo test -p sensor_sim --test
//! golden` rewrites the file after a deliberate change; say why in the commit.
#![allow(clippy::unwrap_used)]

use asv_core::Split;
use sensor_sim::sensor::sensor_for;
use sensor_sim::{OriginKind, ScenarioParams, TideDraw, WindDirection, generate};
use serde_json::{Value, json};
use std::path::Path;

/// FNV-1a over the bytes of the values (little-endian f32 bits).
fn fnv1a(values: &[f32]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

fn record(name: &str, params: &ScenarioParams, seed: u64) -> Value {
    let s = generate(params, seed).unwrap();
    let f = &s.field.data;
    let n = s.field.size;
    let sum: f64 = f.iter().map(|&v| f64::from(v)).sum();
    let mut sensor = sensor_for(seed, 0.1);
    let (r, c) = s.draw.origin_cell;
    // Values as text (Rust's shortest round-trip form): JSON numbers would be parsed as f64.
    let readings: Vec<String> = (0..4)
        .map(|_| sensor.read(&s.field, r, c).unwrap().to_string())
        .collect();
    let cells = [f[n * r + c], f[n * 50 + 50], f[n * 10 + 90]].map(|v| v.to_string());
    json!({
        "name": name,
        "seed": seed,
        "fnv1a": fnv1a(f),
        "sum": format!("{sum:.9}"),
        "origin_cell": [r, c],
        "steps": s.draw.steps,
        "particles": s.particles,
        "cells": cells,
        "readings_at_origin": readings,
    })
}

#[test]
fn scenarios_and_readings_equal_the_stored_golden_values() {
    let authors = ScenarioParams {
        origin: OriginKind::Diagonal,
        wind_direction: WindDirection::Fixed,
        tide: TideDraw::Fixed,
        ..ScenarioParams::default()
    };
    let now = Value::Array(vec![
        record("train 0", &ScenarioParams::default(), Split::Train.base()),
        record(
            "train 7",
            &ScenarioParams::default(),
            Split::Train.base() + 7,
        ),
        record("val 0", &ScenarioParams::default(), Split::Val.base()),
        record("test 0", &ScenarioParams::default(), Split::Test.base()),
        record(
            "test 99",
            &ScenarioParams::default(),
            Split::Test.base() + 99,
        ),
        record("authors family, test 0", &authors, Split::Test.base()),
    ]);
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/fields.json");
    if std::env::var_os("ASV_GOLDEN_WRITE").is_some() {
        std::fs::write(&file, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let stored: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    for (want, got) in stored
        .as_array()
        .unwrap()
        .iter()
        .zip(now.as_array().unwrap())
    {
        assert_eq!(want, got, "golden scenario {} moved", want["name"]);
    }
    assert_eq!(stored.as_array().unwrap().len(), 6);
}
