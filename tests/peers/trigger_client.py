#!/usr/bin/env python3
"""A std_srvs/Trigger client speaking rmw_cyclonedds's request/reply mapping, built on
Eclipse Cyclone DDS (Python `cyclonedds`): each request and reply carries a 16-byte
header (the last 8 bytes of the client GUID, then the sequence number as int32 high,
uint32 low) before the Trigger fields, on topics rq/<service>Request, rr/<service>Reply.

usage: trigger_client.py SERVICE TIMEOUT_S [SERVICE TIMEOUT_S ...]
SERVICE is the absolute service name (e.g. /trifuse/reset). Calls each in turn and
prints one JSON line per call: {"service", "success", "message", "seconds"}; exits 1 if
a call gets no reply in time."""
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, int32, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
@final
class Trigger_Request_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    structure_needs_at_least_one_member: uint8


@dataclass
@final
class Trigger_Response_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    success: bool
    message: str


def main():
    args = sys.argv[1:]
    dp = DomainParticipant(0)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    guid = list(os.urandom(8))
    for i in range(0, len(args), 2):
        service, timeout = args[i].strip("/"), float(args[i + 1])
        w = DataWriter(dp, Topic(dp, f"rq/{service}Request", Trigger_Request_), qos=qos)
        r = DataReader(dp, Topic(dp, f"rr/{service}Reply", Trigger_Response_), qos=qos)
        seq = i // 2 + 1
        start = time.monotonic()
        reply = None
        next_send = start
        # Resend until discovery has matched the server (a request sent before that is
        # lost); the server answers each request, so take the first reply to our seq.
        while reply is None and time.monotonic() - start < timeout:
            if time.monotonic() >= next_send:
                w.write(Trigger_Request_(guid, 0, seq, 0))
                next_send = time.monotonic() + 1.0
                seq_sent = seq
            for m in r.take(N=10):
                if isinstance(m, Trigger_Response_) and list(m.client_guid) == guid \
                        and m.seq_low == seq_sent:
                    reply = m
            time.sleep(0.01)
        if reply is None:
            print(json.dumps({"service": "/" + service, "error": "no reply"}), flush=True)
            sys.exit(1)
        print(json.dumps({"service": "/" + service, "success": reply.success,
                          "message": reply.message,
                          "seconds": round(time.monotonic() - start, 3)}), flush=True)


if __name__ == "__main__":
    main()
