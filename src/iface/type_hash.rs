//! REP-2011 type hashes (`RIHS01_<sha256>`) of the message types trifuse publishes,
//! subscribes or records, computed from the .msg definitions in `msg_mapping/msg`.
//!
//! The algorithm (REP-2011 "Type hash"; rosidl_generator_type_description) hashes the
//! JSON form of a `type_description_interfaces/TypeDescription`: the type's fields and
//! every type it references (transitively, sorted by name), each field as its name and a
//! `FieldType` (type id, array capacity, string capacity, nested type name). Constants
//! and default values are not part of it. The JSON is written with `", "` and `": "`
//! separators and the keys in declaration order, so comments and whitespace in a .msg
//! file do not change the hash, while a renamed, retyped or reordered field does.
//!
//! rosbag2 (Jazzy) writes these hashes into `metadata.yaml`; the Zenoh transport puts
//! them in its key expressions.

use std::collections::BTreeMap;

/// What is wrong with a definition.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TypeHashError {
    #[error("{type_name}: line {line:?} is not `type name`")]
    BadLine { type_name: String, line: String },
    #[error("{type_name}: bad array or bound in {ty:?}")]
    BadBound { type_name: String, ty: String },
    #[error("{type_name} refers to {missing}, whose definition is not in the schema")]
    Missing { type_name: String, missing: String },
}

// type_description_interfaces/msg/FieldType ids.
const NESTED_TYPE: u8 = 1;
const BOUNDED_STRING: u8 = 21;
const BOUNDED_WSTRING: u8 = 22;
/// Added to the element's id for `T[N]`, `T[<=N]` and `T[]`.
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;

fn primitive_id(name: &str) -> Option<u8> {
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
        "char" => 13,
        "wchar" => 14,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

#[derive(Debug, Clone, PartialEq)]
struct FieldType {
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    ty: FieldType,
}

/// `pkg/Type` or `pkg/msg/Type` as `pkg/msg/Type`; a bare `Type` is in `pkg` (and a bare
/// `Header` is std_msgs', as in ROS 1 and rosidl).
fn full_name(name: &str, pkg: &str) -> String {
    match name.split('/').collect::<Vec<_>>()[..] {
        [p, t] => format!("{p}/msg/{t}"),
        [_, _, _] => name.to_string(),
        _ if name == "Header" => "std_msgs/msg/Header".into(),
        _ => format!("{pkg}/msg/{name}"),
    }
}

fn parse_type(ty: &str, pkg: &str, type_name: &str) -> Result<FieldType, TypeHashError> {
    let bad = || TypeHashError::BadBound {
        type_name: type_name.into(),
        ty: ty.into(),
    };
    let num = |s: &str| s.parse::<u64>().map_err(|_| bad());
    let (base, add, capacity) = match ty.find('[') {
        None => (ty, 0, 0),
        Some(i) => {
            let inner = ty[i + 1..].strip_suffix(']').ok_or_else(bad)?;
            let base = &ty[..i];
            if inner.is_empty() {
                (base, UNBOUNDED_SEQUENCE, 0)
            } else if let Some(n) = inner.strip_prefix("<=") {
                (base, BOUNDED_SEQUENCE, num(n)?)
            } else {
                (base, ARRAY, num(inner)?)
            }
        }
    };
    let (elem, string_capacity, nested) = if let Some(n) = base.strip_prefix("string<=") {
        (BOUNDED_STRING, num(n)?, String::new())
    } else if let Some(n) = base.strip_prefix("wstring<=") {
        (BOUNDED_WSTRING, num(n)?, String::new())
    } else if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else {
        (NESTED_TYPE, 0, full_name(base, pkg))
    };
    Ok(FieldType {
        type_id: elem + add,
        capacity,
        string_capacity,
        nested_type_name: nested,
    })
}

/// The fields of one .msg text (constants skipped).
fn parse_fields(type_name: &str, text: &str) -> Result<Vec<Field>, TypeHashError> {
    let pkg = type_name.split('/').next().unwrap_or_default();
    let mut fields = Vec::new();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else {
            return Err(TypeHashError::BadLine {
                type_name: type_name.into(),
                line: raw.into(),
            });
        };
        // `type NAME=value` (or `NAME =value`) is a constant; anything after a field's
        // name is its default value. Neither is hashed.
        if name.contains('=') || words.clone().next().is_some_and(|w| w.starts_with('=')) {
            continue;
        }
        fields.push(Field {
            name: name.into(),
            ty: parse_type(ty, pkg, type_name)?,
        });
    }
    if fields.is_empty() {
        // rosidl gives an empty message this one member (rosidl_adapter, "empty structs").
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            ty: FieldType {
                type_id: 3,
                capacity: 0,
                string_capacity: 0,
                nested_type_name: String::new(),
            },
        });
    }
    Ok(fields)
}

