//! ROS 2 parameter services (rcl_interfaces: list, get, get types, set, set atomically,
//! describe) answered from our declared table (`params::specs`): descriptions, ranges
//! and the same validation as at start-up. ros2-client's own parameter services are off
//! because their descriptors carry no description or range.
//!
//! Which parameters may change while running: the table says (`params::Spec::runtime`:
//! those that only shape the published messages). Every other parameter is `read_only` in
//! its descriptor and a set is refused with that reason: they configure the serial port,
//! the pipeline or the filter, which are built once at start-up.
//!
//! The message types follow rcl_interfaces (jazzy) field for field; the handler is pure.

use crate::core::device::{Outcome, RequestId};
use crate::core::wire::DeviceConfig;
use crate::params::{specs, Kind, Params, Spec, Value};
use serde::{Deserialize, Serialize};

/// rcl_interfaces/ParameterType constants.
pub mod ptype {
    pub const NOT_SET: u8 = 0;
    pub const BOOL: u8 = 1;
    pub const INTEGER: u8 = 2;
    pub const DOUBLE: u8 = 3;
    pub const STRING: u8 = 4;
    pub const INTEGER_ARRAY: u8 = 7;
    pub const DOUBLE_ARRAY: u8 = 8;
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ParameterValue {
    pub r#type: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}

/// rcl_interfaces/ParameterEvent: what an accepted set changed, as every rclcpp/rclpy
/// node publishes it on `/parameter_events` (`ros2 param` and parameter caches listen).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ParameterEvent {
    pub stamp: crate::iface::msgs::Time,
    /// The node's fully qualified name.
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}

impl ros2_client::Message for ParameterEvent {}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct SetParametersResult {
    pub successful: bool,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct FloatingPointRange {
    pub from_value: f64,
    pub to_value: f64,
    pub step: f64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct IntegerRange {
    pub from_value: i64,
    pub to_value: i64,
    pub step: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ParameterDescriptor {
    pub name: String,
    pub r#type: u8,
    pub description: String,
    pub additional_constraints: String,
    pub read_only: bool,
    pub dynamic_typing: bool,
    /// At most one element (`FloatingPointRange[<=1]`).
    pub floating_point_range: Vec<FloatingPointRange>,
    pub integer_range: Vec<IntegerRange>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ListParametersResult {
    pub names: Vec<String>,
    pub prefixes: Vec<String>,
}

macro_rules! srv {
    ($req:ident { $($rf:ident: $rt:ty),* }, $resp:ident { $($pf:ident: $pt:ty),* }) => {
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
        pub struct $req { $(pub $rf: $rt),* }
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
        pub struct $resp { $(pub $pf: $pt),* }
        impl ros2_client::Message for $req {}
        impl ros2_client::Message for $resp {}
    };
}
srv!(ListParametersRequest { prefixes: Vec<String>, depth: u64 },
     ListParametersResponse { result: ListParametersResult });
srv!(GetParametersRequest { names: Vec<String> },
     GetParametersResponse { values: Vec<ParameterValue> });
srv!(GetParameterTypesRequest { names: Vec<String> },
     GetParameterTypesResponse { types: Vec<u8> });
srv!(SetParametersRequest { parameters: Vec<Parameter> },
     SetParametersResponse { results: Vec<SetParametersResult> });
srv!(SetParametersAtomicallyRequest { parameters: Vec<Parameter> },
     SetParametersAtomicallyResponse { result: SetParametersResult });
srv!(DescribeParametersRequest { names: Vec<String> },
     DescribeParametersResponse { descriptors: Vec<ParameterDescriptor> });

fn spec_type(k: &Kind) -> u8 {
    match k {
        Kind::Bool => ptype::BOOL,
        Kind::Int { .. } => ptype::INTEGER,
        Kind::Double { .. } => ptype::DOUBLE,
        Kind::Str { .. } => ptype::STRING,
        Kind::DoubleArray { .. } => ptype::DOUBLE_ARRAY,
    }
}

/// Our value as a ROS ParameterValue.
pub fn to_ros(v: &Value) -> ParameterValue {
    let mut p = ParameterValue::default();
    match v {
        Value::Bool(b) => (p.r#type, p.bool_value) = (ptype::BOOL, *b),
        Value::Int(i) => (p.r#type, p.integer_value) = (ptype::INTEGER, *i),
        Value::Double(d) => (p.r#type, p.double_value) = (ptype::DOUBLE, *d),
        Value::Str(s) => (p.r#type, p.string_value) = (ptype::STRING, s.clone()),
        Value::DoubleArray(a) => {
            (p.r#type, p.double_array_value) = (ptype::DOUBLE_ARRAY, a.clone())
        }
    }
    p
}

/// Why a remote set is refused (the `reason` of its SetParametersResult).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("no value (type NOT_SET)")]
    NotSet,
    #[error("parameter type {0} is not used by this node")]
    Type(u8),
    #[error("unknown parameter '{0}'")]
    Unknown(String),
    #[error(
        "'{0}' is read-only while running: set it in the parameter file or with -p and restart"
    )]
    ReadOnly(String),
    #[error("'{name}': {reason}")]
    Value { name: String, reason: Box<Refusal> },
    #[error(transparent)]
    Invalid(#[from] crate::params::ValueError),
}

/// A ROS ParameterValue as ours (types we declare; the table then checks it).
pub fn from_ros(p: &ParameterValue) -> Result<Value, Refusal> {
    Ok(match p.r#type {
        ptype::BOOL => Value::Bool(p.bool_value),
        ptype::INTEGER => Value::Int(p.integer_value),
        ptype::DOUBLE => Value::Double(p.double_value),
        ptype::STRING => Value::Str(p.string_value.clone()),
        ptype::DOUBLE_ARRAY => Value::DoubleArray(p.double_array_value.clone()),
        // `ros2 param set x "[1, 2, 3]"` sends integers.
        ptype::INTEGER_ARRAY => {
            Value::DoubleArray(p.integer_array_value.iter().map(|i| *i as f64).collect())
        }
        ptype::NOT_SET => return Err(Refusal::NotSet),
        t => return Err(Refusal::Type(t)),
    })
}

fn describe(s: &Spec) -> ParameterDescriptor {
    let mut d = ParameterDescriptor {
        name: s.name.into(),
        r#type: spec_type(&s.kind),
        description: s.description.into(),
        read_only: !s.runtime,
        ..ParameterDescriptor::default()
    };
    match &s.kind {
        Kind::Double { min, max } => d.floating_point_range.push(FloatingPointRange {
            from_value: *min,
            to_value: *max,
            step: 0.0,
        }),
        Kind::Int { min, max, allowed } => {
            d.integer_range.push(IntegerRange {
                from_value: *min,
                to_value: *max,
                step: 0,
            });
            if !allowed.is_empty() {
                d.additional_constraints = format!("one of {allowed:?}");
            }
        }
        Kind::Str { allowed } if !allowed.is_empty() => {
            d.additional_constraints = format!("one of {allowed:?}");
        }
        Kind::DoubleArray { lens, min, max } => {
            d.additional_constraints =
                format!("length one of {lens:?}; each element within [{min}, {max}]");
        }
        _ => {}
    }
    if d.read_only {
        d.additional_constraints = [
            d.additional_constraints.as_str(),
            "read-only while running: set it in the parameter file or with -p",
        ]
        .iter()
        .filter(|s| !s.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join("; ");
    }
    d
}

/// Parameter names match a prefix if equal to it or below it (`prefix.`), as rclcpp.
pub fn list(req: &ListParametersRequest) -> ListParametersResponse {
    let names = specs()
        .into_iter()
        .map(|s| s.name.to_string())
        .filter(|n| {
            req.prefixes.is_empty()
                || req
                    .prefixes
                    .iter()
                    .any(|p| n == p || n.starts_with(&format!("{p}.")))
        })
        .collect();
    ListParametersResponse {
        result: ListParametersResult {
            names,
            prefixes: Vec::new(),
        },
    }
}

/// Unknown names get a NOT_SET value (rclcpp answers the same).
pub fn get(params: &Params, req: &GetParametersRequest) -> GetParametersResponse {
    GetParametersResponse {
        values: req
            .names
            .iter()
            .map(|n| params.get(n).map(to_ros).unwrap_or_default())
            .collect(),
    }
}

pub fn get_types(params: &Params, req: &GetParameterTypesRequest) -> GetParameterTypesResponse {
    GetParameterTypesResponse {
        types: req
            .names
            .iter()
            .map(|n| params.get(n).map_or(ptype::NOT_SET, |v| to_ros(v).r#type))
            .collect(),
    }
}

pub fn describe_many(req: &DescribeParametersRequest) -> DescribeParametersResponse {
    let all = specs();
    DescribeParametersResponse {
        descriptors: req
            .names
            .iter()
            .map(|n| {
                all.iter()
                    .find(|s| s.name == n)
                    .map(describe)
                    .unwrap_or_else(|| ParameterDescriptor {
                        name: n.clone(),
                        description: "unknown parameter".into(),
                        read_only: true,
                        ..Default::default()
                    })
            })
            .collect(),
    }
}

/// Validates one remote set against the table and the run-time rule, without applying it.
fn check_one(params: &Params, p: &Parameter) -> Result<Value, Refusal> {
    let Some(spec) = specs().into_iter().find(|s| s.name == p.name) else {
        return Err(Refusal::Unknown(p.name.clone()));
    };
    if !spec.runtime {
        return Err(Refusal::ReadOnly(p.name.clone()));
    }
    let named = |e: Refusal| Refusal::Value {
        name: p.name.clone(),
        reason: Box::new(e),
    };
    let v = from_ros(&p.value).map_err(named)?;
    let mut trial = params.clone();
    trial.set(&p.name, &v).map_err(|e| named(e.into()))?;
    Ok(v)
}

/// Each parameter on its own; returns the names that changed.
pub fn set(
    params: &mut Params,
    req: &SetParametersRequest,
) -> (SetParametersResponse, Vec<String>) {
    let mut changed = Vec::new();
    let results = req
        .parameters
        .iter()
        .map(|p| match check_one(params, p) {
            Ok(v) => {
                // Checked above, so this cannot fail.
                let _ = params.set(&p.name, &v);
                changed.push(p.name.clone());
                SetParametersResult {
                    successful: true,
                    reason: String::new(),
                }
            }
            Err(e) => SetParametersResult {
                successful: false,
                reason: e.to_string(),
            },
        })
        .collect();
    (SetParametersResponse { results }, changed)
}

/// All or nothing.
pub fn set_atomically(
    params: &mut Params,
    req: &SetParametersAtomicallyRequest,
) -> (SetParametersAtomicallyResponse, Vec<String>) {
    let mut trial = params.clone();
    for p in &req.parameters {
        match check_one(&trial, p) {
            Ok(v) => {
                let _ = trial.set(&p.name, &v);
            }
            Err(e) => {
                return (
                    SetParametersAtomicallyResponse {
                        result: SetParametersResult {
                            successful: false,
                            reason: e.to_string(),
                        },
                    },
                    Vec::new(),
                )
            }
        }
    }
    *params = trial;
    (
        SetParametersAtomicallyResponse {
            result: SetParametersResult {
                successful: true,
                reason: String::new(),
            },
        },
        req.parameters.iter().map(|p| p.name.clone()).collect(),
    )
}

/// A request to any of the six parameter services.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamCall {
    List(ListParametersRequest),
    Get(GetParametersRequest),
    GetTypes(GetParameterTypesRequest),
    Describe(DescribeParametersRequest),
    Set(SetParametersRequest),
    SetAtomically(SetParametersAtomicallyRequest),
}

/// The answer to a [`ParamCall`], of the same service.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamAnswer {
    List(ListParametersResponse),
    Get(GetParametersResponse),
    GetTypes(GetParameterTypesResponse),
    Describe(DescribeParametersResponse),
    Set(SetParametersResponse),
    SetAtomically(SetParametersAtomicallyResponse),
}

/// A set waiting for the board's answer (a device parameter on a v2 board).
struct Pending<Id> {
    request: RequestId,
    id: Id,
    answer: ParamAnswer,
    /// The parameters as they will be once the board said yes, and the names changed.
    trial: Params,
    changed: Vec<String>,
}

/// The parameter services' logic, whatever carries the requests (DDS servers, Zenoh
/// queryables; `Id` is the carrier's request id): answered from `params`; a set that
/// changes what a v2 board is set to goes to the board first, and is answered when the
/// board has answered ([`ParamDesk::complete`]).
pub struct ParamDesk<Id> {
    pending: Vec<Pending<Id>>,
}

impl<Id> Default for ParamDesk<Id> {
    fn default() -> Self {
        ParamDesk {
            pending: Vec::new(),
        }
    }
}

/// Asks the board for a configuration: the request's id, or `None` when no v2 board
/// takes one (the set then applies at once).
pub type AskDevice<'a> = &'a mut dyn FnMut(DeviceConfig) -> Option<RequestId>;

impl<Id> ParamDesk<Id> {
    /// Answers `call`: now (`Some`), or once the board has answered (`None`). The names
    /// an applied set changed are added to `changed`.
    pub fn take(
        &mut self,
        params: &mut Params,
        id: Id,
        call: ParamCall,
        device: AskDevice<'_>,
        changed: &mut Vec<String>,
    ) -> Option<(Id, ParamAnswer)> {
        let mut trial = params.clone();
        let (answer, c) = match call {
            ParamCall::List(r) => return Some((id, ParamAnswer::List(list(&r)))),
            ParamCall::Get(r) => return Some((id, ParamAnswer::Get(get(params, &r)))),
            ParamCall::GetTypes(r) => {
                return Some((id, ParamAnswer::GetTypes(get_types(params, &r))))
            }
            ParamCall::Describe(r) => return Some((id, ParamAnswer::Describe(describe_many(&r)))),
            ParamCall::Set(r) => {
                let (resp, c) = set(&mut trial, &r);
                (ParamAnswer::Set(resp), c)
            }
            ParamCall::SetAtomically(r) => {
                let (resp, c) = set_atomically(&mut trial, &r);
                (ParamAnswer::SetAtomically(resp), c)
            }
        };
        let want = trial.device_config();
        if want != params.device_config() {
            if let Some(request) = device(want) {
                self.pending.push(Pending {
                    request,
                    id,
                    answer,
                    trial,
                    changed: c,
                });
                return None;
            }
        }
        *params = trial;
        changed.extend(c);
        Some((id, answer))
    }

    /// Sets that waited for the board: applied and answered on its yes; refused with
    /// its reason otherwise (the whole request: the board's state did not change). The
    /// names that changed are added to `changed`.
    pub fn complete(
        &mut self,
        params: &mut Params,
        done: &[(RequestId, Outcome)],
        changed: &mut Vec<String>,
    ) -> Vec<(Id, ParamAnswer)> {
        let mut answers = Vec::new();
        for (request, outcome) in done {
            let Some(at) = self.pending.iter().position(|p| p.request == *request) else {
                continue;
            };
            let p = self.pending.remove(at);
            let answer = match outcome {
                Outcome::Done(_) => {
                    // Only the names this set changed: other sets may have changed
                    // other parameters meanwhile.
                    for n in &p.changed {
                        if let Some(v) = p.trial.get(n) {
                            // Checked when the trial was made.
                            let _ = params.set(n, &v.clone());
                        }
                    }
                    changed.extend(p.changed);
                    p.answer
                }
                Outcome::Failed(why) => {
                    let refused = || SetParametersResult {
                        successful: false,
                        reason: format!("the board refused the configuration: {why}"),
                    };
                    match p.answer {
                        ParamAnswer::Set(r) => ParamAnswer::Set(SetParametersResponse {
                            results: r.results.iter().map(|_| refused()).collect(),
                        }),
                        _ => ParamAnswer::SetAtomically(SetParametersAtomicallyResponse {
                            result: refused(),
                        }),
                    }
                }
            };
            answers.push((p.id, answer));
        }
        answers
    }
}

/// The ParameterEvent of the parameters a set changed, with their new values, as
/// rclcpp publishes it on `/parameter_events`.
pub fn event(params: &Params, changed: &[String], node_fqn: &str, now_s: f64) -> ParameterEvent {
    ParameterEvent {
        stamp: crate::iface::msgs::Time::from_secs_f64(now_s),
        node: node_fqn.to_string(),
        changed_parameters: changed
            .iter()
            .filter_map(|n| {
                Some(Parameter {
                    name: n.clone(),
                    value: to_ros(params.get(n)?),
                })
            })
            .collect(),
        ..ParameterEvent::default()
    }
}

/// The changed names with their new values (for the log line).
pub fn with_values(params: &Params, changed: Vec<String>) -> Vec<(String, String)> {
    changed
        .into_iter()
        .map(|name| {
            let v = params.get(&name).map(|v| v.to_string()).unwrap_or_default();
            (name, v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(name: &str, v: Value) -> Parameter {
        Parameter {
            name: name.into(),
            value: to_ros(&v),
        }
    }

    #[test]
    fn every_declared_parameter_is_listed_gettable_and_described() {
        let p = Params::default();
        let names = list(&ListParametersRequest::default()).result.names;
        assert_eq!(names.len(), specs().len());
        let values = get(
            &p,
            &GetParametersRequest {
                names: names.clone(),
            },
        )
        .values;
        assert!(values.iter().all(|v| v.r#type != ptype::NOT_SET));
        let d = describe_many(&DescribeParametersRequest { names }).descriptors;
        assert!(d
            .iter()
            .all(|d| !d.description.is_empty() && d.r#type != ptype::NOT_SET));
        let w = d.iter().find(|d| d.name == "gyro_offset_window_s").unwrap();
        assert_eq!(w.floating_point_range[0].from_value, 0.1);
        assert!(w.read_only);
        let f = d.iter().find(|d| d.name == "frame_id").unwrap();
        assert!(!f.read_only);
    }

    #[test]
    fn sets_are_validated_with_reasons() {
        let mut p = Params::default();
        let req = SetParametersRequest {
            parameters: vec![
                param("frame_id", Value::Str("base_imu".into())),
                param("orientation_stddev", Value::Double(-1.0)),
                param("frame_id", Value::Int(5)),
                param("no_such_thing", Value::Bool(true)),
                param("gyro_offset_window_s", Value::Double(3.0)),
                param("world_frame", Value::Str("nwu".into())),
            ],
        };
        let (r, changed) = set(&mut p, &req);
        assert_eq!(changed, vec!["frame_id".to_string()]);
        assert!(r.results[0].successful);
        assert_eq!(p.settings().output.frame_id, "base_imu");
        for (i, needle) in [
            (1, "orientation_stddev"),
            (2, "frame_id"),
            (3, "unknown parameter"),
            (4, "read-only while running"),
            (5, "nwu"),
        ] {
            assert!(!r.results[i].successful);
            assert!(
                r.results[i].reason.contains(needle),
                "{i}: {}",
                r.results[i].reason
            );
        }
    }

    #[test]
    fn atomic_set_applies_all_or_nothing() {
        let mut p = Params::default();
        let bad = SetParametersAtomicallyRequest {
            parameters: vec![
                param("frame_id", Value::Str("x".into())),
                param("orientation_stddev", Value::Double(-1.0)),
            ],
        };
        let (r, changed) = set_atomically(&mut p, &bad);
        assert!(!r.result.successful && changed.is_empty());
        assert_eq!(p.settings().output.frame_id, "imu_link");
        let good = SetParametersAtomicallyRequest {
            parameters: vec![
                param("frame_id", Value::Str("x".into())),
                param("mounting_rpy_deg", Value::DoubleArray(vec![0.0, 0.0, 90.0])),
            ],
        };
        let (r, changed) = set_atomically(&mut p, &good);
        assert!(r.result.successful && changed.len() == 2);
        assert_eq!(p.settings().output.mounting_rpy_deg, [0.0, 0.0, 90.0]);
    }

    #[test]
    fn ros_values_round_trip_and_integer_arrays_become_doubles() {
        for v in [
            Value::Bool(true),
            Value::Int(-3),
            Value::Double(2.5),
            Value::Str("a".into()),
            Value::DoubleArray(vec![1.0, 2.0]),
        ] {
            assert_eq!(from_ros(&to_ros(&v)).unwrap(), v);
        }
        let ints = ParameterValue {
            r#type: ptype::INTEGER_ARRAY,
            integer_array_value: vec![0, 0, 90],
            ..Default::default()
        };
        assert_eq!(
            from_ros(&ints).unwrap(),
            Value::DoubleArray(vec![0.0, 0.0, 90.0])
        );
        assert!(from_ros(&ParameterValue::default()).is_err());
    }
}
