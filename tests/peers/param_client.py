#!/usr/bin/env python3
"""A ROS 2 parameter client (rcl_interfaces list/get/describe/set) speaking
rmw_cyclonedds's request/reply mapping, built on Eclipse Cyclone DDS (Python): every
request and reply carries a 16-byte header (last 8 bytes of the client GUID, sequence
number high/low) before the service fields. It also watches imu/data_raw (frame_id)
and /rosout.

usage: param_client.py NODE (e.g. /trifuse)
Prints one JSON object with what each call returned; exits 1 on a missing reply."""
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros_types import Imu, Time

P = "rcl_interfaces::msg::dds_::"
S = "rcl_interfaces::srv::dds_::"


@dataclass
@final
class ParameterValue(IdlStruct, typename=P + "ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
@final
class Parameter(IdlStruct, typename=P + "Parameter_"):
    name: str
    value: ParameterValue


@dataclass
@final
class SetParametersResult(IdlStruct, typename=P + "SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
@final
class FloatingPointRange(IdlStruct, typename=P + "FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@dataclass
@final
class IntegerRange(IdlStruct, typename=P + "IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@dataclass
@final
class ParameterDescriptor(IdlStruct, typename=P + "ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange, 1]
    integer_range: sequence[IntegerRange, 1]


@dataclass
@final
class ListParametersResult(IdlStruct, typename=P + "ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


@dataclass
@final
class Log(IdlStruct, typename=P + "Log_"):
    stamp: Time
    level: uint8
    name: str
    msg: str
    file: str
    function: str
    line: uint32


# Request/reply types: the Cyclone header, then the service's fields.
@dataclass
@final
class ListReq(IdlStruct, typename=S + "ListParameters_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    prefixes: sequence[str]
    depth: uint64


@dataclass
@final
class ListResp(IdlStruct, typename=S + "ListParameters_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    result: ListParametersResult


@dataclass
@final
class GetReq(IdlStruct, typename=S + "GetParameters_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    names: sequence[str]


@dataclass
@final
class GetResp(IdlStruct, typename=S + "GetParameters_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    values: sequence[ParameterValue]


@dataclass
@final
class DescReq(IdlStruct, typename=S + "DescribeParameters_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    names: sequence[str]


@dataclass
@final
class DescResp(IdlStruct, typename=S + "DescribeParameters_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    descriptors: sequence[ParameterDescriptor]


@dataclass
@final
class SetReq(IdlStruct, typename=S + "SetParameters_Request_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    parameters: sequence[Parameter]


@dataclass
@final
class SetResp(IdlStruct, typename=S + "SetParameters_Response_"):
    client_guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    results: sequence[SetParametersResult]


GUID = list(os.urandom(8))
QOS = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))


class Service:
    def __init__(self, dp, name, req, resp):
        self.w = DataWriter(dp, Topic(dp, f"rq/{name}Request", req), qos=QOS)
        self.r = DataReader(dp, Topic(dp, f"rr/{name}Reply", resp), qos=QOS)
        self.req, self.resp, self.seq, self.name = req, resp, 0, name

    def call(self, timeout=10.0, **fields):
        self.seq += 1
        start = time.monotonic()
        next_send = start
        while time.monotonic() - start < timeout:
            # Resend until discovery has matched (a request sent before is lost).
            if time.monotonic() >= next_send:
                self.w.write(self.req(client_guid=GUID, seq_high=0, seq_low=self.seq, **fields))
                next_send = time.monotonic() + 1.0
            for m in self.r.take(N=10):
                if isinstance(m, self.resp) and list(m.client_guid) == GUID and m.seq_low == self.seq:
                    return m
            time.sleep(0.01)
        print(json.dumps({"error": f"no reply from {self.name}"}), flush=True)
        sys.exit(1)


def value(t, **kw):
    base = dict(type=t, bool_value=False, integer_value=0, double_value=0.0, string_value="",
                byte_array_value=[], bool_array_value=[], integer_array_value=[],
                double_array_value=[], string_array_value=[])
    base.update(kw)
    return ParameterValue(**base)


def plain(v):
    return {1: v.bool_value, 2: v.integer_value, 3: v.double_value, 4: v.string_value,
            7: list(v.integer_array_value), 8: list(v.double_array_value)}.get(v.type)


def main():
    node = sys.argv[1].strip("/")
    dp = DomainParticipant(0)
    raw = DataReader(dp, Topic(dp, "rt/imu/data_raw", Imu),
                     qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(50)))
    rosout = DataReader(dp, Topic(dp, "rt/rosout", Log),
                        qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100)))
    lst = Service(dp, f"{node}/list_parameters", ListReq, ListResp)
    get = Service(dp, f"{node}/get_parameters", GetReq, GetResp)
    desc = Service(dp, f"{node}/describe_parameters", DescReq, DescResp)
    st = Service(dp, f"{node}/set_parameters", SetReq, SetResp)
    out = {}
    out["list"] = list(lst.call(prefixes=[], depth=0).result.names)
    names = ["frame_id", "gyro_range_dps", "mounting_rpy_deg", "no_such_parameter"]
    out["get"] = dict(zip(names, [[v.type, plain(v)] for v in get.call(names=names).values]))
    d = desc.call(names=["gyro_offset_window_s", "frame_id"]).descriptors
    out["describe"] = [{"name": x.name, "type": x.type, "description": x.description,
                        "constraints": x.additional_constraints, "read_only": x.read_only,
                        "float_range": [[r.from_value, r.to_value] for r in x.floating_point_range]}
                       for x in d]
    sets = [Parameter("frame_id", value(4, string_value="base_imu")),
            Parameter("orientation_stddev", value(3, double_value=-1.0)),
            Parameter("baud", value(2, integer_value=115200)),
            Parameter("no_such_parameter", value(1, bool_value=True)),
            Parameter("mounting_rpy_deg", value(7, integer_array_value=[0, 0, 0]))]
    out["set"] = [[r.successful, r.reason] for r in st.call(parameters=sets).results]
    out["get_after"] = plain(get.call(names=["frame_id"]).values[0])
    # Messages after the set carry the new frame_id; /rosout has the change.
    deadline = time.monotonic() + 5.0
    seen_frames, logs = set(), []
    while time.monotonic() < deadline and ("base_imu" not in seen_frames or not any(
            "frame_id" in l for l in logs)):
        for m in raw.take(N=50):
            if isinstance(m, Imu):
                seen_frames.add(m.header.frame_id)
        for m in rosout.take(N=50):
            if isinstance(m, Log):
                logs.append(m.msg)
        time.sleep(0.01)
    out["frame_ids_seen"] = sorted(seen_frames)
    out["rosout"] = logs
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
