//! `--ros-args` handling that ros2-client lacks: the whole rcl argument grammar (rcl
//! `arguments.c`; ROS 2 design "ROS command line arguments", Jazzy), long and short forms:
//! - `--params-file FILE`;
//! - `-p/--param [node:]name:=value` (values are YAML scalars, as in ROS: `1` int, `1.0`
//!   double, `true`, `[1, 2]`);
//! - `-r/--remap [node:]from:=to`, with `__ns`, `__node` (`__name`) and topic names;
//! - `-e/--enclave ENCLAVE` (the SROS2 enclave, `security.rs`; `ROS_SECURITY_ENCLAVE_OVERRIDE` wins);
//! - `--log-level [logger:=]level` (debug, info, warn, error, fatal);
//! - `--log-config-file FILE` (accepted; rcl hands it to the external logging library,
//!   which this node does not have);
//! - `--enable-/--disable-rosout-logs`, `--enable-/--disable-stdout-logs`,
//!   `--enable-/--disable-external-lib-logs`;
//! - `--` ends them; a second `--ros-args` continues them.
//!
//! A rule prefixed `node:` applies only to the node of that name (its name before or
//! after `__node`), as rcl applies it. Node names and namespaces are checked by the ROS 2
//! naming rules (`[A-Za-z_][A-Za-z0-9_]*`; namespaces absolute, such tokens separated by
//! single `/`). Anything else is refused with the argument and the reason.

use crate::edge::logging::Level;
use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    pub params_files: Vec<PathBuf>,
    /// `-p` assignments in order (applied after the files).
    pub params: Vec<(String, serde_yaml::Value)>,
    pub namespace: Option<String>,
    pub node_name: Option<String>,
    /// Topic remaps `from -> to`, names as written (relative or absolute).
    pub remaps: Vec<(String, String)>,
    /// `-e/--enclave`.
    pub enclave: Option<String>,
    /// `--log-level level` (the default logger's), and `logger:=level` rules.
    pub log_level: Option<Level>,
    pub logger_levels: Vec<(String, Level)>,
    pub log_config_file: Option<PathBuf>,
    /// `--enable-/--disable-*-logs`; `None`: rcl's default (enabled).
    pub rosout_logs: Option<bool>,
    pub stdout_logs: Option<bool>,
    pub external_lib_logs: Option<bool>,
}

#[derive(Debug, Error, PartialEq)]
pub enum RosArgsError {
    #[error("--ros-args: {arg:?}: {reason}")]
    Bad { arg: String, reason: String },
}

fn bad(arg: &str, reason: &str) -> RosArgsError {
    RosArgsError::Bad {
        arg: arg.into(),
        reason: reason.into(),
    }
}

/// A ROS 2 name token: `[A-Za-z_][A-Za-z0-9_]*`.
fn token_ok(t: &str) -> bool {
    let mut c = t.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

/// Why a node name or namespace breaks the ROS 2 naming rules.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum NameError {
    #[error("'{0}' is not a valid node name (letters, digits and '_', not starting with a digit)")]
    NodeName(String),
    #[error("the namespace '{0}' must be absolute (start with /)")]
    Relative(String),
    #[error("the namespace '{0}' must not end with /")]
    TrailingSlash(String),
    #[error("the namespace '{0}' has an empty token (//)")]
    EmptyToken(String),
    #[error("the namespace '{ns}' has the invalid token '{token}' (letters, digits and '_', not starting with a digit)")]
    Token { ns: String, token: String },
}

/// Checks a node name by the ROS 2 rules; the reason when it is not one.
pub fn check_node_name(n: &str) -> Result<(), NameError> {
    if token_ok(n) {
        Ok(())
    } else {
        Err(NameError::NodeName(n.into()))
    }
}

/// Checks an absolute namespace by the ROS 2 rules (`/`, or `/a/b` of valid tokens).
pub fn check_namespace(ns: &str) -> Result<(), NameError> {
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(NameError::Relative(ns.into()));
    };
    if rest.ends_with('/') {
        return Err(NameError::TrailingSlash(ns.into()));
    }
    match rest.split('/').find(|t| !token_ok(t)) {
        Some("") => Err(NameError::EmptyToken(ns.into())),
        Some(t) => Err(NameError::Token {
            ns: ns.into(),
            token: t.into(),
        }),
        None => Ok(()),
    }
}

