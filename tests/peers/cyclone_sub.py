#!/usr/bin/env python3
"""Eclipse Cyclone DDS subscriber (a real ROS 2-compatible peer): receives imu/data_raw,
imu/data, imu/mag and imu/temperature with sensor-data QoS and writes one JSON line per message.

usage: cyclone_sub.py OUT.jsonl SECONDS [NAMESPACE]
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


def main():
    out, seconds = sys.argv[1], float(sys.argv[2])
    ns = sys.argv[3].strip("/") if len(sys.argv) > 3 else ""
    prefix = f"rt/{ns}/" if ns else "rt/"
    dp = DomainParticipant(0)
    qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000))
    readers = []
    for name, ty in (("imu/data_raw", Imu), ("imu/data", Imu), ("imu/mag", MagneticField),
                     ("imu/temperature", Temperature)):
        readers.append((name, DataReader(dp, Topic(dp, prefix + name, ty), qos=qos)))
    print("ready", flush=True)
    end = time.monotonic() + seconds
    n = 0
    with open(out, "w") as f:
        while time.monotonic() < end:
            got = False
            for name, r in readers:
                for m in r.take(N=500):
                    if not isinstance(m, (Imu, MagneticField, Temperature)):
                        continue  # disposal notices when the writer leaves
                    f.write(json.dumps(as_dict(name, m)) + "\n")
                    n += 1
                    got = True
            if not got:
                time.sleep(0.005)
    print(f"received {n}", flush=True)


if __name__ == "__main__":
    main()
