#!/usr/bin/env python3
"""Reads every bag in the given bag directories with two third-party readers and checks
the counts: Python `mcap` + `mcap-ros2-support` (decoding every message) and `rosbags`
(AnyReader on the rosbag2 directory, metadata.yaml included). Exits non-zero on any
disagreement. usage: check_library.py BAGDIR..."""
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def fail(msg):
    print(f"check_library: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def mcap_counts(path):
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        if reader.get_header().profile != "ros2":
            fail(f"{path}: profile")
        for _schema, channel, _message, ros in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def rosbags_counts(bagdir):
    counts = {}
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bagdir], default_typestore=store) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.msgtype == "trifuse_msgs/msg/SerialChunk" and len(msg.data) == 0:
                fail(f"{bagdir}: empty serial chunk")
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def main():
    for d in map(Path, sys.argv[1:]):
        files = sorted(d.glob("*.mcap"))
        if len(files) != 1 or not (d / "metadata.yaml").exists():
            fail(f"{d}: expected one .mcap and metadata.yaml")
        a = mcap_counts(files[0])
        b = rosbags_counts(d)
        if a != b:
            fail(f"{d}: mcap counts {a} != rosbags counts {b}")
        raw, truth = a.get("/imu/data_raw", 0), a.get("/trifuse/ground_truth", 0)
        mag = a.get("/imu/mag", 0)
        temp = a.get("/imu/temperature", 0)
        if raw < 5000 or truth != raw or not (raw // 40 <= mag <= raw // 30 + 2) \
                or not (raw // 90 <= temp <= raw // 80 + 2):
            fail(f"{d}: unexpected counts {a}")
        print(f"{d.name}: {a}")
    print(f"check_library: {len(sys.argv) - 1} bags agree")


if __name__ == "__main__":
    main()
