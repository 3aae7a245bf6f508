#!/usr/bin/env python3
"""Real Zenoh peers (PyPI `eclipse-zenoh`, the Zenoh of rmw_zenoh on Jazzy and Kilted)
for trifuse's rmw_zenoh mapping. Each role knows rmw_zenoh's keys by itself: the type
hashes below are written here (from the rosidl type descriptions of ROS 2 Jazzy), not
taken from trifuse, and the CDR is decoded by the small reader in this file.

usage:
  zenoh_peer.py router LISTEN SECONDS [--config FILE]
      a Zenoh router (rmw_zenohd's role) listening on LISTEN (e.g. tcp/127.0.0.1:7447)
  zenoh_peer.py sub OUT.jsonl SECONDS --connect EP [--config FILE] [--domain N]
      subscribes to imu/data_raw, imu/data, imu/mag, imu/temperature on their exact data
      keys; one JSON line per message (the fields cyclone_sub.py writes); checks every
      attachment (33 bytes: seq, time, GID) and that seq counts up by one per publisher
  zenoh_peer.py liveliness OUT.json SECONDS --connect EP
      the @ros2_lv tokens seen (history included)
  zenoh_peer.py clock SECONDS --connect EP
      publishes /clock (rosgraph_msgs/Clock) at 100 Hz from 1000 s, sim time at wall rate
  zenoh_peer.py driver SECONDS --connect EP
      another IMU driver (motion.py's motion): imu/data_raw at 200 Hz and imu/mag at
      50 Hz on Zenoh, and takes imu/data (from `trifuse filter --transport zenoh`);
      prints what imu_pub.py prints (sent, received, the largest error after 2 s)
  zenoh_peer.py query --connect EP --node /trifuse [--param NAME]
      waits for the node's SS token, gets NAME (default frame_id) with
      ~/get_parameters and calls ~/reset (std_srvs/Trigger); prints one JSON object
A role prints 'ready' once declared; the summary goes to stdout as JSON."""
import json
import math
import struct
import sys
import time

import zenoh

HASH = {
    "sensor_msgs/msg/Imu": "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    "sensor_msgs/msg/MagneticField": "RIHS01_e80f32f56a20486c9923008fc1a1db07bbb273cbbf6a5b3bfa00835ee00e4dff",
    "sensor_msgs/msg/Temperature": "RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8",
    "std_srvs/srv/Trigger": "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f",
    "rosgraph_msgs/msg/Clock": "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    "rcl_interfaces/srv/GetParameters": "RIHS01_bf9803d5c74cf989a5de3e0c2e99444599a627c7ff75f97b8c05b01003675cbc",
    "rcl_interfaces/srv/SetParameters": "RIHS01_56eed9a67e169f9cb6c1f987bc88f868c14a8fc9f743a263bc734c154015d7e0",
}


def dds(ros_type):
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def key(domain, name, ros_type):
    return f"{domain}/{name.strip('/')}/{dds(ros_type)}/{HASH[ros_type]}"


class Cdr:
    """XCDR1 little-endian reader: alignment counts from the body (after the 4-byte
    encapsulation header)."""

    def __init__(self, b):
        if b[:2] != b"\x00\x01":
            raise ValueError(f"not little-endian CDR: {b[:4].hex()}")
        self.b, self.p = b, 4

    def align(self, n):
        off = (self.p - 4) % n
        if off:
            self.p += n - off

    def take(self, fmt, size):
        self.align(size)
        v = struct.unpack_from("<" + fmt, self.b, self.p)[0]
        self.p += size
        return v

    def u8(self):
        v = self.b[self.p]
        self.p += 1
        return v

    def i32(self):
        return self.take("i", 4)

    def u32(self):
        return self.take("I", 4)

    def i64(self):
        return self.take("q", 8)

    def f64(self):
        return self.take("d", 8)

    def string(self):
        n = self.u32()
        s = self.b[self.p:self.p + n - 1].decode()
        self.p += n
        return s

    def f64s(self, n):
        return [self.f64() for _ in range(n)]

    def header(self):
        return self.i32(), self.u32(), self.string()


def imu(c):
    sec, ns, frame = c.header()
    return dict(sec=sec, nanosec=ns, frame_id=frame, orientation=c.f64s(4),
                orientation_covariance=c.f64s(9), angular_velocity=c.f64s(3),
                angular_velocity_covariance=c.f64s(9), linear_acceleration=c.f64s(3),
                linear_acceleration_covariance=c.f64s(9))


