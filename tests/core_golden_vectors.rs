//! Wire protocol v1 against the golden vectors in firmware/protocol/golden_v1.txt (made by
//! an independent Python implementation; the C firmware tests read the same file).
//! Covers: decode of each vector's bytes equals its fields, encode of its fields equals its bytes.

use trifuse::core::wire::{encode_frame, Decoder, Frame, MagPhases, StatusFlags};

struct Vector {
    name: String,
    wire: Vec<u8>,
    fields: Vec<(String, u64)>,
}

fn vectors() -> Vec<Vector> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/firmware/protocol/golden_v1.txt"
    ))
    .expect("golden vectors readable");
    let mut out = Vec::new();
    for block in text.split("\n\n") {
        let mut v = Vector {
            name: String::new(),
            wire: vec![],
            fields: vec![],
        };
        for line in block
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        {
            let (k, rest) = line.split_once(' ').expect("key value");
            match k {
                "name" => v.name = rest.to_string(),
                "wire" => {
                    v.wire = rest
                        .split(' ')
                        .map(|h| u8::from_str_radix(h, 16).unwrap())
                        .collect()
                }
                _ => v.fields.push((k.to_string(), rest.parse().unwrap())),
            }
        }
        if !v.name.is_empty() {
            out.push(v);
        }
    }
    out
}

fn frame_from(fields: &[(String, u64)]) -> Frame {
    let get = |k: &str| {
        fields
            .iter()
            .find(|(n, _)| n == k)
            .unwrap_or_else(|| panic!("field {k}"))
            .1
    };
    assert_eq!(get("version"), 1);
    let w = |k: &str| get(k) as u16;
    Frame {
        status: StatusFlags(get("status") as u8),
        counter: w("counter"),
        sample_clock: get("sample_clock") as u32,
        gyro_words: [w("gyro_x"), w("gyro_y"), w("gyro_z")],
        accel_words: [w("accel_x"), w("accel_y"), w("accel_z")],
        temp_word: w("temp"),
        diag_stat: w("diag_stat"),
        mag_counter: get("mag_counter") as u8,
        mag: MagPhases {
            set: [w("mag_set_x"), w("mag_set_y"), w("mag_set_z")],
            reset: [w("mag_reset_x"), w("mag_reset_y"), w("mag_reset_z")],
        },
    }
}

#[test]
fn golden_vectors_decode_to_their_fields() {
    let vs = vectors();
    assert!(
        vs.len() >= 4,
        "expected at least 4 vectors, found {}",
        vs.len()
    );
    for v in &vs {
        let mut d = Decoder::new();
        let got: Vec<Frame> = d.push(&v.wire).map(|x| x.frame).collect();
        assert_eq!(got, vec![frame_from(&v.fields)], "vector {}", v.name);
        assert_eq!(
            v.fields.len(),
            19,
            "vector {} lists every payload field",
            v.name
        );
    }
}

#[test]
fn golden_vectors_encode_to_their_bytes() {
    for v in vectors() {
        assert_eq!(
            encode_frame(&frame_from(&v.fields)).to_vec(),
            v.wire,
            "vector {}",
            v.name
        );
    }
}
