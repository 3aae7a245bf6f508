//! The live view (`--foxglove`), tested with Foxglove's own client libraries from npm
//! (`tests/peers/foxglove/client.mjs`: @foxglove/ws-protocol, @foxglove/rosmsg2-serialization):
//! a client connects, subscribes to every channel, and decodes the CDR messages, which
//! equal the bag the same run recorded, field for field (`check_bag.py`). A second client
//! that subscribes and then reads nothing costs the run nothing: no frame is lost and the
//! first client is still served. No DDS here (`--no-publish`): WebSocket on loopback.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

fn client_dir() -> PathBuf {
    common::peers_dir().join("foxglove")
}

/// Starts the Foxglove client for `seconds`; `stall`: subscribe, then read nothing.
fn client(url: &str, seconds: u32, out: &Path, stall: bool) -> Child {
    let dir = client_dir();
    assert!(
        dir.join("node_modules").exists(),
        "no npm packages for the Foxglove client: run scripts/test.sh (npm ci in {})",
        dir.display()
    );
    let mut c = Command::new("node");
    c.arg(dir.join("client.mjs"))
        .arg(url)
        .arg(seconds.to_string())
        .arg(out)
        .stdout(Stdio::piped());
    if stall {
        c.arg("--stall");
    }
    c.spawn().expect("node (scripts/test.sh checks for it)")
}

/// A trifuse command with `--foxglove 127.0.0.1:0`, started; the server's URL, read from
/// its log, and the rest of its log.
fn start_with_view(args: &[&str]) -> (Child, String, std::thread::JoinHandle<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args(args)
        .args(["--foxglove", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start trifuse");
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut log = String::new();
    let url = loop {
        let mut line = String::new();
        if err.read_line(&mut line).unwrap() == 0 {
            panic!("trifuse ended before serving the view: {log}");
        }
        log.push_str(&line);
        if let Some(rest) = line.split("Foxglove live view on ").nth(1) {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut s);
        s
    });
    (child, url, rest)
}

/// The client's summary: the advertised channels and the messages it got.
fn summary(c: Child) -> serde_yaml::Value {
    let out = c.wait_with_output().unwrap();
    let s = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "the Foxglove client failed: {s}");
    serde_yaml::from_str(s.lines().last().unwrap_or("")).expect("a JSON summary")
}

