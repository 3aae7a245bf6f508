#!/usr/bin/env python3
"""A stand-in for another IMU driver, on Eclipse Cyclone DDS (Python): publishes
imu/data_raw at 200 Hz and imu/mag at 50 Hz for a body tilted 20 deg roll, -10 deg pitch
and turning about the vertical at 20 deg/s, and takes imu/data (from `trifuse filter`),
comparing each orientation with the truth at its stamp.

usage: imu_pub.py NAMESPACE SECONDS
Prints one JSON object: sent, received, the largest error after the first 2 s (deg), and
whether the other fields came back unchanged."""
import json
import math
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from ros_types import Header, Imu, MagneticField, Quaternion, Time, Vector3

from motion import RATE, W, rotate_inv, truth


def main():
    ns, seconds = sys.argv[1].strip("/"), float(sys.argv[2])
    prefix = f"rt/{ns}/" if ns else "rt/"
    dp = DomainParticipant(0)
    be = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100))
    w_raw = DataWriter(dp, Topic(dp, prefix + "imu/data_raw", Imu), qos=be)
    w_mag = DataWriter(dp, Topic(dp, prefix + "imu/mag", MagneticField), qos=be)
    r_out = DataReader(dp, Topic(dp, prefix + "imu/data", Imu), qos=be)
    t0 = 1.8e9
    sent, errors, same_fields, got = 0, [], True, 0
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < seconds:
        t = k / RATE
        q = truth(t)
        stamp = t0 + t
        sec = int(stamp)
        hdr = Header(Time(sec, int(round((stamp - sec) * 1e9))), "other_imu")
        gyr = rotate_inv(q, (0.0, 0.0, W))
        acc = rotate_inv(q, (0.0, 0.0, 9.81))
        w_raw.write(Imu(hdr, Quaternion(0, 0, 0, 0), [-1.0] + [0.0] * 8, Vector3(*gyr), [0.0] * 9,
                        Vector3(*acc), [0.0] * 9))
        if k % 4 == 0:
            w_mag.write(MagneticField(hdr, Vector3(*rotate_inv(q, (0.0, 2.0e-5, -4.3e-5))), [0.0] * 9))
        sent += 1
        for m in r_out.take(N=100):
            if not isinstance(m, Imu):
                continue
            got += 1
            ts = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - t0
            qt = truth(ts)
            o = m.orientation
            dot = abs(o.w * qt[0] + o.x * qt[1] + o.y * qt[2] + o.z * qt[3])
            if ts > 2.0:
                errors.append(math.degrees(2 * math.acos(min(1.0, dot))))
            if m.header.frame_id != "other_imu" or abs(m.linear_acceleration.z
                                                       - rotate_inv(qt, (0, 0, 9.81))[2]) > 1e-9:
                same_fields = False
        k += 1
        time.sleep(max(0.0, start + k / RATE - time.monotonic()))
    time.sleep(0.3)
    for m in r_out.take(N=100):
        if isinstance(m, Imu):
            got += 1
    print(json.dumps({"sent": sent, "received": got, "scored": len(errors),
                      "max_error_deg": max(errors) if errors else None,
                      "same_fields": same_fields}), flush=True)


if __name__ == "__main__":
    main()
