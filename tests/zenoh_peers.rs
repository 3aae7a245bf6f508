//! The node over Zenoh (rmw_zenoh's mapping) against real Zenoh peers from PyPI
//! (`eclipse-zenoh` 1.6.2, the Zenoh of rmw_zenoh on Jazzy and Kilted; the peers are
//! `tests/peers/zenoh_peer.py`), each test in network namespaces it creates itself:
//! - a Python router; a subscriber on the exact data keys (hashes written in the peer)
//!   decodes the CDR itself and equals the bag field for field; a liveliness subscriber
//!   sees the node, publisher and service tokens in rmw_zenoh's format; a querier gets a
//!   parameter and calls `~/reset`;
//! - two namespaces joined by a veth pair: the router and the subscriber in one, trifuse
//!   in the other; the same for DDS with a Cyclone DDS reader;
//! - TLS with mutual authentication and user/password: a peer with a certificate of
//!   another CA, or a wrong password, is refused and receives nothing.
#![cfg(feature = "zenoh")]

mod common;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};

const IMU_HASH: &str = "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b";
const TRIGGER_HASH: &str =
    "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f";

fn peer(args: &[&OsStr]) -> Child {
    common::start_peer("zenoh_peer.py", args)
}

/// A peer role connected to the router at `ep` (`--connect ep` after `args`).
fn peer_at(ep: &str, args: &[&OsStr]) -> Child {
    let mut a: Vec<&OsStr> = args.to_vec();
    a.extend([OsStr::new("--connect"), OsStr::new(ep)]);
    peer(&a)
}

/// Waits for a peer and returns its summary (its last stdout line, JSON).
fn summary(child: Child, what: &str) -> serde_yaml::Value {
    let out = child.wait_with_output().expect("peer");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{what} failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let last = stdout.lines().last().unwrap_or("");
    serde_yaml::from_str(last).unwrap_or_else(|e| panic!("{what}: {e}: {stdout}"))
}

