#!/usr/bin/env python3
"""A real ROS 2 node (rclpy from PyPI's ros-jazzy-* / ros-kilted-* wheels, on
rmw_fastrtps_cpp) as a peer of trifuse. Runs under the distribution's own venv
(.venv-jazzy, .venv-kilted: both install the module `rclpy`).

usage:
  rclpy_peer.py sub OUT.jsonl SECONDS default|sensor
      subscribes imu/data_raw, imu/data, imu/mag and imu/temperature with rclpy's
      default subscription (reliable, volatile, keep last 10) or SensorDataQoS, prints
      'ready', writes one JSON line per message (check_bag.py's format), then prints one
      JSON object: the graph as rclpy sees it (nodes, topic types, each publisher's
      type hash and QoS).
  rclpy_peer.py services NODE
      the parameter services (list, get, describe, set: valid, out of range, unknown,
      read-only, wrong type) and the std_srvs/Trigger services ~/reset and
      ~/calibrate_gyro of NODE (e.g. /trifuse); prints one JSON object.
  rclpy_peer.py device NODE
      the board's side through the node (a protocol v2 board): sets gyro_range_dps to
      75, 300 and 200 and output_rate_hz to 100 (each answered once the board has),
      reads them back, and calls ~/self_test and ~/gyro_autonull; prints one JSON object.
  rclpy_peer.py yaml FILE
      rcl's own YAML parser on FILE (rclpy.init --params-file): prints one JSON object,
      name -> [type, value], of what a node named trifuse would be given.
  rclpy_peer.py lifecycle NODE
      a lifecycle_msgs client: get_state, configure, activate, (1 s), deactivate,
      shutdown, reading NODE/transition_event; prints one JSON object.
  rclpy_peer.py clock SECONDS
      publishes /clock (rosgraph_msgs/Clock) at 200 Hz, sim time from 1000 s at wall
      speed, as a simulator does for use_sim_time; prints 'ready'.
  rclpy_peer.py filter NAMESPACE SECONDS
      another IMU driver: imu/data_raw at 200 Hz and imu/mag at 50 Hz of a body tilted
      20 deg roll, -10 deg pitch, turning at 20 deg/s; takes imu/data (`trifuse filter`)
      and scores it against the truth; prints one JSON object.
Exits non-zero with a reason on a missing reply."""
import json
import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from motion import RATE, W, rotate_inv, truth

SENSOR_TOPICS = ("imu/data_raw", "imu/data", "imu/mag", "imu/temperature")


