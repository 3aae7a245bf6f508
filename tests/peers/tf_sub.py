#!/usr/bin/env python3
"""Eclipse Cyclone DDS peer for /tf: takes /tf (tf2_msgs/TFMessage) and imu/data for
SECONDS, matches transforms to imu/data by stamp and prints one JSON object: counts,
frames, the largest quaternion difference, and the mean specific force of imu/data_raw.

usage: tf_sub.py SECONDS"""
import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_types import Imu, TFMessage


def main():
    seconds = float(sys.argv[1])
    dp = DomainParticipant(0)
    be = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000))
    tf = DataReader(dp, Topic(dp, "rt/tf", TFMessage),
                    qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1000)))
    data = DataReader(dp, Topic(dp, "rt/imu/data", Imu), qos=be)
    raw = DataReader(dp, Topic(dp, "rt/imu/data_raw", Imu), qos=be)
    print("ready", flush=True)
    end = time.monotonic() + seconds
    tfs, imus, acc, n_raw = {}, {}, [0.0, 0.0, 0.0], 0
    parents, children = set(), set()
    while time.monotonic() < end:
        for m in tf.take(N=500):
            if isinstance(m, TFMessage):
                for t in m.transforms:
                    r = t.transform.rotation
                    tfs[(t.header.stamp.sec, t.header.stamp.nanosec)] = (r.x, r.y, r.z, r.w)
                    parents.add(t.header.frame_id)
                    children.add(t.child_frame_id)
        for m in data.take(N=500):
            if isinstance(m, Imu):
                o = m.orientation
                imus[(m.header.stamp.sec, m.header.stamp.nanosec)] = (o.x, o.y, o.z, o.w)
        for m in raw.take(N=500):
            if isinstance(m, Imu):
                a = m.linear_acceleration
                acc = [acc[0] + a.x, acc[1] + a.y, acc[2] + a.z]
                n_raw += 1
        time.sleep(0.005)
    matched = [k for k in tfs if k in imus]
    diff = max((max(abs(a - b) for a, b in zip(tfs[k], imus[k])) for k in matched), default=None)
    print(json.dumps({"tf": len(tfs), "imu_data": len(imus), "matched": len(matched),
                      "max_diff": diff, "parents": sorted(parents), "children": sorted(children),
                      "mean_acc": [a / max(n_raw, 1) for a in acc]}), flush=True)


if __name__ == "__main__":
    main()