/// `[node:]rest`: the node prefix of a targeted rule, if any (a `:` before the `:=`).
fn split_target(kv: &str) -> (Option<&str>, &str) {
    let assign = kv.find(":=").unwrap_or(kv.len());
    match kv[..assign].find(':') {
        Some(c) => (Some(&kv[..c]), &kv[c + 1..]),
        None => (None, kv),
    }
}

/// The node name the rules are matched against when no `__node` is given.
pub const DEFAULT_NODE_NAME: &str = "trifuse";

/// Parses the arguments that follow `--ros-args`, for a node named
/// [`DEFAULT_NODE_NAME`] unless `__node` says otherwise.
pub fn parse(args: &[String]) -> Result<RosArgs, RosArgsError> {
    parse_for(args, DEFAULT_NODE_NAME)
}

/// [`parse`] for a node whose default name is `node`.
pub fn parse_for(args: &[String], node: &str) -> Result<RosArgs, RosArgsError> {
    let mut out = RosArgs::default();
    let rules = read_args(args, &mut out)?;
    let node_names = apply_node_name(&rules, node, &mut out)?;
    for rule in rules {
        if rule
            .target
            .as_ref()
            .is_some_and(|t| !node_names.contains(t))
        {
            continue;
        }
        if rule.is_param {
            apply_param(&rule.text, &mut out)?;
        } else {
            apply_remap(&rule.text, &mut out)?;
        }
    }
    Ok(out)
}

/// A `-p` or `-r` rule, held back until the node's final name is known: its `node:`
/// prefix may name the node by the name `__node` gives it.
struct Rule {
    target: Option<String>,
    text: String,
    is_param: bool,
}

impl Rule {
    fn new(kv: &str, is_param: bool) -> Self {
        let (target, text) = split_target(kv);
        Rule {
            target: target.map(String::from),
            text: text.to_string(),
            is_param,
        }
    }
}

const NOT_A_ROS_ARGUMENT: &str = "not a ROS argument (expected --params-file, -p/--param, -r/--remap, -e/--enclave, --log-level, --log-config-file, --enable-/--disable-rosout-logs, --enable-/--disable-stdout-logs, --enable-/--disable-external-lib-logs or --)";

/// Reads the arguments up to `--`: those no node prefix can target go straight into
/// `out`; the `-p` and `-r` rules are returned, in order, for later.
fn read_args(args: &[String], out: &mut RosArgs) -> Result<Vec<Rule>, RosArgsError> {
    let mut rules = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |what: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| bad(a, &format!("needs {what}")))
        };
        match a.as_str() {
            "--" => break,
            "--ros-args" => {}
            "--params-file" => out.params_files.push(value("a file")?.into()),
            "-p" | "--param" => rules.push(Rule::new(&value("name:=value")?, true)),
            "-r" | "--remap" => rules.push(Rule::new(&value("from:=to")?, false)),
            "-e" | "--enclave" => out.enclave = Some(value("an enclave name")?),
            "--log-level" => read_log_level(&value("a level, or logger:=level")?, out)?,
            "--log-config-file" => out.log_config_file = Some(value("a file")?.into()),
            other => match log_switch(other, out) {
                Some((switch, on)) => *switch = Some(on),
                None => return Err(bad(other, NOT_A_ROS_ARGUMENT)),
            },
        }
    }
    Ok(rules)
}

/// `--log-level level` sets the node's level; `logger:=level` that logger's.
fn read_log_level(v: &str, out: &mut RosArgs) -> Result<(), RosArgsError> {
    let level = |l: &str| {
        Level::parse(l).ok_or_else(|| bad(v, "not a level (debug, info, warn, error, fatal)"))
    };
    match v.split_once(":=") {
        Some((logger, l)) => {
            let l = level(l)?;
            out.logger_levels.push((logger.to_string(), l));
        }
        None => out.log_level = Some(level(v)?),
    }
    Ok(())
}