/// `trifuse demo` over Zenoh for `seconds`, recording `bag`, with extra environment.
fn demo(prefix: &[&str], seconds: f64, bag: &Path, env: &[(&str, &OsStr)]) -> Output {
    let exe = env!("CARGO_BIN_EXE_trifuse");
    let (cmd, args): (&str, Vec<&OsStr>) = match prefix.split_first() {
        Some((c, rest)) => {
            let mut a: Vec<&OsStr> = rest.iter().map(OsStr::new).collect();
            a.push(OsStr::new(exe));
            (c, a)
        }
        None => (exe, Vec::new()),
    };
    let mut c = Command::new(cmd);
    c.args(args)
        .args([
            "demo",
            "--transport",
            "zenoh",
            "--duration",
            &seconds.to_string(),
            "--record",
        ])
        .arg(bag);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("run trifuse demo");
    assert!(
        out.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn frames(seconds: f64) -> u64 {
    (seconds * 819.2_f64).round() as u64
}

#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn zenoh_router_subscriber_liveliness_and_querier_agree_with_the_demo() {
    if !common::enter_private_netns(
        "zenoh_router_subscriber_liveliness_and_querier_agree_with_the_demo",
    ) {
        return;
    }
    let dir = common::tmp_dir("zenoh");
    let sub_out = dir.join("sub.jsonl");
    let live_out = dir.join("tokens.json");
    let bag = dir.join("demo.mcap");
    let ep = "tcp/127.0.0.1:7447";
    let router = common::KillOnDrop(peer(&["router".as_ref(), ep.as_ref(), "40".as_ref()]));
    let sub = peer_at(ep, &["sub".as_ref(), sub_out.as_os_str(), "12".as_ref()]);
    let live = peer_at(
        ep,
        &["liveliness".as_ref(), live_out.as_os_str(), "12".as_ref()],
    );
    let query = peer_at(ep, &["query".as_ref()]);
    // rmw_zenoh's default session: a peer connecting to tcp/localhost:7447.
    let seconds = 6.0;
    let out = demo(&[], seconds, &bag, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("zenoh: connected to router"), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let n = frames(seconds);
    assert!(
        stdout.contains(&format!("demo: {n} frames, 0 lost")),
        "{stdout}"
    );

    let s = summary(sub, "subscriber");
    assert_eq!(
        s["bad_attachments"].as_sequence().map(Vec::len),
        Some(0),
        "{s:?}"
    );
    assert_eq!(s["seq_gaps"].as_u64(), Some(0), "{s:?}");
    assert_eq!(s["publishers"].as_u64(), Some(4), "{s:?}");
    eprintln!(
        "{}",
        common::check_bag_against_peer(&bag, &sub_out, Some(n))
    );

    let q = summary(query, "querier");
    assert_eq!(q["type"].as_u64(), Some(4), "{q:?}");
    assert_eq!(q["value"].as_str(), Some("imu_link"), "{q:?}");
    assert_eq!(q["reset"]["success"].as_bool(), Some(true), "{q:?}");
    // ~/set_parameters over Zenoh: accepted, applied, and the node says so.
    assert_eq!(q["set"][0][0].as_bool(), Some(true), "{q:?}");
    assert_eq!(q["after"].as_str(), Some("zenoh_imu"), "{q:?}");
    assert!(stderr.contains("parameter frame_id set to"), "{stderr}");
    assert!(stderr.contains("~/reset: filter restarted"), "{stderr}");

    summary(live, "liveliness");
    let tokens: Vec<String> =
        serde_yaml::from_str(&std::fs::read_to_string(&live_out).unwrap()).unwrap();
    let node: Vec<&String> = tokens.iter().filter(|t| t.contains("/NN/")).collect();
    assert_eq!(node.len(), 1, "{tokens:#?}");
    let chunks: Vec<&str> = node[0].split('/').collect();
    assert_eq!(chunks.len(), 9, "{}", node[0]);
    assert_eq!(&chunks[..2], ["@ros2_lv", "0"]);
    assert!(chunks[2].len() >= 16 && chunks[2].chars().all(|c| c.is_ascii_hexdigit()));
    assert_eq!(chunks[3], chunks[4], "a node's eid is its nid");
    assert_eq!(&chunks[5..], ["NN", "%", "%", "trifuse"]);
    let zid_nid = format!("@ros2_lv/0/{}/{}/", chunks[2], chunks[3]);
    let entity = |kind: &str, name: &str, ty: &str, hash: &str| {
        let tail = format!("/{kind}/%/%/trifuse/{name}/{ty}/{hash}/::,10:,:,:,,");
        assert!(
            tokens.iter().any(|t| t.starts_with(&zid_nid)
                && t.ends_with(&tail)
                && t.split('/').count() == 13),
            "no token ending {tail}: {tokens:#?}"
        );
    };
    entity(
        "MP",
        "%imu%data_raw",
        "sensor_msgs::msg::dds_::Imu_",
        IMU_HASH,
    );
    entity("MP", "%imu%data", "sensor_msgs::msg::dds_::Imu_", IMU_HASH);
    entity(
        "SS",
        "%trifuse%reset",
        "std_srvs::srv::dds_::Trigger_",
        TRIGGER_HASH,
    );
    assert!(tokens
        .iter()
        .any(|t| t.contains("/MP/%/%/trifuse/%rosout/rcl_interfaces::msg::dds_::Log_/")));
    assert!(tokens
        .iter()
        .any(|t| t.contains("/SS/%/%/trifuse/%trifuse%set_parameters/")));
    drop(router);
    let _ = std::fs::remove_dir_all(&dir);
}

/// use_sim_time takes `/clock` from a Zenoh publisher; `replay --publish` republishes a
/// library bag on Zenoh and the subscriber's messages equal the bag's.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn zenoh_clock_drives_sim_time_and_replay_publishes_on_zenoh() {
    if !common::enter_private_netns("zenoh_clock_drives_sim_time_and_replay_publishes_on_zenoh") {
        return;
    }
    let dir = common::tmp_dir("zenoh-clock");
    let ep = "tcp/127.0.0.1:7447";
    let router = common::KillOnDrop(peer(&["router".as_ref(), ep.as_ref(), "60".as_ref()]));
    let clock = common::KillOnDrop(peer_at(ep, &["clock".as_ref(), "20".as_ref()]));
    let params = dir.join("simtime.yaml");
    std::fs::write(
        &params,
        "trifuse:\n  ros__parameters:\n    use_sim_time: true\n",
    )
    .unwrap();
    let bag = dir.join("simtime.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--transport",
            "zenoh",
            "--duration",
            "4",
            "--params-file",
        ])
        .arg(&params)
        .arg("--record")
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop(clock);
    let stamps = common::imu_raw_stamps(&bag);
    assert!(stamps.len() > 3000, "{} samples", stamps.len());
    // Sim time from 1000 s (at most 20 s in), not the system clock.
    assert!(
        stamps.iter().all(|t| (1000.0..1020.0).contains(t)),
        "{:?} .. {:?}",
        stamps.first(),
        stamps.last()
    );

    let sub_out = dir.join("replay.jsonl");
    let sub = peer_at(ep, &["sub".as_ref(), sub_out.as_os_str(), "12".as_ref()]);
    let lib = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/seed_tilt");
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "replay",
            "--rate",
            "2",
            "--publish",
            "--verify",
            "--transport",
            "zenoh",
        ])
        .arg(&lib)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = summary(sub, "subscriber of the replay");
    assert!(s["received"].as_u64().unwrap_or(0) > 0, "{s:?}");
    let mcap = trifuse::bag::reader::mcap_files(&lib).unwrap().remove(0);
    eprintln!("{}", common::check_bag_against_peer(&mcap, &sub_out, None));
    drop(router);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `trifuse filter --transport zenoh`: another driver's imu/data_raw and imu/mag on
