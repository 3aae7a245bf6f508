#!/usr/bin/env python3
"""A lifecycle_msgs client speaking rmw_cyclonedds's request/reply mapping, built on
Eclipse Cyclone DDS (Python `cyclonedds`), as `ros2 lifecycle` would drive a managed
node. Each request and reply carries the 16-byte header of that mapping (the last 8
bytes of the client GUID, the sequence number as int32 high, uint32 low).

usage: lifecycle_client.py NODE STEP...
NODE is the node's absolute name (/trifuse). Steps, in order:
  get_state | available | graph | change:ID:LABEL | sleep:S
It also subscribes to NODE/transition_event and to /imu/data_raw. One JSON line per
step: the reply (state, transitions, success) and the imu/data_raw messages received so
far; at the end one line with every transition event. Exits 1 if a call gets no reply."""
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, int32, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_types import Imu


@dataclass
@final
class State(IdlStruct, typename="lifecycle_msgs::msg::dds_::State_"):
    id: uint8
    label: str


@dataclass
@final
class Transition(IdlStruct, typename="lifecycle_msgs::msg::dds_::Transition_"):
    id: uint8
    label: str


@dataclass
@final
class TransitionDescription(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionDescription_"):
    transition: Transition
    start_state: State
    goal_state: State


@dataclass
@final
class TransitionEvent(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionEvent_"):
    timestamp: uint64
    transition: Transition
    start_state: State
    goal_state: State


# Requests and replies of the Cyclone mapping: the header, then the service's fields.
@dataclass
@final
class ChangeStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    transition: Transition


@dataclass
@final
class ChangeStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    success: bool


@dataclass
@final
class GetStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    structure_needs_at_least_one_member: uint8


@dataclass
@final
class GetStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    current_state: State


@dataclass
@final
class GetAvailableTransitionsRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    structure_needs_at_least_one_member: uint8


@dataclass
@final
class GetAvailableTransitionsResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    available_transitions: sequence[TransitionDescription]


def main():
    node, steps = sys.argv[1].strip("/"), sys.argv[2:]
    dp = DomainParticipant(0)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    guid = list(os.urandom(8))
    events = DataReader(dp, Topic(dp, f"rt/{node}/transition_event", TransitionEvent), qos=qos)
    imu = DataReader(dp, Topic(dp, "rt/imu/data_raw", Imu),
                     qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100)))
    got_imu, got_events = 0, []
    services = {}

    def endpoints(service, req_t, resp_t):
        if service not in services:
            services[service] = (
                DataWriter(dp, Topic(dp, f"rq/{node}/{service}Request", req_t), qos=qos),
                DataReader(dp, Topic(dp, f"rr/{node}/{service}Reply", resp_t), qos=qos))
        return services[service]

    # Every endpoint from the start, so discovery has matched them when they are used.
    endpoints("change_state", ChangeStateRequest, ChangeStateResponse)
    endpoints("get_state", GetStateRequest, GetStateResponse)
    endpoints("get_available_transitions", GetAvailableTransitionsRequest,
              GetAvailableTransitionsResponse)
    endpoints("get_transition_graph", GetAvailableTransitionsRequest,
              GetAvailableTransitionsResponse)
    seq = 0

    def call(service, req_t, resp_t, *fields, timeout=10.0):
        nonlocal seq, got_imu
        w, r = endpoints(service, req_t, resp_t)
        seq += 1
        start = time.monotonic()
        next_send = start
        while time.monotonic() - start < timeout:
            # Resend until discovery has matched the server; the node serves each copy
            # once, so the queries only (change_state is sent once matched).
            if time.monotonic() >= next_send:
                if service != "change_state":
                    w.write(req_t(guid, 0, seq, *fields))
                    next_send = time.monotonic() + 1.0
                elif w.get_matched_subscriptions():
                    time.sleep(0.5)  # the reply writer matches us about as soon
                    w.write(req_t(guid, 0, seq, *fields))
                    next_send = float("inf")
            for m in r.take(N=10):
                if isinstance(m, resp_t) and list(m.client_guid) == guid and m.seq_low == seq:
                    return m
            got_imu += len(imu.take(N=1000))
            time.sleep(0.01)
        print(json.dumps({"step": service, "error": "no reply"}), flush=True)
        sys.exit(1)

    for step in steps:
        out = {"step": step}
        if step == "get_state":
            s = call("get_state", GetStateRequest, GetStateResponse, 0).current_state
            out["state"] = [s.id, s.label]
        elif step in ("available", "graph"):
            service = "get_available_transitions" if step == "available" else "get_transition_graph"
            m = call(service, GetAvailableTransitionsRequest, GetAvailableTransitionsResponse, 0)
            out["transitions"] = [[t.transition.id, t.transition.label, t.start_state.label,
                                   t.goal_state.label] for t in m.available_transitions]
        elif step.startswith("change:"):
            _, tid, label = step.split(":", 2)
            m = call("change_state", ChangeStateRequest, ChangeStateResponse,
                     Transition(int(tid), label))
            out["success"] = m.success
        elif step.startswith("sleep:"):
            end = time.monotonic() + float(step[6:])
            while time.monotonic() < end:
                got_imu += len(imu.take(N=1000))
                time.sleep(0.01)
        got_imu += len(imu.take(N=1000))
        got_events += [[e.transition.id, e.transition.label, e.start_state.label, e.goal_state.label]
                       for e in events.take(N=100) if isinstance(e, TransitionEvent)]
        out["imu"] = got_imu
        print(json.dumps(out), flush=True)
    time.sleep(0.3)
    got_events += [[e.transition.id, e.transition.label, e.start_state.label, e.goal_state.label]
                   for e in events.take(N=100) if isinstance(e, TransitionEvent)]
    print(json.dumps({"events": got_events}), flush=True)


if __name__ == "__main__":
    main()
