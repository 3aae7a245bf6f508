//! SROS2 (DDS Security) against real secured peers, each test in its own private network
//! namespace: Fast DDS C++ peers (Debian's libfastrtps 2.9, built with its security
//! plugins) with their own enclaves of a keystore made by `trifuse security`, an
//! unsecured Cyclone DDS peer, and a capture of every packet on the namespace's loopback.
//! PyPI's rclpy wheels carry a Fast DDS without the security plugins, and the Cyclone DDS
//! wheel none either, so neither can be a secured peer (docs/security.md).
#![cfg(feature = "security")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn trifuse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trifuse"))
}

fn ok(c: &mut Command) -> String {
    let out = c.output().expect("run");
    assert!(
        out.status.success(),
        "{c:?} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A keystore with the node's enclave (permissions from config/trifuse_policy.xml) and
/// one enclave per peer, each with the policy given (sros2's allow-all without one).
fn keystore(dir: &Path, peers: &[(&str, Option<&str>)]) -> PathBuf {
    let ks = dir.join("keystore");
    ok(trifuse().args(["security", "create-keystore"]).arg(&ks));
    ok(trifuse()
        .args(["security", "create-enclave"])
        .arg(&ks)
        .arg("/trifuse"));
    let policy = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trifuse_policy.xml");
    ok(trifuse()
        .args(["security", "create-permission"])
        .arg(&ks)
        .arg("/trifuse")
        .arg(&policy));
    for (name, policy) in peers {
        ok(trifuse()
            .args(["security", "create-enclave"])
            .arg(&ks)
            .arg(name));
        if let Some(p) = policy {
            let f = dir.join(format!("{}.policy.xml", name.trim_start_matches('/')));
            std::fs::write(&f, p).unwrap();
            ok(trifuse()
                .args(["security", "create-permission"])
                .arg(&ks)
                .arg(name)
                .arg(&f));
        }
    }
    ks
}

/// The environment of a secured process in enclave `enclave`.
fn secured(c: &mut Command, ks: &Path, enclave: &str) {
    c.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", ks)
        .env("ROS_SECURITY_ENCLAVE_OVERRIDE", enclave);
}

/// Every packet on the namespace's loopback (an AF_PACKET socket, both directions)
/// until `stop`: (packets, RTPS packets, packets holding `marker`).
fn capture(
    stop: Arc<AtomicBool>,
    marker: &'static [u8],
) -> std::thread::JoinHandle<(usize, usize, usize)> {
    // SAFETY: plain socket calls on a descriptor this thread owns; the buffer outlives
    // every recv into it.
    let fd = unsafe {
        libc::socket(
            libc::AF_PACKET,
            libc::SOCK_RAW,
            i32::from((libc::ETH_P_ALL as u16).to_be()),
        )
    };
    assert!(
        fd >= 0,
        "AF_PACKET socket: {}",
        std::io::Error::last_os_error()
    );
    let tv = libc::timeval {
        tv_sec: 0,
        tv_usec: 200_000,
    };
    // SAFETY: as above; tv is a valid timeval for SO_RCVTIMEO.
    unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RCVTIMEO,
            std::ptr::addr_of!(tv).cast(),
            std::mem::size_of::<libc::timeval>() as u32,
        );
    }
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 65_536];
        let (mut n, mut rtps, mut hit) = (0, 0, 0);
        while !stop.load(Ordering::Relaxed) {
            // SAFETY: buf is valid for buf.len() bytes.
            let r = unsafe { libc::recv(fd, buf.as_mut_ptr().cast(), buf.len(), 0) };
            if r <= 0 {
                continue;
            }
            let p = &buf[..r as usize];
            n += 1;
            rtps += usize::from(p.windows(4).any(|w| w == b"RTPS"));
            hit += usize::from(p.windows(marker.len()).any(|w| w == marker));
        }
        // SAFETY: closing the descriptor opened above, once.
        unsafe { libc::close(fd) };
        (n, rtps, hit)
    })
}

