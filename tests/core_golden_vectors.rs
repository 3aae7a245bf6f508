//! The wire protocol against the golden vectors in firmware/protocol/golden_v1.txt and
//! golden_v2.txt (made by an independent Python implementation; the C firmware tests read
//! the same files). Covers: decode of each vector's bytes equals its fields, encode of its
//! fields equals its bytes; for v2 also commands (host encodes, board parses) and replies
//! (board encodes, host decodes).

use trifuse::core::wire::{
    encode_command, encode_frame, encode_reply, parse_command_block, Command, Decoder,
    DeviceConfig, DeviceIdentity, Event, Frame, MagPhases, Reply, ReplyResult, StatusFlags,
};

struct Vector {
    name: String,
    /// v2: command, reply or data.
    frame: String,
    wire: Vec<u8>,
    fields: Vec<(String, u64)>,
}

fn vectors() -> Vec<Vector> {
    read_vectors("golden_v1.txt")
}

fn read_vectors(file: &str) -> Vec<Vector> {
    let text = std::fs::read_to_string(format!(
        "{}/firmware/protocol/{file}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("golden vectors readable");
    let mut out = Vec::new();
    for block in text.split("\n\n") {
        let mut v = Vector {
            name: String::new(),
            frame: "data".into(),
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
                "frame" => v.frame = rest.to_string(),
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
    let w = |k: &str| get(k) as u16;
    Frame {
        version: get("version") as u8,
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
        let got: Vec<Frame> = d
            .push(&v.wire)
            .filter_map(|e| e.frame())
            .map(|x| x.frame)
            .collect();
        assert_eq!(frame_from(&v.fields).version, 1, "vector {}", v.name);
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

fn get(v: &Vector, k: &str) -> u64 {
    v.fields
        .iter()
        .find(|(n, _)| n == k)
        .unwrap_or_else(|| panic!("vector {}: field {k}", v.name))
        .1
}

fn command_from(v: &Vector) -> Command {
    assert_eq!(get(v, "kind"), 0x43, "vector {}", v.name);
    Command {
        seq: get(v, "seq") as u8,
        code: get(v, "command") as u8,
        arg: get(v, "arg") as u16,
    }
}

fn reply_from(v: &Vector) -> Reply {
    assert_eq!(get(v, "kind"), 0x52, "vector {}", v.name);
    Reply {
        seq: get(v, "seq") as u8,
        command: get(v, "command") as u8,
        result: ReplyResult::from_u8(get(v, "result") as u8),
        config: DeviceConfig {
            smpl_prd: get(v, "smpl_prd") as u16,
            sens_avg: get(v, "sens_avg") as u16,
            mag_rate: get(v, "mag_rate") as u8,
        },
        flags: get(v, "flags") as u8,
        identity: DeviceIdentity {
            protocol: get(v, "protocol") as u8,
            mcu: get(v, "mcu") as u8,
            firmware: get(v, "firmware") as u16,
            build_id: get(v, "build_id") as u32,
            serial: get(v, "serial") as u32,
        },
        detail: get(v, "detail") as u16,
    }
}

#[test]
fn v2_golden_vectors_both_directions() {
    let vs = read_vectors("golden_v2.txt");
    let count = |k: &str| vs.iter().filter(|v| v.frame == k).count();
    assert!(
        count("command") >= 7 && count("reply") >= 5 && count("data") >= 2,
        "every command, replies with ACK and NACK, v2 data frames"
    );
    for v in &vs {
        match v.frame.as_str() {
            "command" => {
                let c = command_from(v);
                assert_eq!(encode_command(&c).to_vec(), v.wire, "vector {}", v.name);
                assert_eq!(
                    parse_command_block(&v.wire[..v.wire.len() - 1]),
                    Ok(c),
                    "vector {}",
                    v.name
                );
                assert_eq!(v.fields.len(), 4, "vector {} lists every field", v.name);
            }
            "reply" => {
                let r = reply_from(v);
                assert_eq!(encode_reply(&r).to_vec(), v.wire, "vector {}", v.name);
                let got: Vec<Event> = Decoder::new().push(&v.wire).collect();
                assert_eq!(got, vec![Event::Reply(Box::new(r))], "vector {}", v.name);
                assert_eq!(v.fields.len(), 14, "vector {} lists every field", v.name);
            }
            "data" => {
                let f = frame_from(&v.fields);
                assert_eq!(f.version, 2, "vector {}", v.name);
                assert_eq!(encode_frame(&f).to_vec(), v.wire, "vector {}", v.name);
                let got: Vec<Frame> = Decoder::new()
                    .push(&v.wire)
                    .filter_map(|e| e.frame())
                    .map(|x| x.frame)
                    .collect();
                assert_eq!(got, vec![f], "vector {}", v.name);
            }
            other => panic!("vector {}: unknown frame kind {other}", v.name),
        }
    }
    // The reset cause and BUSY bits where the spec puts them.
    let wd = vs
        .iter()
        .find(|v| v.name == "data_v2_after_watchdog")
        .unwrap();
    assert_eq!(
        frame_from(&wd.fields).status.reset_cause(),
        trifuse::core::wire::ResetCause::Watchdog
    );
    let busy = vs.iter().find(|v| v.name == "data_v2_busy").unwrap();
    assert!(frame_from(&busy.fields).status.has(StatusFlags::BUSY));
}