/// The definitions in a `ros2msg` schema: the main type's text, then each dependency
/// after a line of `=` and `MSG: pkg/Type` (the layout of `RosType::schema`).
fn split_schema(type_name: &str, schema: &str) -> BTreeMap<String, String> {
    let mut defs = BTreeMap::new();
    let mut name = type_name.to_string();
    let mut text = String::new();
    let mut lines = schema.lines().peekable();
    while let Some(line) = lines.next() {
        let is_separator = line.len() >= 3 && line.bytes().all(|b| b == b'=');
        let next_is_msg = lines.peek().is_some_and(|l| l.starts_with("MSG: "));
        if is_separator && next_is_msg {
            let header = lines.next().unwrap_or_default();
            defs.insert(std::mem::take(&mut name), std::mem::take(&mut text));
            let pkg = type_name.split('/').next().unwrap_or_default();
            name = full_name(header["MSG: ".len()..].trim(), pkg);
        } else {
            text.push_str(line);
            text.push('\n');
        }
    }
    defs.insert(name, text);
    defs
}

fn json_fields(out: &mut String, type_name: &str, fields: &[Field]) {
    out.push_str(&format!("{{\"type_name\": \"{type_name}\", \"fields\": ["));
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str(&format!(
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \
             \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
            f.name, f.ty.type_id, f.ty.capacity, f.ty.string_capacity, f.ty.nested_type_name
        ));
    }
    out.push_str("]}");
}