def mag(c):
    sec, ns, frame = c.header()
    return dict(sec=sec, nanosec=ns, frame_id=frame, magnetic_field=c.f64s(3),
                magnetic_field_covariance=c.f64s(9))


def temperature(c):
    sec, ns, frame = c.header()
    return dict(sec=sec, nanosec=ns, frame_id=frame, temperature=c.f64(), variance=c.f64())


def attachment(att):
    """(seq, time_ns, gid) of an rmw_zenoh attachment, or a reason it is not one."""
    if att is None:
        return "no attachment"
    a = att.to_bytes()
    if len(a) != 33 or a[16] != 16:
        return f"attachment of {len(a)} bytes: {a.hex()}"
    seq, t = struct.unpack_from("<qq", a, 0)
    return seq, t, a[17:]


def cdr_string(s):
    b = s.encode() + b"\x00"
    out = struct.pack("<I", len(b)) + b
    return out + b"\x00" * (-len(out) % 4)


def open_session(args, mode):
    conf = zenoh.Config.from_file(opt(args, "--config")) if opt(args, "--config") else zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    ep = opt(args, "--connect")
    if ep:
        conf.insert_json5("connect/endpoints", json.dumps([ep]))
    return zenoh.open(conf)


def opt(args, name, default=None):
    return args[args.index(name) + 1] if name in args else default


def router(args):
    listen, seconds = args[0], float(args[1])
    conf = zenoh.Config.from_file(opt(args, "--config")) if opt(args, "--config") else zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([listen]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf):
        print("ready", flush=True)
        time.sleep(seconds)


def sub(args):
    out, seconds = args[0], float(args[1])
    domain = int(opt(args, "--domain", "0"))
    topics = [("/imu/data_raw", "sensor_msgs/msg/Imu", imu), ("/imu/data", "sensor_msgs/msg/Imu", imu),
              ("/imu/mag", "sensor_msgs/msg/MagneticField", mag),
              ("/imu/temperature", "sensor_msgs/msg/Temperature", temperature)]
    bad, last_seq, gaps, n = [], {}, 0, 0
    try:
        session = open_session(args, "client")
    except Exception as e:  # a router that refuses us (TLS, password): nothing to receive
        print("ready", flush=True)
        open(out, "w").close()
        # The summary comes after the same window as a subscriber's (and never in the
        # same read as "ready").
        time.sleep(seconds)
        print(json.dumps({"received": 0, "refused": str(e)[:300]}), flush=True)
        return
    with session as s, open(out, "w") as f:
        subs = [(name, decode, s.declare_subscriber(key(domain, name, ty))) for name, ty, decode in topics]
        # /diagnostics, any hash: does the node report its Zenoh link there?
        diag = s.declare_subscriber(f"{domain}/diagnostics/**")
        zenoh_status = []
        print("ready", flush=True)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            got = False
            for name, decode, sb in subs:
                smp = sb.try_recv()
                while smp is not None:
                    got = True
                    a = attachment(smp.attachment)
                    if isinstance(a, str):
                        bad.append(f"{name}: {a}")
                    else:
                        seq, _, gid = a
                        prev = last_seq.get(gid)
                        if prev is not None and seq != prev + 1:
                            gaps += 1
                        last_seq[gid] = seq
                    d = decode(Cdr(smp.payload.to_bytes()))
                    d["topic"] = name.lstrip("/")
                    f.write(json.dumps(d) + "\n")
                    n += 1
                    smp = sb.try_recv()
            d = diag.try_recv()
            while d is not None:
                b = d.payload.to_bytes()
                i = b.find(b"trifuse: zenoh")
                if i >= 0:
                    # The status's message follows its name (both CDR strings).
                    c = Cdr(b)
                    c.p = i - 4
                    c.string()
                    zenoh_status.append(c.string())
                d = diag.try_recv()
            if not got:
                time.sleep(0.002)
    print(json.dumps({"received": n, "bad_attachments": bad[:5], "publishers": len(last_seq),
                      "seq_gaps": gaps, "zenoh_status": zenoh_status[-1:]}), flush=True)