/// Zenoh in, imu/data out, within 1 deg of the driver's truth.
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn zenoh_filter_node_fuses_another_drivers_data() {
    if !common::enter_private_netns("zenoh_filter_node_fuses_another_drivers_data") {
        return;
    }
    let ep = "tcp/127.0.0.1:7447";
    let router = common::KillOnDrop(peer(&["router".as_ref(), ep.as_ref(), "40".as_ref()]));
    let mut filter = common::KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_trifuse"))
            .args(["filter", "--transport", "zenoh"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("start trifuse filter"),
    );
    let driver = peer_at(ep, &["driver".as_ref(), "8".as_ref()]);
    let r = summary(driver, "the other driver");
    // SAFETY: kill(2) of our own child: SIGINT ends the filter node cleanly.
    unsafe { libc::kill(filter.id() as i32, libc::SIGINT) };
    let status = filter.wait().expect("trifuse filter");
    let mut ferr = String::new();
    std::io::Read::read_to_string(filter.stderr.as_mut().unwrap(), &mut ferr).unwrap();
    assert!(status.success(), "filter node failed: {ferr}");
    eprintln!("{r:?}\n{ferr}");
    let (sent, got) = (r["sent"].as_u64().unwrap(), r["received"].as_u64().unwrap());
    assert!(
        got * 10 >= sent * 8,
        "{got} imu/data for {sent} imu/data_raw"
    );
    assert!(r["scored"].as_u64().unwrap() > 800, "{r:?}");
    let worst = r["max_error_deg"].as_f64().unwrap();
    assert!(worst < 1.0, "orientation error up to {worst} deg");
    assert_eq!(r["same_fields"].as_bool(), Some(true));
    assert!(ferr.contains("zenoh: connected to router"), "{ferr}");
    drop(router);
}

/// No router at start (one check, as rmw_zenoh's default): the node says so and goes on;
/// a router started later is found, the log and `/diagnostics` say so, and the data
/// flows; no frame is lost meanwhile (the port opens after the session's wait).
#[test]
#[ignore = "needs the interop venv and unshare: scripts/test.sh runs it"]
fn zenoh_router_started_late_is_found_and_reported() {
    if !common::enter_private_netns("zenoh_router_started_late_is_found_and_reported") {
        return;
    }
    let dir = common::tmp_dir("zenoh-late");
    let bag = dir.join("late.mcap");
    let ep = "tcp/127.0.0.1:7447";
    let seconds = 12.0;
    let node = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--transport",
            "zenoh",
            "--duration",
            &seconds.to_string(),
            "--record",
        ])
        .arg(&bag)
        .env("ZENOH_ROUTER_CHECK_ATTEMPTS", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run trifuse demo");
    std::thread::sleep(std::time::Duration::from_secs(3));
    let router = common::KillOnDrop(peer(&["router".as_ref(), ep.as_ref(), "30".as_ref()]));
    let sub_out = dir.join("sub.jsonl");
    let sub = peer_at(ep, &["sub".as_ref(), sub_out.as_os_str(), "9".as_ref()]);
    let out = node.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stderr}");
    let no_router = stderr.find("zenoh: no router answered").expect(&stderr);
    let connected = stderr.find("zenoh: connected to router").expect(&stderr);
    assert!(no_router < connected, "{stderr}");
    let n = frames(seconds);
    assert!(
        stdout.contains(&format!("demo: {n} frames, 0 lost")),
        "{stdout}"
    );
    let s = summary(sub, "subscriber");
    assert!(s["received"].as_u64().unwrap_or(0) > 1000, "{s:?}");
    let status = s["zenoh_status"][0].as_str().unwrap_or("");
    assert!(status.starts_with("connected to router"), "{s:?}");
    drop(router);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `script` (sh) in this namespace; fails the test with its output.