/// The hashed JSON text of `type_name` (`pkg/msg/Type`) given its `ros2msg` schema.
pub fn hashable_json(type_name: &str, schema: &str) -> Result<String, TypeHashError> {
    let defs = split_schema(type_name, schema);
    let mut parsed: BTreeMap<String, Vec<Field>> = BTreeMap::new();
    for (name, text) in &defs {
        parsed.insert(name.clone(), parse_fields(name, text)?);
    }
    // The types reachable from the main one; BTreeSet order is rosidl's sort by name.
    let mut referenced = std::collections::BTreeSet::new();
    let mut todo = vec![type_name.to_string()];
    while let Some(t) = todo.pop() {
        let fields = parsed.get(&t).ok_or_else(|| TypeHashError::Missing {
            type_name: type_name.into(),
            missing: t.clone(),
        })?;
        for f in fields {
            let n = &f.ty.nested_type_name;
            if !n.is_empty() && referenced.insert(n.clone()) {
                todo.push(n.clone());
            }
        }
    }
    let mut out = String::from("{\"type_description\": ");
    json_fields(&mut out, type_name, &parsed[type_name]);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, name) in referenced.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        json_fields(&mut out, name, &parsed[name]);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_<hex sha256>` of `type_name` given its `ros2msg` schema.
pub fn rihs01(type_name: &str, schema: &str) -> Result<String, TypeHashError> {
    let json = hashable_json(type_name, schema)?;
    Ok(format!(
        "RIHS01_{}",
        super::sha256::hex(&super::sha256::digest(json.as_bytes()))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iface::msgs::*;
    use crate::iface::schema::RosType;

    fn hash<T: RosType>() -> String {
        T::type_hash().expect("schema parses")
    }

    /// rosidl's values, from the `*__description.c` files rosidl generates for ROS 2
    /// Jazzy (e.g. `sensor_msgs/msg/detail/imu__description.c`, `TYPE_HASH`).
    #[test]
    fn equal_to_rosidl() {
        let time = (
            "builtin_interfaces/msg/Time",
            "builtin_interfaces/Time",
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
        );
        let header = (
            "std_msgs/msg/Header",
            "std_msgs/Header",
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
        );
        let vec3 = (
            "geometry_msgs/msg/Vector3",
            "geometry_msgs/Vector3",
            "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
        );
        // Each dependency alone, from its .msg text (with the schema's own dependencies).
        let imu = Imu::schema();
        let defs = split_schema(&Imu::type_name(), &imu);
        let header_schema = format!(
            "{}{}\nMSG: builtin_interfaces/Time\n{}",
            defs["std_msgs/msg/Header"],
            "=".repeat(80),
            defs["builtin_interfaces/msg/Time"]
        );
        assert_eq!(rihs01(time.0, &defs[time.0]).unwrap(), time.2, "{}", time.1);
        assert_eq!(
            rihs01(header.0, &header_schema).unwrap(),
            header.2,
            "{}",
            header.1
        );
        assert_eq!(rihs01(vec3.0, &defs[vec3.0]).unwrap(), vec3.2, "{}", vec3.1);
        assert_eq!(
            hash::<Imu>(),
            "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"
        );
    }

    /// The other types, as rosbags 0.11.9 computes them (`Typestore.hash_rihs01`, ROS 2
    /// Jazzy store); `tests/interop.rs` recomputes them with rosbags on a recorded bag.
    #[test]
    fn equal_to_rosbags() {
        for (ours, theirs) in [
            (
                hash::<MagneticField>(),
                "RIHS01_e80f32f56a20486c9923008fc1a1db07bbb273cbbf6a5b3bfa00835ee00e4dff",
            ),
            (
                hash::<Temperature>(),
                "RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8",
            ),
            (
                hash::<DiagnosticArray>(),
                "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            ),
            (
                hash::<TfMessage>(),
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
            (
                hash::<Clock>(),
                "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
            ),
            (
                hash::<TransitionEvent>(),
                "RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38",
            ),
            (
                hash::<QuaternionStamped>(),
                "RIHS01_381add86c6c3160644d228ca342182c7fd6c7fab11c7a85ad817a9cc22dbac6e",
            ),
        ] {
            assert_eq!(ours, theirs);
        }
    }

    /// /rosout's type, which ros2-client publishes for the node (its .msg is in
    /// msg_mapping for the hash alone).
    #[test]
    fn rosout_log_equals_rosbags() {
        let schema = format!(
            "{}{}\nMSG: builtin_interfaces/Time\n{}",
            include_str!("../../msg_mapping/msg/rcl_interfaces/Log.msg"),
            "=".repeat(80),
            include_str!("../../msg_mapping/msg/builtin_interfaces/Time.msg")
        );
        assert_eq!(
            rihs01("rcl_interfaces/msg/Log", &schema).unwrap(),
            "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac"
        );
    }

    #[test]
    fn every_recorded_type_hashes() {
        for h in [
            hash::<Imu>(),
            hash::<MagneticField>(),
            hash::<Temperature>(),
            hash::<TfMessage>(),
            hash::<QuaternionStamped>(),
            hash::<SerialChunk>(),
            hash::<DiagnosticArray>(),
            hash::<Clock>(),
            hash::<TransitionEvent>(),
        ] {
            assert!(h.starts_with("RIHS01_") && h.len() == 7 + 64, "{h}");
        }
    }

    #[test]
    fn comments_and_constants_do_not_count_but_fields_do() {
        let base = rihs01("p/msg/T", "int32 a\nstring b\n").unwrap();
        let commented = rihs01("p/msg/T", "# doc\nint32 a  # x\nint8 K=3\nstring b \"d\"\n");
        assert_eq!(commented.unwrap(), base);
        assert_ne!(rihs01("p/msg/T", "string b\nint32 a\n").unwrap(), base);
        assert_ne!(rihs01("p/msg/T", "int64 a\nstring b\n").unwrap(), base);
    }

    #[test]
    fn arrays_bounds_and_errors() {
        let j = hashable_json("p/msg/T", "float64[9] a\nuint8[] b\nstring<=5[<=3] c\n").unwrap();
        assert!(j.contains("\"type_id\": 59, \"capacity\": 9,"), "{j}");
        assert!(j.contains("\"type_id\": 147, \"capacity\": 0,"), "{j}");
        assert!(
            j.contains("\"type_id\": 117, \"capacity\": 3, \"string_capacity\": 5"),
            "{j}"
        );
        assert!(matches!(
            rihs01("p/msg/T", "int32[x] a\n"),
            Err(TypeHashError::BadBound { .. })
        ));
        assert!(matches!(
            rihs01("p/msg/T", "Other a\n"),
            Err(TypeHashError::Missing { .. })
        ));
        assert!(matches!(
            rihs01("p/msg/T", "int32\n"),
            Err(TypeHashError::BadLine { .. })
        ));
    }
}
