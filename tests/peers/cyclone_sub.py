#!/usr/bin/env python3
"""Eclipse Cyclone DDS subscriber (a real ROS 2-compatible peer): receives imu/data_raw,
imu/data, imu/mag and imu/temperature with sensor-data QoS and writes one JSON line per message.

usage: cyclone_sub.py OUT.jsonl SECONDS [NAMESPACE] [--qos MODE]
MODE: wide (default: best effort, keep last 1000, takes everything), reliable10 (rclcpp's
create_subscription(topic, 10, cb): reliable, volatile, keep last 10), sensor
(SensorDataQoS: best effort, keep last 5), stall (reliable10 that takes nothing until
SECONDS have passed: a stalled reader).
Each line carries the receive time (recv_ns, CLOCK_REALTIME) for latency figures.
It prints 'ready' once its readers exist and exits after SECONDS."""
import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from ros_types import Imu, MagneticField, Temperature


def vec(v):
    return [v.x, v.y, v.z]


def as_dict(topic, m):
    d = {"topic": topic, "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
         "frame_id": m.header.frame_id}
    if isinstance(m, Imu):
        o = m.orientation
        d.update(orientation=[o.x, o.y, o.z, o.w], orientation_covariance=list(m.orientation_covariance),
                 angular_velocity=vec(m.angular_velocity),
                 angular_velocity_covariance=list(m.angular_velocity_covariance),
                 linear_acceleration=vec(m.linear_acceleration),
                 linear_acceleration_covariance=list(m.linear_acceleration_covariance))
    elif isinstance(m, Temperature):
        d.update(temperature=m.temperature, variance=m.variance)
    else:
        d.update(magnetic_field=vec(m.magnetic_field), magnetic_field_covariance=list(m.magnetic_field_covariance))
    return d


QOS = {
    "wide": lambda: Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000)),
    "reliable10": lambda: Qos(Policy.Reliability.Reliable(max_blocking_time=100_000_000), Policy.Durability.Volatile,
                              Policy.History.KeepLast(10)),
    "sensor": lambda: Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                          Policy.History.KeepLast(5)),
}
QOS["stall"] = QOS["reliable10"]


def main():
    args = sys.argv[1:]
    mode = "wide"
    if "--qos" in args:
        i = args.index("--qos")
        mode = args[i + 1]
        del args[i:i + 2]
    out, seconds = args[0], float(args[1])
    ns = args[2].strip("/") if len(args) > 2 else ""
    prefix = f"rt/{ns}/" if ns else "rt/"
    dp = DomainParticipant(0)
    qos = QOS[mode]()
    readers = []
    for name, ty in (("imu/data_raw", Imu), ("imu/data", Imu), ("imu/mag", MagneticField),
                     ("imu/temperature", Temperature)):
        readers.append((name, DataReader(dp, Topic(dp, prefix + name, ty), qos=qos)))
    print("ready", flush=True)
    end = time.monotonic() + seconds
    n = 0
    if mode == "stall":
        # Matched and acknowledging (DDS does that below the application), never taking.
        time.sleep(seconds)
        print("received 0", flush=True)
        return
    with open(out, "w") as f:
        while time.monotonic() < end:
            got = False
            for name, r in readers:
                for m in r.take(N=500):
                    if not isinstance(m, (Imu, MagneticField, Temperature)):
                        continue  # disposal notices when the writer leaves
                    d = as_dict(name, m)
                    d["recv_ns"] = time.time_ns()
                    f.write(json.dumps(d) + "\n")
                    n += 1
                    got = True
            if not got:
                time.sleep(0.005)
    print(f"received {n}", flush=True)


if __name__ == "__main__":
    main()