def fail(msg):
    print(f"rclpy_peer: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def vec(v):
    return [v.x, v.y, v.z]


def as_dict(topic, m):
    d = {"topic": "/" + topic, "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
         "frame_id": m.header.frame_id}
    if hasattr(m, "orientation"):
        o = m.orientation
        d.update(orientation=[o.x, o.y, o.z, o.w],
                 orientation_covariance=list(m.orientation_covariance),
                 angular_velocity=vec(m.angular_velocity),
                 angular_velocity_covariance=list(m.angular_velocity_covariance),
                 linear_acceleration=vec(m.linear_acceleration),
                 linear_acceleration_covariance=list(m.linear_acceleration_covariance))
    elif hasattr(m, "temperature"):
        d.update(temperature=m.temperature, variance=m.variance)
    else:
        d.update(magnetic_field=vec(m.magnetic_field),
                 magnetic_field_covariance=list(m.magnetic_field_covariance))
    return d


def sub(out, seconds, qos_name):
    from sensor_msgs.msg import Imu, MagneticField, Temperature
    types = {"imu/data_raw": Imu, "imu/data": Imu, "imu/mag": MagneticField,
             "imu/temperature": Temperature}
    qos = QoSProfile(depth=10) if qos_name == "default" else qos_profile_sensor_data
    node = Node("rclpy_peer")
    got = []
    for t in SENSOR_TOPICS:
        node.create_subscription(types[t], t, lambda m, t=t: got.append(as_dict(t, m)), qos)
    print("ready", flush=True)
    graph, complete = {}, False
    end = time.time() + seconds
    next_look = time.time()
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        # The graph while trifuse runs (it may be gone at the end), looked at twice a
        # second until it is whole: the node list and the writer-to-node map
        # (ros_discovery_info) can lag the endpoints, and until the map arrives rmw names
        # a writer's node "_CREATED_BY_BARE_DDS_APP_" (seen once under CI load).
        if not complete and time.time() >= next_look:
            next_look = time.time() + 0.5
            if node.count_publishers("/imu/data") > 0:
                graph = graph_of(node)
                complete = "/trifuse" in graph["nodes"] and all(
                    infos and all(i["node"] != "_CREATED_BY_BARE_DDS_APP_" for i in infos)
                    for infos in graph["publishers"].values())
    with open(out, "w") as f:
        for g in got:
            f.write(json.dumps(g) + "\n")
    graph["received"] = len(got)
    print(json.dumps(graph))


def graph_of(node):
    pubs = {}
    for t in SENSOR_TOPICS:
        infos = node.get_publishers_info_by_topic("/" + t)
        pubs[t] = [{
            "node": i.node_name, "namespace": i.node_namespace, "type": i.topic_type,
            "type_hash": str(i.topic_type_hash),
            "reliability": i.qos_profile.reliability.name.lower(),
            "durability": i.qos_profile.durability.name.lower(),
            "history": i.qos_profile.history.name.lower(), "depth": i.qos_profile.depth,
        } for i in infos]
    return {
        "nodes": sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()),
        "topics": {n: t for n, t in node.get_topic_names_and_types()},
        "publishers": pubs,
    }


CLIENTS = {}


def call(node, srv_type, name, request, timeout=10.0):
    c = CLIENTS.get(name)
    if c is None:
        c = node.create_client(srv_type, name)
        if not c.wait_for_service(timeout_sec=timeout):
            fail(f"service {name} not available")
        # wait_for_service sees the server's request reader; its reply writer may not
        # have matched our reply reader yet, and a reply sent before that is lost
        # (volatile). Give discovery a moment, as `ros2 service call` effectively does.
        time.sleep(0.5)
        CLIENTS[name] = c
    fut = c.call_async(request)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=timeout)
    if not fut.done():
        fail(f"no reply from {name}")
    return fut.result()


def services(target):
    from rcl_interfaces.msg import ParameterEvent, ParameterType
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
    from std_srvs.srv import Trigger
    node = Node("rclpy_param_client")
    out = {}
    events = []

    def on_event(e):
        if e.node == target:
            events.append([[p.name, Parameter.from_parameter_msg(p).value] for p in e.changed_parameters])

    node.create_subscription(ParameterEvent, "/parameter_events", on_event, QoSProfile(depth=1000))
    r = call(node, ListParameters, f"{target}/list_parameters", ListParameters.Request())
    out["list"] = list(r.result.names)
    r = call(node, GetParameters, f"{target}/get_parameters",
             GetParameters.Request(names=["frame_id", "complementary_tilt_tau_s", "baud"]))
    out["get"] = [[v.type, Parameter.from_parameter_msg(_param("x", v)).value] for v in r.values]
    r = call(node, DescribeParameters, f"{target}/describe_parameters",
             DescribeParameters.Request(names=["complementary_tilt_tau_s", "baud", "frame_id"]))
    out["describe"] = [{
        "name": d.name, "type": d.type, "read_only": d.read_only,
        "float_range": [[x.from_value, x.to_value] for x in d.floating_point_range],
        "integer_range": [[x.from_value, x.to_value] for x in d.integer_range],
        "description": d.description,
    } for d in r.descriptors]
    sets = [
        Parameter("orientation_stddev", Parameter.Type.DOUBLE, 0.02),  # valid, at run time
        Parameter("orientation_stddev", Parameter.Type.DOUBLE, -1.0),  # out of range
        Parameter("no_such_parameter", Parameter.Type.BOOL, True),  # unknown
        Parameter("baud", Parameter.Type.INTEGER, 115200),  # read-only while running
        Parameter("frame_id", Parameter.Type.DOUBLE, 1.0),  # wrong type
    ]
    r = call(node, SetParameters, f"{target}/set_parameters",
             SetParameters.Request(parameters=[p.to_parameter_msg() for p in sets]))
    out["set"] = [[x.successful, x.reason] for x in r.results]
    r = call(node, GetParameters, f"{target}/get_parameters",
             GetParameters.Request(names=["orientation_stddev"]))
    out["after_set"] = r.values[0].double_value if r.values[0].type == ParameterType.PARAMETER_DOUBLE else None
    end = time.time() + 1.0
    while time.time() < end and not events:
        rclpy.spin_once(node, timeout_sec=0.05)
    out["parameter_events"] = events
    for s in ("reset", "calibrate_gyro"):
        r = call(node, Trigger, f"{target}/{s}", Trigger.Request(), timeout=20.0)
        out[s] = [r.success, r.message]
    print(json.dumps(out))


