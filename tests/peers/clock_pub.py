#!/usr/bin/env python3
"""Publishes /clock (rosgraph_msgs/Clock) like a simulator: 200 Hz, sim time starting at
1000 s and running at wall speed, with a jump back by 100 s at 4 s and forward by 500 s
at 7 s of wall time. usage: clock_pub.py SECONDS"""
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from ros_types import Clock, Time


def main():
    seconds = float(sys.argv[1])
    dp = DomainParticipant(0)
    w = DataWriter(dp, Topic(dp, "rt/clock", Clock), qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1)))
    print("ready", flush=True)
    start = time.monotonic()
    while True:
        t = time.monotonic() - start
        if t > seconds:
            break
        sim = 1000.0 + t - (100.0 if t >= 4.0 else 0.0) + (500.0 if t >= 7.0 else 0.0)
        sec = int(sim)
        w.write(Clock(clock=Time(sec=sec, nanosec=int((sim - sec) * 1e9))))
        time.sleep(0.005)


if __name__ == "__main__":
    main()
