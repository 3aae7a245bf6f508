//! `--ros-args` handling that ros2-client lacks (ROS 2 design: "ROS command line
//! arguments"): `--params-file FILE`, `-p name:=value`, `-r __ns:=/ns`,
//! `-r __node:=name`, `-r from:=to` (topic remaps) and `--remap`/`--param` long forms.
//! `-p` values are YAML scalars, as in ROS (`1` int, `1.0` double, `true`, `[1, 2]`).
//! Anything else after `--ros-args` is refused with the argument and the reason.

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

/// Parses the arguments that follow `--ros-args` (up to an optional `--`).
pub fn parse(args: &[String]) -> Result<RosArgs, RosArgsError> {
    let mut out = RosArgs::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--" => break,
            "--ros-args" => {}
            "--params-file" => {
                let f = it.next().ok_or_else(|| bad(a, "needs a file"))?;
                out.params_files.push(f.into());
            }
            "-p" | "--param" => {
                let kv = it.next().ok_or_else(|| bad(a, "needs name:=value"))?;
                let (k, v) = kv
                    .split_once(":=")
                    .ok_or_else(|| bad(kv, "expected name:=value"))?;
                if k.is_empty() {
                    return Err(bad(kv, "empty parameter name"));
                }
                let value: serde_yaml::Value = serde_yaml::from_str(v)
                    .map_err(|e| bad(kv, &format!("value is not YAML: {e}")))?;
                out.params.push((k.to_string(), value));
            }
            "-r" | "--remap" => {
                let kv = it.next().ok_or_else(|| bad(a, "needs from:=to"))?;
                let (from, to) = kv
                    .split_once(":=")
                    .ok_or_else(|| bad(kv, "expected from:=to"))?;
                if from.is_empty() || to.is_empty() {
                    return Err(bad(kv, "empty name"));
                }
                match from {
                    "__ns" => {
                        if !to.starts_with('/') {
                            return Err(bad(kv, "the namespace must be absolute (start with /)"));
                        }
                        out.namespace = Some(to.trim_end_matches('/').to_string())
                            .filter(|s| !s.is_empty())
                            .or(Some("/".into()));
                    }
                    "__node" | "__name" => out.node_name = Some(to.to_string()),
                    _ => out.remaps.push((from.to_string(), to.to_string())),
                }
            }
            other => {
                return Err(bad(
                    other,
                    "not a ROS argument (expected --params-file, -p, -r)",
                ))
            }
        }
    }
    Ok(out)
}

impl RosArgs {
    /// The topic name after remaps (see [`remap`]).
    pub fn remap(&self, name: &str, namespace: &str) -> String {
        remap(&self.remaps, name, namespace)
    }
}

/// The absolute name of relative topic `name` in `namespace` after `remaps`; a remap may
/// name a topic relative to the namespace or absolute.
pub fn remap(remaps: &[(String, String)], name: &str, namespace: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    let abs = format!("{ns}/{name}");
    for (from, to) in remaps {
        let from_abs = if from.starts_with('/') {
            from.clone()
        } else {
            format!("{ns}/{from}")
        };
        if from_abs == abs {
            return if to.starts_with('/') {
                to.clone()
            } else {
                format!("{ns}/{to}")
            };
        }
    }
    abs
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
        assert!(parse(&s(&["--bogus"]))
            .unwrap_err()
            .to_string()
            .contains("\"--bogus\""));
        assert!(parse(&s(&["-p"])).is_err());
    }
}