/// The setting an `--enable-/--disable-*-logs` switch sets, and to what; `None` when
/// `a` is no such switch.
fn log_switch<'a>(a: &str, out: &'a mut RosArgs) -> Option<(&'a mut Option<bool>, bool)> {
    Some(match a {
        "--enable-rosout-logs" => (&mut out.rosout_logs, true),
        "--disable-rosout-logs" => (&mut out.rosout_logs, false),
        "--enable-stdout-logs" => (&mut out.stdout_logs, true),
        "--disable-stdout-logs" => (&mut out.stdout_logs, false),
        "--enable-external-lib-logs" => (&mut out.external_lib_logs, true),
        "--disable-external-lib-logs" => (&mut out.external_lib_logs, false),
        _ => return None,
    })
}

/// Applies the `__node` (`__name`) remaps first, targeted ones too, so that the other
/// targeted rules can match the new name; returns every name the node answers to.
fn apply_node_name(
    rules: &[Rule],
    node: &str,
    out: &mut RosArgs,
) -> Result<Vec<String>, RosArgsError> {
    let mut node_names = vec![node.to_string()];
    for rule in rules {
        if rule.is_param || rule.target.as_deref().is_some_and(|t| t != node) {
            continue;
        }
        if let Some(n) = rule
            .text
            .strip_prefix("__node:=")
            .or(rule.text.strip_prefix("__name:="))
        {
            check_node_name(n).map_err(|e| bad(&rule.text, &e.to_string()))?;
            out.node_name = Some(n.to_string());
            node_names.push(n.to_string());
        }
    }
    Ok(node_names)
}

/// A `-p name:=value` rule; the value is YAML, as ROS reads it (`1` int, `1.0` double).
fn apply_param(rule: &str, out: &mut RosArgs) -> Result<(), RosArgsError> {
    let (k, v) = rule
        .split_once(":=")
        .ok_or_else(|| bad(rule, "expected name:=value"))?;
    if k.is_empty() {
        return Err(bad(rule, "empty parameter name"));
    }
    let value: serde_yaml::Value =
        serde_yaml::from_str(v).map_err(|e| bad(rule, &format!("value is not YAML: {e}")))?;
    out.params.push((k.to_string(), value));
    Ok(())
}

/// A `-r from:=to` rule: the namespace, the node name (applied already by
/// [`apply_node_name`]) or a topic.
fn apply_remap(rule: &str, out: &mut RosArgs) -> Result<(), RosArgsError> {
    let (from, to) = rule
        .split_once(":=")
        .ok_or_else(|| bad(rule, "expected from:=to"))?;
    if from.is_empty() || to.is_empty() {
        return Err(bad(rule, "empty name"));
    }
    match from {
        "__ns" => {
            let ns = if to.len() > 1 {
                to.trim_end_matches('/')
            } else {
                to
            };
            check_namespace(to).map_err(|e| bad(rule, &e.to_string()))?;
            out.namespace = Some(ns.to_string());
        }
        "__node" | "__name" => {}
        _ => out.remaps.push((from.to_string(), to.to_string())),
    }
    Ok(())
}

impl RosArgs {
    /// The log configuration these arguments set (`logging`).
    pub fn log(&self) -> crate::edge::logging::LogConfig {
        let d = crate::edge::logging::LogConfig::default();
        crate::edge::logging::LogConfig {
            level: self.log_level.unwrap_or(d.level),
            stdout: self.stdout_logs.unwrap_or(d.stdout),
            rosout: self.rosout_logs.unwrap_or(d.rosout),
        }
    }

    /// Notes for the log about arguments that are accepted but have no effect yet.
    pub fn notes(&self) -> Vec<String> {
        let mut n = Vec::new();
        if let (Some(e), false) = (
            &self.enclave,
            super::security::SecurityEnv::from_env().enable,
        ) {
            n.push(format!(
                "--enclave {e}: not used, because ROS_SECURITY_ENABLE is not true"
            ));
        }
        if let Some(f) = &self.log_config_file {
            n.push(format!(
                "--log-config-file {}: accepted; this node has no external logging library to configure",
                f.display()
            ));
        }
        for (logger, l) in &self.logger_levels {
            n.push(format!(
                "--log-level {logger}:={l:?}: this node has one logger; the level applies to it only when the logger is the node's"
            ));
        }
        n
    }

