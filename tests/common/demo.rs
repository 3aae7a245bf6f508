//! Running trifuse itself: a demo to its end or in the background, the virtual board on
//! a pseudo-terminal, parameter files.

use std::process::Command;

/// Runs `trifuse demo ARGS --record BAG` to the end; fails the test with the demo's
/// stderr if it fails. Returns its stdout.
pub fn run_demo(args: &[&str], bag: &std::path::Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_trifuse"))
        .arg("demo")
        .args(args)
        .arg("--record")
        .arg(bag)
        .output()
        .expect("run trifuse demo");
    assert!(
        out.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `<exe> sim --pty <args>` in the background (the virtual board on a pseudo-terminal),
/// and the terminal's path, which it prints first.
pub fn start_sim_pty(exe: &std::path::Path, args: &[&str]) -> (std::process::Child, String) {
    let mut sim = Command::new(exe)
        .args(["sim", "--pty"])
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start trifuse sim --pty");
    let mut path = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(sim.stdout.take().expect("sim stdout")),
        &mut path,
    )
    .expect("the pty path");
    (sim, path.trim().to_string())
}

/// `trifuse demo` of the standstill scenario in the background, recording into `dir`.
pub fn standstill_demo(
    dir: &std::path::Path,
    seconds: u32,
    params: Option<&std::path::Path>,
) -> std::process::Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trifuse"));
    c.args([
        "demo",
        "--scenario",
        "standstill",
        "--duration",
        &seconds.to_string(),
    ]);
    if let Some(p) = params {
        c.arg("--params-file").arg(p);
    }
    c.arg("--record")
        .arg(dir.join("demo.mcap"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start trifuse demo")
}

/// Stops a background demo; returns what it wrote on stderr.
pub fn stop_demo(mut demo: std::process::Child) -> String {
    let _ = demo.kill();
    demo.wait_with_output()
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .unwrap_or_default()
}

/// config/trifuse.yaml with `edits` (whole-line substitutions), written into `dir`.
pub fn params_with(dir: &std::path::Path, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let mut yaml = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trifuse.yaml"),
    )
    .unwrap();
    for (from, to) in edits {
        assert!(
            yaml.contains(from),
            "config/trifuse.yaml has no line {from:?}"
        );
        yaml = yaml.replace(from, to);
    }
    let p = dir.join("params.yaml");
    std::fs::write(&p, yaml).unwrap();
    p
}

/// A parameter file `dir/params.yaml` for the node `trifuse`, `body` being the lines under
/// `ros__parameters:` (indented by four spaces).
pub fn write_params(dir: &std::path::Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("params.yaml");
    std::fs::write(&p, format!("trifuse:\n  ros__parameters:\n{body}")).unwrap();
    p
}