/// The messages per topic of a peer's JSON lines.
fn topics_of(out: &Path) -> std::collections::BTreeMap<String, usize> {
    let mut m = std::collections::BTreeMap::new();
    for l in std::fs::read_to_string(out).unwrap_or_default().lines() {
        let v: serde_yaml::Value = serde_yaml::from_str(l).expect("a JSON line");
        *m.entry(v["topic"].as_str().unwrap().to_string())
            .or_default() += 1;
    }
    m
}

const MARKER: &[u8] = b"sros2_marker_frame";

/// A limited peer's policy: the node's raw topics, not imu/data.
const LIMITED: &str = r#"<policy version="0.2.0"><enclaves><enclave path="/limited"><profiles>
<profile ns="/" node="limited"><topics subscribe="ALLOW"><topic>imu/data_raw</topic>
<topic>imu/mag</topic><topic>imu/temperature</topic></topics></profile>
</profiles></enclave></enclaves></policy>"#;

/// One secured run of the demo with four peers and a capture:
/// - a secured Fast DDS subscriber (its own enclave) receives every topic, each message
///   equal to the bag's field for field, and a secured Fast DDS client calls `~/reset`;
/// - a secured peer whose permissions lack imu/data is not matched on it (its other
///   topics arrive);
/// - an unsecured Cyclone DDS peer discovers nothing and receives nothing, nor does a
///   secured peer whose certificate another CA signed (not authenticated);
/// - no packet on the loopback holds the frame_id in plaintext, while an unsecured run
///   in the same namespace shows it (the capture's control).
#[test]
#[ignore = "needs libfastrtps-dev, the interop venv and unshare: scripts/test.sh runs it"]
fn secured_peers_receive_and_call_and_others_get_nothing() {
    use std::io::BufRead;
    if !common::enter_private_netns("secured_peers_receive_and_call_and_others_get_nothing") {
        return;
    }
    let dir = common::tmp_dir("sros2");
    let ks = keystore(&dir, &[("/peer", None), ("/limited", Some(LIMITED))]);
    // A second keystore: its CA is not the node's.
    let other_dir = dir.join("other");
    std::fs::create_dir_all(&other_dir).unwrap();
    let other_ks = keystore(&other_dir, &[("/peer", None)]);
    let sub_exe = common::build_fast_dds_peer("fastdds_sub", &dir);
    let trigger_exe = common::build_fast_dds_peer("fastdds_trigger", &dir);
    let start_sub = |ks: &Path, enclave: &str, out: &Path| {
        let mut c = Command::new(&sub_exe);
        c.arg(out)
            .arg("24")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        secured(&mut c, ks, enclave);
        let mut child = c.spawn().expect("start the Fast DDS peer");
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        // Fast DDS logs on stdout too (its access control's refusals, for one).
        let ready = lines.by_ref().map_while(Result::ok).any(|l| l == "ready");
        assert!(ready, "the Fast DDS peer in {enclave} did not start");
        (child, lines)
    };
    let (peer_out, limited_out, cyclone_out) = (
        dir.join("peer.jsonl"),
        dir.join("limited.jsonl"),
        dir.join("cyclone.jsonl"),
    );
    let other_out = dir.join("other.jsonl");
    let (peer, peer_lines) = start_sub(&ks, "/peer", &peer_out);
    let (limited, _limited_lines) = start_sub(&ks, "/limited", &limited_out);
    let (stranger, _stranger_lines) = start_sub(&other_ks, "/peer", &other_out);
    let cyclone = common::start_peer("cyclone_sub.py", &[cyclone_out.as_os_str(), "22".as_ref()]);
    let stop = Arc::new(AtomicBool::new(false));
    let cap = capture(stop.clone(), MARKER);
    let bag = dir.join("demo.mcap");
    let mut demo = trifuse();
    demo.args(["demo", "--duration", "18", "--record"])
        .arg(&bag)
        .args([
            "--ros-args",
            "-p",
            "frame_id:=sros2_marker_frame",
            "--enclave",
            "/trifuse",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    secured(&mut demo, &ks, "/trifuse");
    // The override names the enclave; rcl's order says it wins over --enclave.
    demo.env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE");
    let demo = demo.spawn().expect("start the secured demo");
    std::thread::sleep(std::time::Duration::from_secs(3));
    let mut call = Command::new(&trigger_exe);
    call.args(["/trifuse/reset", "14"]);
    secured(&mut call, &ks, "/peer");
    let reply = ok(&mut call);
    let demo = demo.wait_with_output().unwrap();
    let demo_err = String::from_utf8_lossy(&demo.stderr);
    assert!(demo.status.success(), "secured demo failed: {demo_err}");
    assert!(
        demo_err.contains("security: enclave /trifuse") && demo_err.contains("Enforce"),
        "the log names the enclave: {demo_err}"
    );
    stop.store(true, Ordering::Relaxed);
    let (packets, rtps, hits) = cap.join().unwrap();
    for mut p in [peer, limited, stranger] {
        assert!(p.wait().unwrap().success());
    }
    let peer_report = peer_lines
        .map_while(Result::ok)
        .find(|l| l.starts_with("received"))
        .unwrap_or_default();
    let cyclone = cyclone.wait_with_output().unwrap();
    assert!(cyclone.status.success());

    // The secured peer: everything, equal to the bag (which holds what the pipeline made,
    // as rosbag2 records decrypted data); the call answered. (No `replay --verify` here:
    // a `~/reset` call is not recorded, README "Services".)
    let report = common::check_bag_against_peer(&bag, &peer_out, None);
    let got = topics_of(&peer_out);
    assert!(got.get("imu/data").copied().unwrap_or(0) > 3000, "{got:?}");
    assert!(
        reply.contains("\"success\": true") && reply.contains("filter restarted"),
        "~/reset under SROS2: {reply}"
    );
    // The limited peer: its topics, never imu/data.
    let lim = topics_of(&limited_out);
    assert!(
        lim.get("imu/data_raw").copied().unwrap_or(0) > 3000,
        "{lim:?}"
    );
    assert!(
        !lim.contains_key("imu/data"),
        "imu/data reached a peer without the permission: {lim:?}"
    );
    // The unsecured peer, and the secured one of another CA: nothing at all.
    let cy = topics_of(&cyclone_out);
    assert!(cy.is_empty(), "an unsecured peer received {cy:?}");
    let st = topics_of(&other_out);
    assert!(st.is_empty(), "a peer of another CA received {st:?}");
    // No plaintext of the frame_id on the wire.
    assert!(
        packets > 1000 && rtps > 1000,
        "the capture saw {packets} packets, {rtps} RTPS"
    );
    assert_eq!(hits, 0, "{hits} packets carried the frame_id in plaintext");

    // The control: unsecured, with a reader matched (a writer sends nothing without
    // one), the same capture finds the marker.
    let control_sub = common::start_peer(
        "cyclone_sub.py",
        &[dir.join("control.jsonl").as_os_str(), "6".as_ref()],
    );
    let stop = Arc::new(AtomicBool::new(false));
    let cap = capture(stop.clone(), MARKER);
    let control = dir.join("control.mcap");
    ok(trifuse()
        .args(["demo", "--duration", "3", "--record"])
        .arg(&control)
        .args(["--ros-args", "-p", "frame_id:=sros2_marker_frame"]));
    stop.store(true, Ordering::Relaxed);
    let (_, _, control_hits) = cap.join().unwrap();
    assert!(control_sub.wait_with_output().unwrap().status.success());
    assert!(
        control_hits > 100,
        "the control run showed the marker {control_hits} times"
    );
    eprintln!(
        "{peer_report}: {report}; limited {lim:?}; cyclone {cy:?}; other CA {st:?}; capture {packets} packets ({rtps} RTPS), marker 0 (control {control_hits}); {reply}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A peer whose permissions grant get_parameters but not set_parameters: its access
/// control refuses the request writer, the set never reaches the node, and the value
/// read back is unchanged; an allowed peer's set goes through.
#[test]
#[ignore = "needs libfastrtps-dev and unshare: scripts/test.sh runs it"]
fn a_peer_without_the_set_permission_is_refused() {
    if !common::enter_private_netns("a_peer_without_the_set_permission_is_refused") {
        return;
    }
    let dir = common::tmp_dir("sros2-params");
    let readonly = r#"<policy version="0.2.0"><enclaves><enclave path="/reader"><profiles>
<profile ns="/" node="reader"><services request="ALLOW"><service>/trifuse/get_parameters</service>
</services></profile></profiles></enclave></enclaves></policy>"#;
    let ks = keystore(&dir, &[("/reader", Some(readonly)), ("/admin", None)]);
    let exe = common::build_fast_dds_peer("fastdds_params", &dir);
    let mut demo = trifuse();
    // An upper bound: the demo is stopped (SIGINT) when both clients are done.
    demo.args(["demo", "--duration", "120", "--record"])
        .arg(dir.join("demo.mcap"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    secured(&mut demo, &ks, "/trifuse");
    let demo = demo.spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_secs(2));
    let run = |enclave: &str| {
        let mut c = Command::new(&exe);
        // 12 s per call: a new secured participant's handshakes take seconds on a
        // loaded 2-core machine (the client resends every second).
        c.args(["/trifuse", "12"]);
        secured(&mut c, &ks, enclave);
        let out = c.output().unwrap();
        (
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (reader, reader_err) = run("/reader");
    let (admin, _) = run("/admin");
    // SAFETY: signalling our own child by its pid.
    unsafe { libc::kill(demo.id() as i32, libc::SIGINT) };
    let demo = demo.wait_with_output().unwrap();
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    // The calls' JSON lines (Fast DDS logs its refusals on stdout too).
    let lines: Vec<&str> = reader.lines().filter(|l| l.starts_with('{')).collect();
    assert_eq!(lines.len(), 4, "{reader}");
    assert!(
        lines[0].contains("\"get\"") && lines[0].contains("imu_link"),
        "{reader}"
    );
    assert!(lines[1].contains("no reply"), "set went through: {reader}");
    assert!(
        lines[3].contains("imu_link") && !lines[3].contains("fast_imu"),
        "{reader}"
    );
    assert!(
        reader_err.contains("refused: /trifuse/set_parameters"),
        "{reader_err}"
    );
    assert!(
        reader.contains("rq/trifuse/set_parametersRequest topic not found in allow rule"),
        "the access control's reason: {reader}"
    );
    // With the permission, the same client sets it.
    assert!(
        admin.lines().last().unwrap_or("").contains("fast_imu"),
        "{admin}"
    );
    eprintln!("reader: {lines:?}; admin: {admin}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Enforce with a broken enclave refuses to start and names the file and the reason;
/// Permissive warns, runs unsecured, and `/diagnostics`' security status says so.
#[test]
#[ignore = "needs unshare: scripts/test.sh runs it"]
fn enforce_refuses_a_broken_keystore_and_permissive_warns() {
    if !common::enter_private_netns("enforce_refuses_a_broken_keystore_and_permissive_warns") {
        return;
    }
    let dir = common::tmp_dir("sros2-broken");
    let ks = keystore(&dir, &[]);
    std::fs::write(ks.join("enclaves/trifuse/cert.pem"), "not a certificate").unwrap();
    let run = |strategy: &str| {
        let mut c = trifuse();
        c.args(["demo", "--duration", "3", "--record"])
            .arg(dir.join(format!("{strategy}.mcap")));
        secured(&mut c, &ks, "/trifuse");
        c.env("ROS_SECURITY_STRATEGY", strategy);
        c.output().unwrap()
    };
    let enforce = run("Enforce");
    let err = String::from_utf8_lossy(&enforce.stderr);
    assert!(
        !enforce.status.success(),
        "Enforce started with a broken enclave"
    );
    assert!(
        err.contains("enclaves/trifuse/cert.pem") && err.contains("not a PEM certificate"),
        "{err}"
    );
    // A missing enclave, named.
    let mut c = trifuse();
    c.args(["demo", "--duration", "1", "--record"])
        .arg(dir.join("m.mcap"));
    secured(&mut c, &ks, "/nobody");
    let missing = c.output().unwrap();
    let merr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && merr.contains("enclave '/nobody'"),
        "{merr}"
    );
    let permissive = run("Permissive");
    let perr = String::from_utf8_lossy(&permissive.stderr);
    assert!(permissive.status.success(), "{perr}");
    assert!(
        perr.contains("running UNSECURED") && perr.contains("cert.pem"),
        "{perr}"
    );
    eprintln!("Enforce: {}", err.lines().last().unwrap_or(""));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The keystore `trifuse security` makes is what sros2 makes, checked with the openssl
/// CLI: the certificates chain to the identity CA, the governance and permissions verify
/// against the permissions CA as S/MIME, the layout and links are sros2's.
#[test]
fn the_keystore_verifies_with_the_openssl_cli() {
    let dir = common::tmp_dir("sros2-openssl");
    let ks = keystore(&dir, &[("/robot/imu", None)]);
    let openssl = |args: &[&str]| {
        let out = Command::new("openssl")
            .args(args)
            .current_dir(&ks)
            .output()
            .expect("openssl (scripts/test.sh installs it)");
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
    };
    for e in ["trifuse", "robot/imu"] {
        let cert = format!("enclaves/{e}/cert.pem");
        assert!(
            openssl(&["verify", "-CAfile", "public/identity_ca.cert.pem", &cert]).contains(": OK")
        );
        let subject = openssl(&["x509", "-in", &cert, "-noout", "-subject"]);
        assert!(subject.contains(&format!("CN = /{e}")), "{subject}");
        let perms = format!("enclaves/{e}/permissions.p7s");
        let v = openssl(&[
            "smime",
            "-verify",
            "-in",
            &perms,
            "-CAfile",
            "public/permissions_ca.cert.pem",
        ]);
        assert!(
            v.contains("Verification successful") && v.contains("<grant name=\"/"),
            "{v}"
        );
        // The enclave's own copies are links into the keystore, as sros2 makes them.
        for f in [
            "identity_ca.cert.pem",
            "permissions_ca.cert.pem",
            "governance.p7s",
        ] {
            let p = ks.join("enclaves").join(e).join(f);
            assert!(
                p.symlink_metadata().unwrap().file_type().is_symlink(),
                "{}",
                p.display()
            );
            assert!(p.is_file(), "{} resolves", p.display());
        }
    }
    let g = openssl(&[
        "smime",
        "-verify",
        "-in",
        "enclaves/governance.p7s",
        "-CAfile",
        "public/permissions_ca.cert.pem",
    ]);
    assert!(
        g.contains("Verification successful") && g.contains("<metadata_protection_kind>ENCRYPT")
    );
    let ca = openssl(&["x509", "-in", "public/ca.cert.pem", "-noout", "-text"]);
    assert!(
        ca.contains("prime256v1") && ca.contains("CA:TRUE, pathlen:1"),
        "{ca}"
    );
    let key = openssl(&["pkey", "-in", "enclaves/trifuse/key.pem", "-noout", "-text"]);
    assert!(key.contains("prime256v1"), "{key}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A secured Cyclone DDS 0.10.2 C peer (Debian's, the Cyclone of rmw_cyclonedds on
/// Jazzy) in its own enclave, configured as rmw_cyclonedds configures an enclave. It does
/// NOT interoperate: it asks for the key agreement `ECDH+prime256v1-CEUM` with the C
/// string's NUL included, and RustDDS 0.15.1 compares the name exactly and refuses the
/// handshake (docs/security.md). This test records that state: the refusal in the
/// node's log and nothing received. If RustDDS learns to accept the name, data arrives
/// and this test fails: then make it the interop test it should be.
#[test]
#[ignore = "needs cyclonedds-dev, cyclonedds-tools and unshare: scripts/test.sh runs it"]
fn a_secured_cyclone_peer_is_refused_at_the_handshake() {
    use std::io::BufRead;
    if !common::enter_private_netns("a_secured_cyclone_peer_is_refused_at_the_handshake") {
        return;
    }
    let dir = common::tmp_dir("sros2-cyclone");
    let ks = keystore(&dir, &[("/cyclone", None)]);
    // The peer: its type descriptor by Cyclone's idlc, then the C program.
    let peers = common::peers_dir();
    std::fs::copy(peers.join("cyclone_imu.idl"), dir.join("cyclone_imu.idl")).unwrap();
    ok(Command::new("idlc")
        .args(["-l", "c", "cyclone_imu.idl"])
        .current_dir(&dir));
    let exe = dir.join("cyclone_sec_sub");
    ok(Command::new("cc")
        .arg(peers.join("cyclone_sec_sub.c"))
        .arg(dir.join("cyclone_imu.c"))
        .arg("-I")
        .arg(&dir)
        .args(["-lddsc", "-o"])
        .arg(&exe));
    let e = ks.join("enclaves/cyclone");
    let f = |n: &str| format!("file:{}", e.join(n).display());
    let config = format!(
        "<CycloneDDS><Domain id=\"any\"><Security><Authentication><IdentityCertificate>{}</IdentityCertificate><IdentityCA>{}</IdentityCA><PrivateKey>{}</PrivateKey></Authentication><AccessControl><PermissionsCA>{}</PermissionsCA><Governance>{}</Governance><Permissions>{}</Permissions></AccessControl></Security></Domain></CycloneDDS>",
        f("cert.pem"),
        f("identity_ca.cert.pem"),
        f("key.pem"),
        f("permissions_ca.cert.pem"),
        f("governance.p7s"),
        f("permissions.p7s")
    );
    std::fs::write(dir.join("cyclone.xml"), config).unwrap();
    let out = dir.join("cyclone.jsonl");
    let mut peer = Command::new(&exe)
        .arg(&out)
        .arg("12")
        .env(
            "CYCLONEDDS_URI",
            format!("file://{}", dir.join("cyclone.xml").display()),
        )
        // Debian keeps the security plugins beside the library, off the loader's path.
        .env(
            "LD_LIBRARY_PATH",
            "/usr/lib/x86_64-linux-gnu/libddsc0debian",
        )
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the Cyclone peer");
    let mut lines = std::io::BufReader::new(peer.stdout.take().unwrap()).lines();
    let ready = lines.by_ref().map_while(Result::ok).any(|l| l == "ready");
    assert!(
        ready,
        "the secured Cyclone participant did not start (plugins not found?)"
    );
    let mut demo = trifuse();
    demo.args(["demo", "--duration", "8", "--record"])
        .arg(dir.join("demo.mcap"))
        .env("RUST_LOG", "rustdds=error");
    secured(&mut demo, &ks, "/trifuse");
    let d = demo.output().unwrap();
    let log = String::from_utf8_lossy(&d.stderr);
    assert!(d.status.success(), "{log}");
    assert!(peer.wait().unwrap().success());
    let got = topics_of(&out);
    assert!(
        log.contains("Unexpected c_kagree_algo in handshake request: b\"ECDH+prime256v1-CEUM\\0\""),
        "the refusal changed: {}",
        log.lines()
            .filter(|l| l.contains("ERROR"))
            .take(5)
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        got.is_empty(),
        "the Cyclone peer received {got:?}: RustDDS interoperates now"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
