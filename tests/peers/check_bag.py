#!/usr/bin/env python3
"""Third-party check of a trifuse bag with Python `mcap` + `mcap-ros2-support`.

usage: check_bag.py BAG.mcap [PEER.jsonl] [--frames N]
- every channel has a ros2msg schema and cdr encoding, the profile is ros2;
- counts per topic agree with each other (imu/data_raw = frames, mag ~ frames/33, ...);
- decoded values are physically right (|acc| ~ g at rest, unit quaternions, field ~ 49 uT);
- with PEER.jsonl (what a DDS peer received): every received message equals the bag's
  message with the same topic and stamp, field for field, and the peer got most of them.
Prints a JSON summary; exits non-zero with a reason on any mismatch."""
import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def fail(msg):
    print(f"check_bag: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    args = sys.argv[1:]
    frames = None
    if "--frames" in args:
        i = args.index("--frames")
        frames = int(args[i + 1])
        del args[i:i + 2]
    bag = args[0]
    peer = args[1] if len(args) > 1 else None
    counts, bag_msgs = {}, {}
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "ros2":
            fail(f"profile {header.profile!r}, expected ros2")
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            if sc.encoding != "ros2msg" or ch.message_encoding != "cdr":
                fail(f"{ch.topic}: schema {sc.encoding}, messages {ch.message_encoding}")
            if "offered_qos_profiles" not in ch.metadata:
                fail(f"{ch.topic}: no offered_qos_profiles")
        for schema, channel, message, ros in reader.iter_decoded_messages():
            t = channel.topic
            counts[t] = counts.get(t, 0) + 1
            if t.endswith(("/imu/data_raw", "/imu/data", "/imu/mag", "/imu/temperature")):
                key = (t.rsplit("imu/", 1)[1], ros.header.stamp.sec, ros.header.stamp.nanosec)
                bag_msgs[key] = ros
    raw = next((c for t, c in counts.items() if t.endswith("/imu/data_raw")), 0)
    mag = next((c for t, c in counts.items() if t.endswith("/imu/mag")), 0)
    data = next((c for t, c in counts.items() if t.endswith("/imu/data")), 0)
    temp = next((c for t, c in counts.items() if t.endswith("/imu/temperature")), 0)
    # 10 Hz: one per 82 frames.
    if not (raw // 82 - 2 <= temp <= raw // 82 + 2):
        fail(f"imu/temperature has {temp} messages for {raw} frames (one per 82 frames expected)")
    if frames is not None and raw != frames:
        fail(f"imu/data_raw has {raw} messages, expected {frames}")
    if not (raw // 33 - 2 <= mag <= raw // 33 + 2):
        fail(f"imu/mag has {mag} messages for {raw} frames (one per 33 frames expected)")
    if not (0 < data <= raw):
        fail(f"imu/data has {data} messages for {raw} frames")
    # Physical sanity of decoded values.
    for (topic, _, _), m in bag_msgs.items():
        if topic in ("data_raw", "data"):
            a = m.linear_acceleration
            if not 5.0 < math.sqrt(a.x**2 + a.y**2 + a.z**2) < 15.0:
                fail(f"{topic}: |acc| implausible")
            if topic == "data_raw" and m.orientation_covariance[0] != -1.0:
                fail("imu/data_raw orientation_covariance[0] != -1")
            if topic == "data":
                q = m.orientation
                if abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1.0) > 1e-9:
                    fail("imu/data orientation not a unit quaternion")
        elif topic == "temperature":
            if not (-40.0 < m.temperature < 105.0) or not m.variance > 0.0:
                fail(f"imu/temperature {m.temperature} degC, variance {m.variance}")
        else:
            b = m.magnetic_field
            if not 40e-6 < math.sqrt(b.x**2 + b.y**2 + b.z**2) < 58e-6:
                fail("imu/mag field not ~49 uT in tesla")
    result = {"counts": counts}
    if peer:
        got = [json.loads(l) for l in open(peer)]
        per_topic = {}
        for g in got:
            key = (g["topic"].split("imu/", 1)[1], g["sec"], g["nanosec"])
            m = bag_msgs.get(key)
            if m is None:
                fail(f"peer received {key} which is not in the bag")
            if g["frame_id"] != m.header.frame_id:
                fail(f"{key}: frame_id {g['frame_id']} vs {m.header.frame_id}")
            for field, val in g.items():
                if field in ("topic", "sec", "nanosec", "frame_id", "recv_ns"):
                    continue
                bm = getattr(m, field)
                if isinstance(bm, float):
                    bv = bm
                else:
                    bv = [bm.x, bm.y, bm.z, bm.w] if field == "orientation" else (
                        [bm.x, bm.y, bm.z] if hasattr(bm, "x") else list(bm))
                if bv != val:
                    fail(f"{key}.{field}: peer {val} != bag {bv}")
            per_topic[key[0]] = per_topic.get(key[0], 0) + 1
        for topic, total in (("data_raw", raw), ("data", data), ("mag", mag), ("temperature", temp)):
            n = per_topic.get(topic, 0)
            # Discovery takes a moment; after that best effort on loopback loses little.
            if n < 0.5 * total:
                fail(f"peer received {n} of {total} on imu/{topic}")
        result["peer_matched"] = per_topic
    print(json.dumps(result))


if __name__ == "__main__":
    main()