fn sh(script: &str) -> String {
    let out = Command::new("sh")
        .args(["-c", script])
        .output()
        .expect("sh");
    assert!(
        out.status.success(),
        "{script}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A second network namespace (a process holding it) joined to this one by a veth pair:
/// 10.47.0.1 here, 10.47.0.2 there, multicast routed over the link on both sides.
struct OtherHost {
    holder: Child,
}

impl OtherHost {
    fn new() -> Self {
        let holder = Command::new("unshare")
            .args(["-n", "sleep", "120"])
            .spawn()
            .expect("unshare");
        let pid = holder.id();
        // The holder has unshared once `ip netns` sees a namespace other than ours.
        for _ in 0..100 {
            let ours = std::fs::read_link("/proc/self/ns/net").ok();
            let theirs = std::fs::read_link(format!("/proc/{pid}/ns/net")).ok();
            if theirs.is_some() && theirs != ours {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        sh(&format!(
            "ip link add va type veth peer name vb netns {pid} && \
             ip addr add 10.47.0.1/24 dev va && ip link set va up && ip link set va multicast on && \
             ip route replace 224.0.0.0/4 dev va && \
             nsenter -t {pid} -n sh -c 'ip link set lo up && ip addr add 10.47.0.2/24 dev vb && \
               ip link set vb up && ip link set vb multicast on && ip route replace 224.0.0.0/4 dev vb'"
        ));
        OtherHost { holder }
    }

    /// `nsenter` into the other namespace, as a command prefix.
    fn prefix(&self) -> Vec<String> {
        vec![
            "nsenter".into(),
            "-t".into(),
            self.holder.id().to_string(),
            "-n".into(),
        ]
    }
}

impl Drop for OtherHost {
    fn drop(&mut self) {
        let _ = self.holder.kill();
        let _ = self.holder.wait();
    }
}

#[test]
#[ignore = "needs the interop venv, unshare and nsenter: scripts/test.sh runs it"]
fn zenoh_and_dds_cross_a_veth_between_two_namespaces() {
    if !common::enter_private_netns("zenoh_and_dds_cross_a_veth_between_two_namespaces") {
        return;
    }
    let dir = common::tmp_dir("zenoh-veth");
    let host = OtherHost::new();
    let prefix = host.prefix();
    let prefix: Vec<&str> = prefix.iter().map(String::as_str).collect();

    // Zenoh: the router and the subscriber here, trifuse on the other host.
    let ep = "tcp/10.47.0.1:7447";
    let router = common::KillOnDrop(peer(&["router".as_ref(), ep.as_ref(), "30".as_ref()]));
    let sub_out = dir.join("sub.jsonl");
    let sub = peer_at(ep, &["sub".as_ref(), sub_out.as_os_str(), "10".as_ref()]);
    let bag = dir.join("zenoh.mcap");
    let seconds = 5.0;
    let over = format!(r#"connect/endpoints=["{ep}"];listen/endpoints=["tcp/10.47.0.2:0"]"#);
    let out = demo(
        &prefix,
        seconds,
        &bag,
        &[("ZENOH_CONFIG_OVERRIDE", over.as_ref())],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("zenoh: connected to router"), "{stderr}");
    let s = summary(sub, "subscriber across the veth");
    assert!(s["received"].as_u64().unwrap_or(0) > 0, "{s:?}");
    eprintln!(
        "{}",
        common::check_bag_against_peer(&bag, &sub_out, Some(frames(seconds)))
    );
    drop(router);

    // DDS: trifuse's participant on the other host, a Cyclone DDS reader here.
    let dds_out = dir.join("cyclone.jsonl");
    let reader = common::start_peer("cyclone_sub.py", &[dds_out.as_os_str(), "14".as_ref()]);
    let dds_bag = dir.join("dds.mcap");
    let mut c = Command::new(prefix[0]);
    c.args(&prefix[1..])
        .arg(env!("CARGO_BIN_EXE_trifuse"))
        .args([
            "demo",
            "--transport",
            "dds",
            "--all-interfaces",
            "--duration",
            "6",
            "--record",
        ])
        .arg(&dds_bag);
    let out = c.output().expect("demo over DDS");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(reader.wait_with_output().unwrap().status.success());
    eprintln!(
        "{}",
        common::check_bag_against_peer(&dds_bag, &dds_out, Some(frames(6.0)))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A CA and certificates for `names` (CN and DNS name localhost), made with the
/// openssl CLI as README "Over Zenoh" shows.
fn pki(dir: &Path, ca: &str, names: &[&str]) {
    sh(&format!(
        "cd {d} && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
         -keyout {ca}.key -out {ca}.pem -days 2 -subj /CN={ca} \
         -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign 2>&1",
        d = dir.display()
    ));
    for n in names {
        sh(&format!(
            "cd {d} && openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
             -keyout {n}.key -out {n}.csr -subj /CN=localhost 2>&1 && \
             printf 'subjectAltName=DNS:localhost\\nbasicConstraints=CA:FALSE\\n' > {n}.ext && \
             openssl x509 -req -in {n}.csr -CA {ca}.pem -CAkey {ca}.key -CAcreateserial \
             -out {n}.pem -days 2 -extfile {n}.ext 2>&1 && openssl verify -CAfile {ca}.pem {n}.pem",
            d = dir.display()
        ));
    }
}

/// A Zenoh configuration file (json5) with `body` inside the top-level braces.
fn config(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.json5"));
    std::fs::write(&p, format!("{{\n{body}\n}}\n")).unwrap();
    p
}

fn tls(dir: &Path, ca: &str, me: &str, listen: bool) -> String {
    let d = dir.display();
    let side = if listen { "listen" } else { "connect" };
    format!(
        r#"transport: {{ link: {{ tls: {{ root_ca_certificate: "{d}/{ca}.pem", enable_mtls: true,
           {side}_private_key: "{d}/{me}.key", {side}_certificate: "{d}/{me}.pem",
           verify_name_on_connect: true }} }} }},"#
    )
}

/// The configurations of one secured link: the router's, a peer's that must get in, a
/// peer's that must be refused, and the node's (`ZENOH_SESSION_CONFIG_URI`).
struct Secured<'a> {
    what: &'a str,
    ep: &'a str,
    router: PathBuf,
    friend: PathBuf,
    stranger: PathBuf,
    node: PathBuf,
}

