#!/usr/bin/env python3
"""Eclipse Cyclone DDS peer for /diagnostics (diagnostic_msgs/DiagnosticArray, reliable):
takes every report for SECONDS and prints one JSON object: the number of reports per
status name, the levels and messages seen, and the last values of the board status.

usage: diag_sub.py SECONDS"""
import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_types import DiagnosticArray


def main():
    seconds = float(sys.argv[1])
    dp = DomainParticipant(0)
    r = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray),
                   qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100)))
    print("ready", flush=True)
    end = time.monotonic() + seconds
    counts, levels, messages, last = {}, [], [], {}
    while time.monotonic() < end:
        for m in r.take(N=50):
            if not isinstance(m, DiagnosticArray):
                continue
            for s in m.status:
                counts[s.name] = counts.get(s.name, 0) + 1
                if s.name == "trifuse: board":
                    levels.append(s.level)
                    messages.append(s.message)
                    last = {kv.key: kv.value for kv in s.values}
        time.sleep(0.01)
    print(json.dumps({"counts": counts, "levels": levels, "messages": messages, "last": last}), flush=True)


if __name__ == "__main__":
    main()
