#!/usr/bin/env python3
"""Loss and latency of peers' received messages against the bag of the same run.

usage: qos_figures.py BAG.mcap LABEL=PEER.jsonl [LABEL=PEER.jsonl ...]
For each peer and topic (imu/data_raw, imu/data): the share of the bag's messages it did
not receive, counted from its first received message on (discovery takes the first ones),
and the p50 / p99 of (receive time - header stamp) in ms. Prints a markdown table."""
import json
import sys

from mcap_ros2.reader import read_ros2_messages


def main():
    bag, peers = sys.argv[1], sys.argv[2:]
    stamps = {"data_raw": [], "data": []}
    for m in read_ros2_messages(bag):
        t = m.channel.topic
        for k in stamps:
            if t.endswith("/imu/" + k):
                s = m.ros_msg.header.stamp
                stamps[k].append(s.sec * 10**9 + s.nanosec)
    print("| reader | topic | received | lost after the first | latency p50 / p99 (ms) |")
    print("|---|---|---|---|---|")
    for spec in peers:
        label, path = spec.split("=", 1)
        got = {"data_raw": {}, "data": {}}
        for line in open(path):
            g = json.loads(line)
            k = g["topic"].split("imu/", 1)[1]
            if k in got:
                got[k][g["sec"] * 10**9 + g["nanosec"]] = g["recv_ns"]
        for k, all_stamps in stamps.items():
            r = got[k]
            if not r:
                print(f"| {label} | imu/{k} | 0 | - | - |")
                continue
            first = min(r)
            expected = [s for s in all_stamps if s >= first]
            lost = sum(1 for s in expected if s not in r)
            lat = sorted((r[s] - s) / 1e6 for s in r)
            p = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]
            print(f"| {label} | imu/{k} | {len(r)} | {lost} of {len(expected)} ({100.0 * lost / max(1, len(expected)):.2f} %) | {p(0.5):.2f} / {p(0.99):.2f} |")


if __name__ == "__main__":
    main()
