//! The colcon package (issue: a ROS 2 citizen): `package.xml` is format 3 with the
//! ament_cargo build type and an `exec_depend` for every message package whose types the
//! node uses (each folder of msg_mapping/msg but trifuse_msgs, which is carried in bags
//! as its own schema), so rosdep installs them; `Cargo.toml` installs launch/ and config/
//! to share/, and the launch file starts `trifuse_node` with launch_ros's Node action.

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn package_xml_names_the_build_type_and_every_message_package() {
    let xml = std::fs::read_to_string(root().join("package.xml")).unwrap();
    assert!(xml.contains("<package format=\"3\">"), "format 3");
    assert!(xml.contains("<name>trifuse</name>"));
    assert!(xml.contains("<build_type>ament_cargo</build_type>"));
    let mut pkgs: Vec<String> = std::fs::read_dir(root().join("msg_mapping/msg"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|p| p != "trifuse_msgs")
        .collect();
    // Services the node serves (std_srvs/Trigger, rcl_interfaces parameters).
    pkgs.extend(["std_srvs".to_string(), "rcl_interfaces".to_string()]);
    for p in pkgs {
        assert!(
            xml.contains(&format!("<exec_depend>{p}</exec_depend>")),
            "package.xml lacks <exec_depend>{p}</exec_depend>"
        );
    }
    let version = env!("CARGO_PKG_VERSION");
    assert!(
        xml.contains(&format!("<version>{version}</version>")),
        "version as Cargo.toml's"
    );
}

#[test]
fn cargo_installs_launch_and_config_and_the_launch_file_runs_trifuse_node() {
    let cargo = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    assert!(cargo.contains("[package.metadata.ros]"));
    assert!(cargo.contains("install_to_share = [\"launch\", \"config\"]"));
    assert!(cargo.contains("name = \"trifuse_node\""));
    assert!(root().join("config/trifuse.yaml").exists());
    let launch = std::fs::read_to_string(root().join("launch/trifuse.launch.py")).unwrap();
    assert!(launch.contains("from launch_ros.actions import Node"));
    assert!(launch.contains("package=\"trifuse\""));
    assert!(launch.contains("executable=\"trifuse_node\""));
    assert!(launch.contains("parameters=["));
}