/// The router, both peers and the demo: the friend receives the bag's messages, the
/// stranger is refused and receives nothing.
fn refuses_the_stranger(dir: &Path, c: Secured<'_>) {
    let router = common::KillOnDrop(peer(&[
        "router".as_ref(),
        c.ep.as_ref(),
        "30".as_ref(),
        "--config".as_ref(),
        c.router.as_os_str(),
    ]));
    let sub = |name: &str, cfg: &Path| {
        let out = dir.join(format!("{}-{name}.jsonl", c.what));
        let child = peer_at(
            c.ep,
            &[
                "sub".as_ref(),
                out.as_os_str(),
                "9".as_ref(),
                "--config".as_ref(),
                cfg.as_os_str(),
            ],
        );
        (child, out)
    };
    let (friend, friend_out) = sub("friend", &c.friend);
    let (stranger, _) = sub("stranger", &c.stranger);
    let bag = dir.join(format!("{}.mcap", c.what));
    let out = demo(
        &[],
        4.0,
        &bag,
        &[("ZENOH_SESSION_CONFIG_URI", c.node.as_os_str())],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("zenoh: connected to router"),
        "{}: {stderr}",
        c.what
    );
    let f = summary(friend, "the admitted peer");
    assert!(f["received"].as_u64().unwrap_or(0) > 0, "{}: {f:?}", c.what);
    eprintln!(
        "{}",
        common::check_bag_against_peer(&bag, &friend_out, Some(frames(4.0)))
    );
    let s = summary(stranger, "the refused peer");
    assert_eq!(
        s["received"].as_u64(),
        Some(0),
        "{}: a stranger got data: {s:?}",
        c.what
    );
    assert!(
        s["refused"].as_str().is_some(),
        "{}: the stranger was not refused: {s:?}",
        c.what
    );
    drop(router);
}

