<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 access-control policy (sros2 format 0.2.0) for trifuse: what the driver node
     (enclave /trifuse) and the filter node (`trifuse filter`, enclave /trifuse_filter)
     publish, subscribe and serve, and nothing else. Names are relative to the profile's
     namespace; a node in another namespace (`-r __ns:=/robot1`) needs ns="/robot1".
       trifuse security create-permission KEYSTORE /trifuse config/trifuse_policy.xml
     README "Security"; the policy is checked against the node's entities by
     src/ros/policy.rs (tests). -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/trifuse">
      <profiles>
        <profile ns="/" node="trifuse">
          <topics publish="ALLOW">
            <topic>imu/data_raw</topic>
            <topic>imu/data</topic>
            <topic>imu/mag</topic>
            <topic>imu/temperature</topic>
            <topic>/diagnostics</topic>
            <topic>/tf</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/calibrate_gyro</service>
            <service>~/reset</service>
            <service>~/self_test</service>
            <service>~/gyro_autonull</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/trifuse_filter">
      <profiles>
        <profile ns="/" node="trifuse">
          <topics subscribe="ALLOW">
            <topic>imu/data_raw</topic>
            <topic>imu/mag</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>imu/data</topic>
            <topic>/rosout</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
