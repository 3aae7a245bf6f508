//! ROS name resolution, as rcl does it: a relative name lives in the node's namespace,
//! a remap (`-r from:=to`) replaces a whole resolved name. Used by every transport and
//! by the recorder, so a bag's topics are the names the node publishes.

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

    #[test]
    fn relative_names_live_in_the_namespace_and_remaps_replace_them() {
        let r = vec![
            ("imu/data".to_string(), "imu/filtered".to_string()),
            ("/robot1/imu/mag".to_string(), "/mag".to_string()),
        ];
        assert_eq!(remap(&[], "imu/data", "/"), "/imu/data");
        assert_eq!(remap(&r, "imu/data", "/robot1"), "/robot1/imu/filtered");
        assert_eq!(remap(&r, "imu/mag", "/robot1/"), "/mag");
        assert_eq!(remap(&r, "imu/data_raw", "/robot1"), "/robot1/imu/data_raw");
    }
}
