//! RIHS01 type hashes (REP-2011): the sha256 of a message type's description (its fields and
//! those of every type it uses) in the JSON form ROS 2 hashes, as `RIHS01_<hex>`. rosbag2 writes
//! it as a channel's `topic_type_hash`; readers such as rosbags check it against their own.

use crate::TypeInfo;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

/// Why a definition could not be hashed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot hash {type_name}: {reason}")]
pub struct HashError {
    pub type_name: String,
    pub reason: String,
}

/// Type ids of the type description (type_description_interfaces/FieldType).
fn primitive_id(name: &str) -> Option<u32> {
    Some(match name {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "float128" => 12,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        _ => return None,
    })
}

/// A JSON string literal as Python's `json.dumps` writes it (ASCII only here).
fn quote(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                out.push_str(&format!("\\u{:04x}", c as u32))
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// `pkg/msg/Type` of a field type written in `package`'s .msg file.
fn full_name(package: &str, written: &str) -> String {
    match written.split_once('/') {
        _ if written == "Header" => "std_msgs/msg/Header".into(),
        Some((pkg, name)) => format!("{pkg}/msg/{name}"),
        None => format!("{package}/msg/{written}"),
    }
}

/// The JSON of one type's description; nested types are added to `seen`.
fn describe(info: &TypeInfo, seen: &mut BTreeMap<String, String>) -> Result<String, HashError> {
    let me = info.ros_name();
    let err = |reason: String| HashError {
        type_name: me.clone(),
        reason,
    };
    let mut fields = Vec::new();
    for line in info.definition.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else {
            return Err(err(format!("cannot read the line `{line}`")));
        };
        if name.contains('=') || words.next().is_some_and(|w| w.starts_with('=')) {
            continue; // a constant
        }
        // Arrays T[N], bounded sequences T[<=N], sequences T[].
        let (base, increment, capacity) = match ty.split_once('[') {
            None => (ty, 0, 0),
            Some((base, rest)) => {
                let inner = rest.trim_end_matches(']');
                if inner.is_empty() {
                    (base, 144, 0)
                } else if let Some(n) = inner.strip_prefix("<=") {
                    (
                        base,
                        96,
                        n.parse().map_err(|_| err(format!("bad bound in `{ty}`")))?,
                    )
                } else {
                    (
                        base,
                        48,
                        inner
                            .parse()
                            .map_err(|_| err(format!("bad size in `{ty}`")))?,
                    )
                }
            }
        };
        let (type_id, string_capacity, nested) = if let Some(bound) = base.strip_prefix("string<=")
        {
            (
                increment + 21,
                bound
                    .parse::<u64>()
                    .map_err(|_| err(format!("bad string bound `{base}`")))?,
                String::new(),
            )
        } else if let Some(id) = primitive_id(base) {
            (increment + id, 0, String::new())
        } else {
            let nested = full_name(info.package, base);
            let dep = info
                .dependencies
                .iter()
                .find(|d| d.ros_name() == nested)
                .ok_or_else(|| err(format!("`{base}` is not among the type's dependencies")))?;
            if !seen.contains_key(&nested) {
                seen.insert(nested.clone(), String::new());
                let text = describe(dep, seen)?;
                seen.insert(nested.clone(), text);
            }
            (increment + 1, 0, nested)
        };
        fields.push(format!(
            "{{\"name\": {}, \"type\": {{\"type_id\": {type_id}, \"capacity\": {capacity}, \"string_capacity\": {string_capacity}, \"nested_type_name\": {}}}}}",
            quote(name),
            quote(&nested)
        ));
    }
    if fields.is_empty() {
        fields.push(
            "{\"name\": \"structure_needs_at_least_one_member\", \"type\": {\"type_id\": 3, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}".into(),
        );
    }
    Ok(format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        quote(&me),
        fields.join(", ")
    ))
}

/// `RIHS01_<sha256 hex>` of `info`.
pub fn rihs01(info: &TypeInfo) -> Result<String, HashError> {
    let mut seen = BTreeMap::new();
    let main = describe(info, &mut seen)?;
    seen.remove(&info.ros_name());
    let referenced: Vec<&str> = seen.values().map(String::as_str).collect();
    let json = format!(
        "{{\"type_description\": {main}, \"referenced_type_descriptions\": [{}]}}",
        referenced.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn every_type_hashes() {
        for info in crate::all_types() {
            let h = rihs01(info).unwrap();
            assert!(h.starts_with("RIHS01_") && h.len() == 7 + 64, "{h}");
        }
        // Different types, different hashes; the same type, the same hash.
        assert_ne!(
            rihs01(&crate::geometry_msgs::POINT).unwrap(),
            rihs01(&crate::geometry_msgs::VECTOR3).unwrap()
        );
        assert_eq!(
            rihs01(&crate::grid_map_msgs::GRID_MAP).unwrap(),
            rihs01(&crate::grid_map_msgs::GRID_MAP).unwrap()
        );
    }
}