def device(target):
    from rcl_interfaces.srv import GetParameters, SetParameters
    from std_srvs.srv import Trigger
    node = Node("rclpy_device_client")
    out = {"set": []}
    for name, kind, value in [("gyro_range_dps", Parameter.Type.INTEGER, 75),
                              ("gyro_range_dps", Parameter.Type.INTEGER, 300),
                              ("gyro_range_dps", Parameter.Type.INTEGER, 200),
                              ("output_rate_hz", Parameter.Type.DOUBLE, 100.0)]:
        t0 = time.time()
        r = call(node, SetParameters, f"{target}/set_parameters",
                 SetParameters.Request(parameters=[Parameter(name, kind, value).to_parameter_msg()]))
        out["set"].append([name, value, r.results[0].successful, r.results[0].reason,
                           round(time.time() - t0, 3)])
    r = call(node, GetParameters, f"{target}/get_parameters",
             GetParameters.Request(names=["gyro_range_dps", "output_rate_hz"]))
    out["after"] = [Parameter.from_parameter_msg(_param("x", v)).value for v in r.values]
    for s in ("self_test", "gyro_autonull"):
        r = call(node, Trigger, f"{target}/{s}", Trigger.Request(), timeout=20.0)
        out[s] = [r.success, r.message]
    print(json.dumps(out))


def _param(name, value_msg):
    from rcl_interfaces.msg import Parameter as ParameterMsg
    return ParameterMsg(name=name, value=value_msg)


def yaml(path):
    rclpy.shutdown()
    rclpy.init(args=["--ros-args", "--params-file", path])
    node = Node("trifuse", allow_undeclared_parameters=True,
                automatically_declare_parameters_from_overrides=True)
    out = {}
    for name, p in node._parameter_overrides.items():
        out[name] = [p.type_.name.lower(), p.value if not hasattr(p.value, "tolist") else p.value.tolist()]
    for name, v in out.items():
        if isinstance(v[1], (tuple,)) or (hasattr(v[1], "__iter__") and not isinstance(v[1], str)):
            v[1] = list(v[1])
    print(json.dumps(out))


