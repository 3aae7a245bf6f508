//! sros2 access-control policies (format 0.2.0) and the DDS permissions document they
//! give (DDS Security 1.1 sec. 9.4.1.3), as sros2's `permissions.xsl` maps them:
//!
//! - a name starting with `/` is absolute, `~x` is `<ns>/<node>/x`, anything else
//!   `<ns>/x`;
//! - a topic is `rt<name>`; a service `rq<name>Request` and `rr<name>Reply` (the side
//!   that replies publishes the reply and subscribes the request); an action its three
//!   services' topics and `rt<name>/_action/{feedback,status}`;
//! - one grant per enclave, `CN=<enclave path>`, valid as long as its certificate, the
//!   DENY rules before the ALLOW rules, then `ros_discovery_info` (which ROS 2 DDS
//!   participants publish and read), default DENY.
//!
//! Pure: text in, text out (the keystore, `keystore.rs`, signs it).

use std::collections::BTreeSet;

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PolicyError {
    #[error("policy XML: {0}")]
    Xml(String),
    #[error("policy: no enclave with path '{0}'")]
    NoEnclave(String),
    #[error("policy: <{element}> attribute {attr}=\"{value}\" is neither ALLOW nor DENY")]
    Qualifier {
        element: String,
        attr: String,
        value: String,
    },
}

/// ALLOW or DENY.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Qualifier {
    Deny,
    Allow,
}

/// One DDS topic a grant lets (or forbids) the enclave publish or subscribe.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Entry {
    pub qualifier: Qualifier,
    pub publish: bool,
    pub topic: String,
}

/// An enclave of a policy: its path and what its profiles grant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyEnclave {
    pub path: String,
    pub entries: BTreeSet<Entry>,
}

/// The fully qualified name of `name` in a profile of namespace `ns` and node `node`.
fn fqn(ns: &str, node: &str, name: &str) -> String {
    let ns = if ns.ends_with('/') {
        ns.to_string()
    } else {
        format!("{ns}/")
    };
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix('~') {
        format!("{ns}{node}{rest}")
    } else {
        format!("{ns}{name}")
    }
}

/// The DDS topics (publish?, name) of one policy verb on one ROS name.
fn dds_topics(kind: &str, verb: &str, name: &str) -> Vec<(bool, String)> {
    let req = |n: &str| format!("rq{n}Request");
    let rep = |n: &str| format!("rr{n}Reply");
    let action_services = ["cancel_goal", "get_result", "send_goal"];
    match (kind, verb) {
        ("topics", "publish") => vec![(true, format!("rt{name}"))],
        ("topics", "subscribe") => vec![(false, format!("rt{name}"))],
        ("services", "request") => vec![(true, req(name)), (false, rep(name))],
        ("services", "reply") => vec![(true, rep(name)), (false, req(name))],
        ("actions", "call" | "execute") => {
            let caller = verb == "call";
            let mut v = Vec::new();
            for s in action_services {
                let n = format!("{name}/_action/{s}");
                v.push((caller, req(&n)));
                v.push((!caller, rep(&n)));
            }
            for t in ["feedback", "status"] {
                v.push((!caller, format!("rt{name}/_action/{t}")));
            }
            v
        }
        _ => Vec::new(),
    }
}

/// Parses a policy document and returns the enclave of `path`.
pub fn enclave_of(policy_xml: &str, path: &str) -> Result<PolicyEnclave, PolicyError> {
    parse(policy_xml)?
        .into_iter()
        .find(|e| e.path == path)
        .ok_or_else(|| PolicyError::NoEnclave(path.into()))
}