fn check_channels(s: &serde_yaml::Value) {
    let adv = s["advertised"].as_sequence().unwrap();
    let find = |topic: &str| {
        adv.iter()
            .find(|c| c["topic"].as_str() == Some(topic))
            .unwrap_or_else(|| panic!("{topic} not advertised: {adv:?}"))
    };
    for (topic, ty) in [
        ("/imu/data_raw", "sensor_msgs/msg/Imu"),
        ("/imu/data", "sensor_msgs/msg/Imu"),
        ("/imu/mag", "sensor_msgs/msg/MagneticField"),
        ("/imu/temperature", "sensor_msgs/msg/Temperature"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        // The pose the 3D panel draws.
        ("/tf", "tf2_msgs/msg/TFMessage"),
    ] {
        let c = find(topic);
        assert_eq!(c["encoding"].as_str(), Some("cdr"), "{topic}");
        assert_eq!(c["schemaEncoding"].as_str(), Some("ros2msg"), "{topic}");
        assert_eq!(c["schemaName"].as_str(), Some(ty), "{topic}");
        assert!(s["counts"][topic].as_u64().unwrap_or(0) > 0, "no {topic}");
    }
    assert_eq!(find("/trifuse/rpy")["encoding"].as_str(), Some("json"));
    assert!(s["counts"]["/trifuse/rpy"].as_u64().unwrap_or(0) > 1000);
    check_layout(adv);
}

/// `config/foxglove_layout.json` shows what the server sends: every plotted path's topic
/// is advertised and its first field is in that channel's schema; the 3D panel's pose and
/// the diagnostics panel's topic are channels.
fn check_layout(adv: &[serde_yaml::Value]) {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/foxglove_layout.json"),
    )
    .unwrap();
    let layout: serde_yaml::Value = serde_yaml::from_str(&text).expect("the layout is JSON");
    let panels = layout["configById"].as_mapping().unwrap();
    let topics: Vec<&str> = adv.iter().filter_map(|c| c["topic"].as_str()).collect();
    let mut plotted = 0;
    for (id, cfg) in panels {
        for p in cfg["paths"].as_sequence().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            let (topic, fields) = path.split_once('.').unwrap();
            assert!(
                topics.contains(&topic),
                "{id:?} plots {path}: {topic} is not a channel"
            );
            let field = fields.split('.').next().unwrap();
            // The field is in the topic's schema (ros2msg or JSON schema).
            let rpy = "fused raw roll_deg pitch_deg yaw_deg";
            let schema = match topic {
                "/trifuse/rpy" => rpy.to_string(),
                t => trifuse::iface::catalogue::CATALOGUE
                    .iter()
                    .find(|c| c.resolve("/", &[]) == t)
                    .expect("a catalogue topic")
                    .msg
                    .schema(),
            };
            assert!(schema.contains(field), "{path}: no field {field}");
            plotted += 1;
        }
    }
    assert!(plotted >= 15, "{plotted} plotted paths");
    assert!(topics.contains(
        &panels[&serde_yaml::Value::from("DiagnosticSummary!diag")]["topicToRender"]
            .as_str()
            .unwrap()
    ));
    for t in panels[&serde_yaml::Value::from("3D!board")]["topics"]
        .as_mapping()
        .unwrap()
        .keys()
    {
        assert!(
            topics.contains(&t.as_str().unwrap()),
            "3D panel topic {t:?}"
        );
    }
}

#[test]
fn a_foxglove_client_decodes_the_demo_field_for_field_and_a_silent_one_costs_nothing() {
    let dir = common::tmp_dir("foxglove_demo");
    let bag = dir.join("demo.mcap");
    let bag_arg = bag.display().to_string();
    let (demo, url, log) = start_with_view(&[
        "demo",
        "--no-publish",
        "--duration",
        "6",
        "--record",
        &bag_arg,
    ]);
    let (out, stalled) = (dir.join("client.jsonl"), dir.join("stalled.jsonl"));
    let silent = client(&url, 8, &stalled, true);
    let reader = client(&url, 8, &out, false);
    let demo_out = demo.wait_with_output().unwrap();
    let log = log.join().unwrap();
    let stdout = String::from_utf8_lossy(&demo_out.stdout);
    assert!(demo_out.status.success(), "{log}");
    // Nothing lost with a client that reads nothing connected.
    assert!(
        stdout.contains(&format!(
            "demo: {} frames, 0 lost",
            (6.0f64 * 819.2).round()
        )),
        "{stdout}{log}"
    );
    let s = summary(reader);
    let _ = summary(silent);
    check_channels(&s);
    // Every decoded message equals the recorded one; most arrived.
    eprintln!(
        "{}",
        common::check_bag_against_peer(&bag, &out, Some((6.0f64 * 819.2).round() as u64))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_shows_a_recorded_bag_live() {
    let dir = common::tmp_dir("foxglove_replay");
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/kalman_tilt");
    let bag_arg = bag.display().to_string();
    // At twice the recorded pace: the messages arrive paced, stamps as recorded.
    let (replay, url, log) = start_with_view(&["replay", "--rate", "2", "--verify", &bag_arg]);
    let out = dir.join("client.jsonl");
    let reader = client(&url, 6, &out, false);
    let r = replay.wait_with_output().unwrap();
    let log = log.join().unwrap();
    assert!(r.status.success(), "{log}");
    let s = summary(reader);
    check_channels(&s);
    let mcap = trifuse::bag::reader::mcap_files(&bag).unwrap().remove(0);
    eprintln!("{}", common::check_bag_against_peer(&mcap, &out, None));
    let _ = std::fs::remove_dir_all(&dir);
}