/// The node's session file: a peer that connects to `ep` only, with `extra`.
fn node_config(dir: &Path, name: &str, ep: &str, extra: &str) -> PathBuf {
    config(
        dir,
        name,
        &format!(
            "mode: \"peer\", connect: {{ endpoints: [\"{ep}\"] }}, listen: {{ endpoints: [] }},\n\
             scouting: {{ multicast: {{ enabled: false }} }},\n{extra}"
        ),
    )
}

#[test]
#[ignore = "needs the interop venv, unshare and openssl: scripts/test.sh runs it"]
fn zenoh_tls_and_passwords_refuse_strangers() {
    if !common::enter_private_netns("zenoh_tls_and_passwords_refuse_strangers") {
        return;
    }
    let dir = common::tmp_dir("zenoh-tls");
    pki(&dir, "ca", &["router", "node", "friend"]);
    pki(&dir, "other_ca", &["stranger"]);
    // Mutual TLS: the router accepts certificates of `ca` only.
    let ep = "tls/localhost:7448";
    refuses_the_stranger(
        &dir,
        Secured {
            what: "tls",
            ep,
            router: config(&dir, "router", &tls(&dir, "ca", "router", true)),
            friend: config(&dir, "friend", &tls(&dir, "ca", "friend", false)),
            stranger: config(&dir, "stranger", &tls(&dir, "other_ca", "stranger", false)),
            node: node_config(&dir, "node", ep, &tls(&dir, "ca", "node", false)),
        },
    );
    // User and password: the router's dictionary knows trifuse and friend.
    std::fs::write(
        dir.join("users.txt"),
        "trifuse:s3cret\nfriend:open-sesame\n",
    )
    .unwrap();
    let auth = |user: &str, pass: &str| {
        format!(r#"transport: {{ auth: {{ usrpwd: {{ user: "{user}", password: "{pass}" }} }} }},"#)
    };
    let ep = "tcp/127.0.0.1:7449";
    refuses_the_stranger(
        &dir,
        Secured {
            what: "password",
            ep,
            router: config(
                &dir,
                "router_pw",
                &format!(
                    r#"transport: {{ auth: {{ usrpwd: {{ user: "router", password: "r", dictionary_file: "{}" }} }} }},"#,
                    dir.join("users.txt").display()
                ),
            ),
            friend: config(&dir, "friend_pw", &auth("friend", "open-sesame")),
            stranger: config(&dir, "wrong_pw", &auth("friend", "guess")),
            node: node_config(&dir, "node_pw", ep, &auth("trifuse", "s3cret")),
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The hashes the Zenoh keys carry are those of ROS 2's own type descriptions: rosidl's
/// generated `share/<pkg>/<kind>/<Type>.json` in the Jazzy and Kilted wheels.
#[test]
#[ignore = "needs the rclpy venvs: scripts/test.sh runs it"]
fn zenoh_type_hashes_are_the_distributions_own() {
    use trifuse::iface::catalogue::CATALOGUE;
    use trifuse::zenoh::mapping::hashes;
    let mut want: Vec<(String, String)> = vec![
        ("rcl_interfaces/msg/Log".into(), hashes::LOG.into()),
        (
            "rcl_interfaces/msg/ParameterEvent".into(),
            hashes::PARAMETER_EVENT.into(),
        ),
        ("std_srvs/srv/Trigger".into(), hashes::TRIGGER.into()),
        (
            "rcl_interfaces/srv/ListParameters".into(),
            hashes::LIST_PARAMETERS.into(),
        ),
        (
            "rcl_interfaces/srv/GetParameters".into(),
            hashes::GET_PARAMETERS.into(),
        ),
        (
            "rcl_interfaces/srv/GetParameterTypes".into(),
            hashes::GET_PARAMETER_TYPES.into(),
        ),
        (
            "rcl_interfaces/srv/SetParameters".into(),
            hashes::SET_PARAMETERS.into(),
        ),
        (
            "rcl_interfaces/srv/SetParametersAtomically".into(),
            hashes::SET_PARAMETERS_ATOMICALLY.into(),
        ),
        (
            "rcl_interfaces/srv/DescribeParameters".into(),
            hashes::DESCRIBE_PARAMETERS.into(),
        ),
    ];
    for t in CATALOGUE.iter().filter(|t| t.is_published(true)) {
        want.push((t.msg.type_name(), t.msg.hash().unwrap()));
    }
    let mut checked = 0;
    for var in ["TRIFUSE_RCLPY_JAZZY", "TRIFUSE_RCLPY_KILTED"] {
        let python =
            PathBuf::from(std::env::var(var).unwrap_or_else(|_| panic!("{var} is not set")));
        let share = python
            .parent()
            .and_then(Path::parent)
            .unwrap()
            .join("share");
        for (ty, hash) in &want {
            let file = share.join(format!("{ty}.json"));
            let Ok(text) = std::fs::read_to_string(&file) else {
                // tf2_msgs is not among the wheels the rclpy tests install.
                assert!(ty.starts_with("tf2_msgs/"), "{} missing", file.display());
                continue;
            };
            let v: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
            let theirs = v["type_hashes"][0]["hash_string"].as_str().unwrap();
            assert_eq!(v["type_hashes"][0]["type_name"].as_str(), Some(ty.as_str()));
            assert_eq!(theirs, hash, "{ty} in {var}");
            checked += 1;
        }
    }
    assert!(checked >= 2 * 13, "only {checked} hashes checked");
}