/// Every enclave of a policy document.
pub fn parse(policy_xml: &str) -> Result<Vec<PolicyEnclave>, PolicyError> {
    use xml::reader::{EventReader, XmlEvent};
    let mut out: Vec<PolicyEnclave> = Vec::new();
    let (mut ns, mut node) = (String::from("/"), String::new());
    // The open rule element (topics, services, actions) and its verbs.
    let mut rule: Option<(String, Vec<(String, Qualifier)>)> = None;
    let mut text = String::new();
    for ev in EventReader::new(policy_xml.as_bytes()) {
        match ev.map_err(|e| PolicyError::Xml(e.to_string()))? {
            XmlEvent::StartElement {
                name, attributes, ..
            } => {
                let attr = |k: &str| {
                    attributes
                        .iter()
                        .find(|a| a.name.local_name == k)
                        .map(|a| a.value.clone())
                };
                text.clear();
                match name.local_name.as_str() {
                    // Version 0.2.0 says enclave, 0.1.0 context.
                    "enclave" | "context" => out.push(PolicyEnclave {
                        path: attr("path").unwrap_or_else(|| "/".into()),
                        entries: BTreeSet::new(),
                    }),
                    "profile" => {
                        ns = attr("ns").unwrap_or_else(|| "/".into());
                        node = attr("node").unwrap_or_default();
                    }
                    k @ ("topics" | "services" | "actions") => {
                        let mut verbs = Vec::new();
                        for a in &attributes {
                            let q = match a.value.as_str() {
                                "ALLOW" => Qualifier::Allow,
                                "DENY" => Qualifier::Deny,
                                v => {
                                    return Err(PolicyError::Qualifier {
                                        element: k.into(),
                                        attr: a.name.local_name.clone(),
                                        value: v.into(),
                                    })
                                }
                            };
                            verbs.push((a.name.local_name.clone(), q));
                        }
                        rule = Some((k.to_string(), verbs));
                    }
                    _ => {}
                }
            }
            XmlEvent::Characters(s) => text.push_str(&s),
            XmlEvent::EndElement { name } => {
                let n = name.local_name.as_str();
                if matches!(n, "topic" | "service" | "action") {
                    if let (Some((kind, verbs)), Some(e)) = (&rule, out.last_mut()) {
                        let full = fqn(&ns, &node, text.trim());
                        for (verb, q) in verbs {
                            for (publish, topic) in dds_topics(kind, verb, &full) {
                                e.entries.insert(Entry {
                                    qualifier: *q,
                                    publish,
                                    topic,
                                });
                            }
                        }
                    }
                } else if matches!(n, "topics" | "services" | "actions") {
                    rule = None;
                }
                text.clear();
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The permissions document of `enclave` for DDS domain `domain`, valid from
/// `not_before` to `not_after` (ISO 8601, those of the enclave's certificate).
pub fn permissions_xml(
    enclave: &PolicyEnclave,
    domain: u16,
    not_before: &str,
    not_after: &str,
) -> String {
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let domains = format!("        <domains>\n          <id>{domain}</id>\n        </domains>\n");
    let rule = |tag: &str, publish: &[&str], subscribe: &[&str]| {
        let mut r = format!("      <{tag}>\n{domains}");
        for (dir, list) in [("publish", publish), ("subscribe", subscribe)] {
            if list.is_empty() {
                continue;
            }
            r += &format!("        <{dir}>\n          <topics>\n");
            for t in list {
                r += &format!("            <topic>{}</topic>\n", esc(t));
            }
            r += &format!("          </topics>\n        </{dir}>\n");
        }
        r + &format!("      </{tag}>\n")
    };
    let pick = |q: Qualifier, publish: bool| -> Vec<&str> {
        enclave
            .entries
            .iter()
            .filter(|e| e.qualifier == q && e.publish == publish)
            .map(|e| e.topic.as_str())
            .collect()
    };
    let path = esc(&enclave.path);
    let mut x = String::from(
        "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n  <permissions>\n",
    );
    x += &format!(
        "    <grant name=\"{path}\">\n      <subject_name>CN={path}</subject_name>\n      <validity>\n        <not_before>{not_before}</not_before>\n        <not_after>{not_after}</not_after>\n      </validity>\n"
    );
    for (tag, q) in [
        ("deny_rule", Qualifier::Deny),
        ("allow_rule", Qualifier::Allow),
    ] {
        let (p, s) = (pick(q, true), pick(q, false));
        if !p.is_empty() || !s.is_empty() {
            x += &rule(tag, &p, &s);
        }
    }
    x += &rule(
        "allow_rule",
        &["ros_discovery_info"],
        &["ros_discovery_info"],
    );
    x += "      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
    x
}

/// sros2's default policy (`policy/defaults/policy.xml`): everything allowed; what
/// `create-enclave` grants until `create-permission` narrows it.
pub fn default_policy(enclave: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="{enclave}">
      <profiles>
        <profile ns="/" node="default">
          <topics publish="ALLOW" subscribe="ALLOW">
            <topic>/*</topic>
          </topics>
          <services reply="ALLOW" request="ALLOW">
            <service>/*</service>
          </services>
          <actions call="ALLOW" execute="ALLOW">
            <action>/*</action>
          </actions>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
"#
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLICY: &str = r#"<?xml version="1.0"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="/talker">
      <profiles>
        <profile ns="/robot" node="talker">
          <topics publish="ALLOW"><topic>chatter</topic><topic>/rosout</topic></topics>
          <topics subscribe="ALLOW"><topic>/clock</topic></topics>
          <topics publish="DENY"><topic>secret</topic></topics>
          <services reply="ALLOW"><service>~/reset</service></services>
          <services request="ALLOW"><service>/other/get</service></services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/other"><profiles><profile ns="/" node="o"/></profiles></enclave>
  </enclaves>
</policy>"#;

    fn has(e: &PolicyEnclave, q: Qualifier, publish: bool, topic: &str) -> bool {
        e.entries.contains(&Entry {
            qualifier: q,
            publish,
            topic: topic.into(),
        })
    }

    #[test]
    fn names_map_as_sros2s_template_does() {
        let e = enclave_of(POLICY, "/talker").unwrap();
        use Qualifier::*;
        assert!(has(&e, Allow, true, "rt/robot/chatter"));
        assert!(has(&e, Allow, true, "rt/rosout"));
        assert!(has(&e, Allow, false, "rt/clock"));
        assert!(has(&e, Deny, true, "rt/robot/secret"));
        // The server publishes replies and reads requests; the client the other way.
        assert!(has(&e, Allow, true, "rr/robot/talker/resetReply"));
        assert!(has(&e, Allow, false, "rq/robot/talker/resetRequest"));
        assert!(has(&e, Allow, true, "rq/other/getRequest"));
        assert!(has(&e, Allow, false, "rr/other/getReply"));
        assert_eq!(e.entries.len(), 8);
        assert_eq!(enclave_of(POLICY, "/other").unwrap().entries.len(), 0);
        assert_eq!(
            enclave_of(POLICY, "/nobody"),
            Err(PolicyError::NoEnclave("/nobody".into()))
        );
    }

    #[test]
    fn permissions_deny_first_then_allow_then_discovery() {
        let e = enclave_of(POLICY, "/talker").unwrap();
        let x = permissions_xml(
            &e,
            7,
            "2026-01-01T00:00:00+00:00",
            "2036-01-01T00:00:00+00:00",
        );
        let deny = x.find("<deny_rule>").unwrap();
        let allow = x.find("<allow_rule>").unwrap();
        let disc = x.find("<topic>ros_discovery_info</topic>").unwrap();
        assert!(deny < allow && allow < disc);
        assert!(x.contains("<subject_name>CN=/talker</subject_name>"));
        assert!(x.contains("<id>7</id>"));
        assert!(x.contains("<not_after>2036-01-01T00:00:00+00:00</not_after>"));
        assert!(x
            .trim_end()
            .ends_with("<default>DENY</default>\n    </grant>\n  </permissions>\n</dds>"));
    }

    #[test]
    fn the_default_policy_allows_everything_and_bad_qualifiers_are_named() {
        let e = enclave_of(&default_policy("/trifuse"), "/trifuse").unwrap();
        for t in ["rt/*", "rq/*Request", "rr/*Reply", "rt/*/_action/status"] {
            assert!(has(&e, Qualifier::Allow, true, t), "{t}");
            assert!(has(&e, Qualifier::Allow, false, t), "{t}");
        }
        let bad = POLICY.replace("publish=\"DENY\"", "publish=\"MAYBE\"");
        assert!(
            matches!(parse(&bad), Err(PolicyError::Qualifier { value, .. }) if value == "MAYBE")
        );
        assert!(matches!(
            parse("<policy><enclaves>"),
            Err(PolicyError::Xml(_))
        ));
    }
}

/// The policy in `config/` grants what the node creates: every catalogue topic the
/// node publishes, its services, and nothing else.
#[cfg(test)]
mod config_policy {
    use super::*;
    use crate::iface::catalogue::{Publish, CATALOGUE};

    const CONFIG: &str = include_str!("../../config/trifuse_policy.xml");

    #[test]
    fn the_node_enclave_grants_the_catalogue_and_the_services() {
        let e = enclave_of(CONFIG, "/trifuse").unwrap();
        let allowed = |publish: bool, t: &str| {
            e.entries.contains(&Entry {
                qualifier: Qualifier::Allow,
                publish,
                topic: t.into(),
            })
        };
        let mut expected = 0;
        for t in CATALOGUE.iter().filter(|t| t.published != Publish::No) {
            let name = t.resolve("/", &[]);
            assert!(allowed(true, &format!("rt{name}")), "{name}");
            expected += 1;
        }
        let infra = ["/rosout", "/parameter_events", "/trifuse/transition_event"];
        for n in infra {
            assert!(allowed(true, &format!("rt{n}")), "{n}");
        }
        assert!(allowed(false, "rt/clock"));
        let services = [
            "calibrate_gyro",
            "reset",
            "self_test",
            "gyro_autonull",
            "describe_parameters",
            "get_parameters",
            "get_parameter_types",
            "list_parameters",
            "set_parameters",
            "set_parameters_atomically",
            "change_state",
            "get_state",
            "get_available_states",
            "get_available_transitions",
            "get_transition_graph",
        ];
        for s in services {
            assert!(allowed(true, &format!("rr/trifuse/{s}Reply")), "{s}");
            assert!(allowed(false, &format!("rq/trifuse/{s}Request")), "{s}");
        }
        // Nothing beyond these: no wildcard, no other topic.
        assert_eq!(
            e.entries.len(),
            expected + infra.len() + 1 + 2 * services.len()
        );
        assert!(e.entries.iter().all(|x| !x.topic.contains('*')));
        let f = enclave_of(CONFIG, "/trifuse_filter").unwrap();
        assert_eq!(f.entries.len(), 4);
    }
}