def lifecycle(target):
    from lifecycle_msgs.msg import Transition, TransitionEvent
    from lifecycle_msgs.srv import ChangeState, GetState
    node = Node("rclpy_lifecycle_client")
    events = []
    node.create_subscription(TransitionEvent, f"{target}/transition_event",
                             lambda e: events.append([e.start_state.label, e.goal_state.label]),
                             QoSProfile(depth=10))
    out = {"steps": []}

    def state():
        return call(node, GetState, f"{target}/get_state", GetState.Request()).current_state.label

    def change(tid):
        r = call(node, ChangeState, f"{target}/change_state",
                 ChangeState.Request(transition=Transition(id=tid)))
        out["steps"].append([tid, r.success, state()])

    out["initial"] = state()
    change(Transition.TRANSITION_CONFIGURE)
    change(Transition.TRANSITION_ACTIVATE)
    end = time.time() + 1.0
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    change(Transition.TRANSITION_DEACTIVATE)
    r = call(node, ChangeState, f"{target}/change_state",
             ChangeState.Request(transition=Transition(id=Transition.TRANSITION_INACTIVE_SHUTDOWN)))
    out["shutdown"] = r.success
    end = time.time() + 0.5
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    out["events"] = events
    print(json.dumps(out))


def clock(seconds):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    node = Node("rclpy_clock")
    pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=1))
    print("ready", flush=True)
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        sim = 1000.0 + time.monotonic() - start
        sec = int(sim)
        pub.publish(Clock(clock=Time(sec=sec, nanosec=int((sim - sec) * 1e9))))
        time.sleep(0.005)


def filter_feed(ns, seconds):
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Vector3
    from sensor_msgs.msg import Imu, MagneticField
    from std_msgs.msg import Header
    node = Node("rclpy_imu_driver", namespace=ns)
    w_raw = node.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
    w_mag = node.create_publisher(MagneticField, "imu/mag", qos_profile_sensor_data)
    t0, errors, got = 1.8e9, [], [0]

    def on_imu(m):
        got[0] += 1
        ts = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - t0
        qt, o = truth(ts), m.orientation
        dot = abs(o.w * qt[0] + o.x * qt[1] + o.y * qt[2] + o.z * qt[3])
        if ts > 2.0:
            errors.append(math.degrees(2 * math.acos(min(1.0, dot))))

    node.create_subscription(Imu, "imu/data", on_imu, QoSProfile(depth=10))
    start, k, sent = time.monotonic(), 0, 0
    while time.monotonic() - start < seconds:
        t = k / RATE
        q, stamp = truth(t), t0 + t
        sec = int(stamp)
        hdr = Header(stamp=Time(sec=sec, nanosec=int(round((stamp - sec) * 1e9))), frame_id="other_imu")
        m = Imu(header=hdr)
        m.orientation_covariance[0] = -1.0
        m.angular_velocity = Vector3(**dict(zip("xyz", rotate_inv(q, (0.0, 0.0, W)))))
        m.linear_acceleration = Vector3(**dict(zip("xyz", rotate_inv(q, (0.0, 0.0, 9.81)))))
        w_raw.publish(m)
        if k % 4 == 0:
            f = MagneticField(header=hdr)
            f.magnetic_field = Vector3(**dict(zip("xyz", rotate_inv(q, (0.0, 2.0e-5, -4.3e-5)))))
            w_mag.publish(f)
        sent += 1
        rclpy.spin_once(node, timeout_sec=0)
        k += 1
        time.sleep(max(0.0, start + k / RATE - time.monotonic()))
    end = time.time() + 0.5
    while time.time() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"sent": sent, "received": got[0], "scored": len(errors),
                      "max_error_deg": max(errors) if errors else None}))


def main():
    rclpy.init()
    mode = sys.argv[1]
    if mode == "sub":
        sub(sys.argv[2], float(sys.argv[3]), sys.argv[4])
    elif mode == "services":
        services(sys.argv[2])
    elif mode == "device":
        device(sys.argv[2])
    elif mode == "yaml":
        yaml(sys.argv[2])
    elif mode == "lifecycle":
        lifecycle(sys.argv[2])
    elif mode == "clock":
        clock(float(sys.argv[2]))
    elif mode == "filter":
        filter_feed(sys.argv[2], float(sys.argv[3]))
    else:
        fail(f"unknown mode {mode}")
    if rclpy.ok():
        rclpy.shutdown()


if __name__ == "__main__":
    main()