    /// The topic name after remaps (see [`remap`]).
    pub fn remap(&self, name: &str, namespace: &str) -> String {
        crate::iface::names::remap(&self.remaps, name, namespace)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parses_the_usual_forms() {
        let a = parse(&s(&[
            "--params-file",
            "p.yaml",
            "-p",
            "frame_id:=imu_front",
            "-p",
            "complementary_tilt_tau_s:=3",
            "-r",
            "__ns:=/robot1",
            "-r",
            "__node:=imu_front",
            "-r",
            "imu/data:=imu/filtered",
        ]))
        .unwrap();
        assert_eq!(a.params_files, vec![PathBuf::from("p.yaml")]);
        assert_eq!(
            a.params[0],
            (
                "frame_id".to_string(),
                serde_yaml::Value::String("imu_front".into())
            )
        );
        assert_eq!(
            a.params[1].1,
            serde_yaml::from_str::<serde_yaml::Value>("3").unwrap()
        );
        assert_eq!(a.namespace.as_deref(), Some("/robot1"));
        assert_eq!(a.node_name.as_deref(), Some("imu_front"));
        assert_eq!(a.remap("imu/data", "/robot1"), "/robot1/imu/filtered");
        assert_eq!(a.remap("imu/mag", "/robot1"), "/robot1/imu/mag");
    }

    #[test]
    fn refuses_with_the_argument() {
        assert!(parse(&s(&["-p", "frame_id"]))
            .unwrap_err()
            .to_string()
            .contains("expected name:=value"));
        assert!(parse(&s(&["-r", "__ns:=robot1"]))
            .unwrap_err()
            .to_string()
            .contains("absolute"));
        for (arg, why) in [
            ("__node:=bad-name", "not a valid node name"),
            ("__node:=1st", "not a valid node name"),
            ("__ns:=/a//b", "empty token"),
            ("__ns:=/a/", "must not end"),
            ("__ns:=/a/2b", "invalid token"),
        ] {
            let e = parse(&s(&["-r", arg])).unwrap_err().to_string();
            assert!(e.contains(why), "{arg}: {e}");
        }
        assert!(parse(&s(&["--bogus"]))
            .unwrap_err()
            .to_string()
            .contains("\"--bogus\""));
        assert!(parse(&s(&["-p"])).is_err());
        assert!(parse(&s(&["--log-level", "loud"]))
            .unwrap_err()
            .to_string()
            .contains("not a level"));
    }

    /// Every argument of rcl's grammar, long and short, as launch files pass them.
    #[test]
    fn accepts_the_whole_rcl_grammar() {
        let a = parse(&s(&[
            "-r",
            "__node:=imu_front",
            "--remap",
            "__ns:=/robot1",
            "--params-file",
            "/tmp/launch_params.yaml",
            "--param",
            "frame_id:=front",
            "-p",
            "imu_front:world_frame:=ned",
            "-p",
            "other_node:frame_id:=nope",
            "-r",
            "imu_front:imu/data:=imu/filtered",
            "-r",
            "trifuse:imu/mag:=imu/field",
            "-r",
            "someone_else:imu/data_raw:=x",
            "-e",
            "/robot1/imu",
            "--enclave",
            "/robot1/imu2",
            "--log-level",
            "debug",
            "--log-level",
            "rcl:=warn",
            "--log-config-file",
            "/tmp/log.conf",
            "--disable-rosout-logs",
            "--enable-rosout-logs",
            "--disable-stdout-logs",
            "--enable-external-lib-logs",
            "--disable-external-lib-logs",
            "--",
            "--not-ours",
        ]))
        .unwrap();
        assert_eq!(a.node_name.as_deref(), Some("imu_front"));
        assert_eq!(a.namespace.as_deref(), Some("/robot1"));
        let names: Vec<&str> = a.params.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(
            names,
            ["frame_id", "world_frame"],
            "other nodes' -p are ignored"
        );
        assert_eq!(a.remap("imu/data", "/robot1"), "/robot1/imu/filtered");
        assert_eq!(a.remap("imu/mag", "/robot1"), "/robot1/imu/field");
        assert_eq!(a.remap("imu/data_raw", "/robot1"), "/robot1/imu/data_raw");
        assert_eq!(a.enclave.as_deref(), Some("/robot1/imu2"));
        assert_eq!(a.log().level, Level::Debug);
        assert!(a.log().rosout && !a.log().stdout);
        assert_eq!(a.logger_levels, [("rcl".to_string(), Level::Warn)]);
        assert_eq!(a.external_lib_logs, Some(false));
        assert!(a
            .notes()
            .iter()
            .any(|n| n.contains("enclave") && n.contains("not used")));
    }
}