def liveliness(args):
    out, seconds = args[0], float(args[1])
    tokens = []
    with open_session(args, "client") as s:
        ls = s.liveliness().declare_subscriber("@ros2_lv/**", history=True)
        print("ready", flush=True)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            smp = ls.try_recv()
            if smp is None:
                time.sleep(0.01)
                continue
            if smp.kind == zenoh.SampleKind.PUT:
                tokens.append(str(smp.key_expr))
    with open(out, "w") as f:
        json.dump(tokens, f)
    print(json.dumps({"tokens": len(tokens)}), flush=True)


class CdrOut:
    """XCDR1 little-endian writer (alignment from the body)."""

    def __init__(self):
        self.b = bytearray(b"\x00\x01\x00\x00")

    def put(self, fmt, size, v):
        self.b += b"\x00" * (-(len(self.b) - 4) % size)
        self.b += struct.pack("<" + fmt, v)

    def header(self, sec, ns, frame):
        self.put("i", 4, sec)
        self.put("I", 4, ns)
        f = frame.encode() + b"\x00"
        self.put("I", 4, len(f))
        self.b += f

    def f64s(self, vs):
        for v in vs:
            self.put("d", 8, v)


def driver(args):
    from motion import RATE, W, rotate_inv, truth
    seconds = float(args[0])
    gid = bytes(range(32, 48))
    t0, sent, got, errors, same = 1.8e9, 0, 0, [], True
    with open_session(args, "client") as s:
        p_raw = s.declare_publisher(key(0, "/imu/data_raw", "sensor_msgs/msg/Imu"))
        p_mag = s.declare_publisher(key(0, "/imu/mag", "sensor_msgs/msg/MagneticField"))
        r_out = s.declare_subscriber(key(0, "/imu/data", "sensor_msgs/msg/Imu"))
        print("ready", flush=True)
        time.sleep(1.0)
        start, k = time.monotonic(), 0

        def take():
            nonlocal got, same
            smp = r_out.try_recv()
            while smp is not None:
                m = imu(Cdr(smp.payload.to_bytes()))
                got += 1
                ts = m["sec"] + m["nanosec"] * 1e-9 - t0
                qt = truth(ts)
                x, y, z, w = m["orientation"]
                dot = abs(w * qt[0] + x * qt[1] + y * qt[2] + z * qt[3])
                if ts > 2.0:
                    errors.append(math.degrees(2 * math.acos(min(1.0, dot))))
                if m["frame_id"] != "other_imu" or abs(m["linear_acceleration"][2]
                                                       - rotate_inv(qt, (0, 0, 9.81))[2]) > 1e-9:
                    same = False
                smp = r_out.try_recv()

        while time.monotonic() - start < seconds:
            t = k / RATE
            q = truth(t)
            stamp = t0 + t
            sec = int(stamp)
            ns = int(round((stamp - sec) * 1e9))
            c = CdrOut()
            c.header(sec, ns, "other_imu")
            c.f64s([0.0, 0.0, 0.0, 0.0] + [-1.0] + [0.0] * 8)
            c.f64s(list(rotate_inv(q, (0.0, 0.0, W))) + [0.0] * 9)
            c.f64s(list(rotate_inv(q, (0.0, 0.0, 9.81))) + [0.0] * 9)
            sent += 1
            att = struct.pack("<qq", sent, time.time_ns()) + b"\x10" + gid
            p_raw.put(bytes(c.b), attachment=att)
            if k % 4 == 0:
                c = CdrOut()
                c.header(sec, ns, "other_imu")
                c.f64s(list(rotate_inv(q, (0.0, 2.0e-5, -4.3e-5))) + [0.0] * 9)
                p_mag.put(bytes(c.b), attachment=struct.pack("<qq", k // 4 + 1, time.time_ns()) + b"\x10" + gid[::-1])
            take()
            k += 1
            time.sleep(max(0.0, start + k / RATE - time.monotonic()))
        time.sleep(0.3)
        take()
    print(json.dumps({"sent": sent, "received": got, "scored": len(errors),
                      "max_error_deg": max(errors) if errors else None, "same_fields": same}), flush=True)


def clock(args):
    seconds = float(args[0])
    gid = bytes(range(16, 32))
    with open_session(args, "client") as s:
        pub = s.declare_publisher(key(0, "/clock", "rosgraph_msgs/msg/Clock"))
        print("ready", flush=True)
        start, seq = time.monotonic(), 0
        while time.monotonic() - start < seconds:
            t = 1000.0 + (time.monotonic() - start)
            seq += 1
            sec = int(t)
            body = b"\x00\x01\x00\x00" + struct.pack("<iI", sec, int((t - sec) * 1e9))
            pub.put(body, attachment=struct.pack("<qq", seq, time.time_ns()) + b"\x10" + gid)
            time.sleep(0.01)


def call(s, service_key, body, gid):
    """One rmw_zenoh service call: the query's attachment is (seq, time, client GID)."""
    att = struct.pack("<qq", 1, time.time_ns()) + b"\x10" + gid
    for reply in s.get(service_key, payload=b"\x00\x01\x00\x00" + body, attachment=att, timeout=10.0):
        if reply.ok is None:
            raise RuntimeError(f"{service_key}: error reply {reply.err.payload.to_bytes()!r}")
        a = attachment(reply.ok.attachment)
        if isinstance(a, str) or a[0] != 1 or a[2] != gid:
            raise RuntimeError(f"{service_key}: reply attachment {a}")
        return Cdr(reply.ok.payload.to_bytes())
    raise RuntimeError(f"{service_key}: no reply")


def query(args):
    node = opt(args, "--node", "/trifuse")
    param = opt(args, "--param", "frame_id")
    domain = int(opt(args, "--domain", "0"))
    gid = bytes(range(16))
    with open_session(args, "client") as s:
        print("ready", flush=True)
        # The server's SS token says the service exists (rclcpp's wait_for_service).
        ss = f"@ros2_lv/{domain}/*/*/*/SS/**"
        deadline = time.monotonic() + 20
        seen = False
        while time.monotonic() < deadline and not seen:
            for r in s.liveliness().get(ss, timeout=2.0):
                if r.ok is not None and node.replace("/", "%") + "%reset/" in str(r.ok.key_expr):
                    seen = True
            if not seen:
                time.sleep(0.2)
        if not seen:
            raise RuntimeError(f"no SS token for {node}/reset")
        c = call(s, key(domain, node + "/get_parameters", "rcl_interfaces/srv/GetParameters"),
                 struct.pack("<I", 1) + cdr_string(param), gid)
        count = c.u32()
        ptype, value = c.u8(), None
        c.u8()  # bool_value
        c.i64()
        c.f64()
        s_value = c.string()
        value = s_value if ptype == 4 else ptype
        c = call(s, key(domain, node + "/reset", "std_srvs/srv/Trigger"), b"\x00", gid)
        success = bool(c.u8())
        message = c.string()
        # ~/set_parameters: frame_id := "zenoh_imu" (a ParameterValue of type STRING, the
        # other members empty), then read it back.
        def text(b, t):
            b += b"\x00" * (-len(b) % 4)
            t = t.encode() + b"\x00"
            b += struct.pack("<I", len(t)) + t

        body = bytearray(struct.pack("<I", 1))
        text(body, "frame_id")
        body += bytes([4, 0])                      # type STRING, bool_value
        body += b"\x00" * (-len(body) % 8)          # int64 alignment (body offsets)
        body += struct.pack("<qd", 0, 0.0)
        text(body, "zenoh_imu")
        body += b"\x00" * (-len(body) % 4)
        body += struct.pack("<IIIII", 0, 0, 0, 0, 0)  # the five arrays
        c = call(s, key(domain, node + "/set_parameters", "rcl_interfaces/srv/SetParameters"),
                 bytes(body), gid)
        results = [(bool(c.u8()), c.string()) for _ in range(c.u32())]
        c = call(s, key(domain, node + "/get_parameters", "rcl_interfaces/srv/GetParameters"),
                 struct.pack("<I", 1) + cdr_string(param), gid)
        c.u32()
        c.u8()
        c.u8()
        c.i64()
        c.f64()
        after = c.string()
    print(json.dumps({"values": count, "type": ptype, "value": value,
                      "reset": {"success": success, "message": message},
                      "set": results, "after": after}), flush=True)


if __name__ == "__main__":
    role, rest = sys.argv[1], sys.argv[2:]
    {"router": router, "sub": sub, "liveliness": liveliness, "query": query, "clock": clock,
     "driver": driver}[role](rest)
