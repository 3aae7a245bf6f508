#!/usr/bin/env python3
"""Firmware in the loop, protocol v2 (firmware/PROTOCOL.md, "Protocol v2").

Runs build/harness on the ATmega328P ELF (simavr's ATmega8 UART model is broken, see
README.md) with a stimulus written here, opens the harness's pty and speaks v2 with its
own COBS/CRC code (Python standard library only). Three harness runs:

  1 main    (-E eeprom with a serial, no config)  a GET_INFO, b SET_RATE, c SET_RANGE_FILTER,
            d SELF_TEST pass + BUSY, auto-null, e command storm, h line budget,
            f configuration in EEPROM across a RESET
  2 -F      (-E the same file, 1.5 s stimulus)  f configuration across harness runs,
            d SELF_TEST fails, magnetometer rate at SET_MAG_RATE 2, watchdog reset when
            data ready stops (end of the stimulus)
  3 -S      (fresh EEPROM)      g the ADC's SPI stalls: watchdog reset, cause 3

Time-outs and rates use simulated time: the sample_clock of the data frames (Timer1,
1 843 200 ticks/s). Prints a summary per run and exits non-zero on any failure.
usage: python3 sim/fil_v2.py [--keep DIR]
"""
import os
import random
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import tty

FW = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HARNESS = os.path.join(FW, "build", "harness")
ELF = os.path.join(FW, "build", "trifuse-atmega328p.elf")
TICKS = 1843200  # sample_clock ticks per second (F_CPU / 8)
LINE_BITS_PER_S = 460800

GET_INFO, SET_RATE, SET_RANGE_FILTER, SELF_TEST, GYRO_AUTONULL, SET_MAG_RATE, RESET = range(1, 8)
ACK, UNKNOWN_COMMAND, BAD_ARGUMENT, BUSY, EEPROM_FAIL = range(5)
ST_TX_OVERFLOW, ST_BUSY = 0x04, 0x80
LONG_TIMEOUT_MS = 200  # the host's retry time-out for SELF_TEST and GYRO_AUTONULL (PROTOCOL.md)
RESULT_NAMES = {0: "ACK", 1: "UNKNOWN_COMMAND", 2: "BAD_ARGUMENT", 3: "BUSY", 4: "EEPROM"}

# Stimulus at the +-300 deg/s scale: constant gyro words (x4 saturates y), the line
# number in the temperature word (so time alignment can be seen), constant rest.
GYRO = (1000, -3000, 50)
SERIAL = 1042

failures = []


def fail(msg):
    failures.append(msg)
    print("  FAIL " + msg, flush=True)


def check(cond, msg):
    if not cond:
        fail(msg)
    return cond


# ---- wire format ------------------------------------------------------------------
def crc16(data):
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(b)
    out.append(len(block) + 1)
    out += block
    return bytes(out) + b"\x00"


def cobs_decode(coded):
    out, i = bytearray(), 0
    while i < len(coded):
        code = coded[i]
        if code == 0 or i + code > len(coded):
            return None
        out += coded[i + 1:i + code]
        i += code
        if i < len(coded) and code != 0xFF:
            out.append(0)
    return bytes(out)


def command_wire(seq, cmd, arg, kind=0x43):
    body = struct.pack("<BBBH", kind, seq, cmd, arg)
    return cobs_encode(body + struct.pack("<H", crc16(body)))


def arg_ok(cmd, arg):
    if cmd in (GET_INFO, SELF_TEST, GYRO_AUTONULL, RESET):
        return arg == 0
    if cmd == SET_RATE:
        return arg & 0xFF00 == 0 and arg != 0
    if cmd == SET_RANGE_FILTER:
        return arg & 0xF8F8 == 0 and (arg >> 8) & 7 in (1, 2, 4) and arg & 7 <= 6
    if cmd == SET_MAG_RATE:
        return arg <= 3
    return False


class Data:
    def __init__(self, p):
        v = struct.unpack("<BBHI3H3HHHB3H3HH", p)
        self.version, self.status, self.counter, self.clock = v[0:4]
        self.gyro, self.accel = v[4:7], v[7:10]
        self.temp, self.diag, self.mag_counter = v[10:13]

    @property
    def cause(self):
        return (self.status >> 5) & 3


class Reply:
    FIELDS = ("kind seq command result smpl_prd sens_avg mag_rate flags protocol mcu firmware "
              "build_id serial detail crc").split()

    def __init__(self, p):
        for k, v in zip(self.FIELDS, struct.unpack("<BBBBHHBBBBHIIHH", p)):
            setattr(self, k, v)
        self.raw = p

    def config(self):
        return (self.smpl_prd, self.sens_avg, self.mag_rate)

    def __repr__(self):
        return (f"reply(seq {self.seq} cmd {self.command} {RESULT_NAMES.get(self.result, self.result)} "
                f"smpl 0x{self.smpl_prd:04x} sens 0x{self.sens_avg:04x} mag {self.mag_rate} flags {self.flags} "
                f"detail 0x{self.detail:04x})")


def s14(w):
    w &= 0x3FFF
    return w - 0x4000 if w & 0x2000 else w


def write_stimulus(path, seconds):
    with open(path, "w") as f:
        for i in range(int(seconds * 819.2)):
            g = [0x8000 | (x & 0x3FFF) for x in GYRO]
            w = g + [0x8001, 0x8002, 0x8000 | 396, 0x8000 | (i % 2048), 0,
                     32858, 35468, 27768, 32838, 30268, 37868]
            f.write(" ".join(map(str, w)) + "\n")


def bss_end():
    out = subprocess.run(["avr-nm", ELF], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        if line.endswith(" _end"):
            return "%x" % (int(line.split()[0], 16) & 0xFFFF)
    raise SystemExit("no _end in " + ELF)


# ---- one harness run ------------------------------------------------------------------
class Pending:
    def __init__(self, seq, cmd, arg, kind, wire, board):
        self.seq, self.cmd, self.arg, self.kind, self.wire = seq, cmd, arg, kind, wire
        self.first_reply_index = len(board.replies)
        self.sent_ms = board.sim_ms
        self.sent_wall = time.time()
        self.attempts = 1


class Board:
    def __init__(self, name, tmp, stimulus, seconds, extra):
        self.name = name
        self.link = os.path.join(tmp, name + ".pty")
        self.log_out = open(os.path.join(tmp, name + ".out"), "w+")
        self.log_err = open(os.path.join(tmp, name + ".err"), "w+")
        cmd = [HARNESS, "-f", ELF, "-s", stimulus, "-t", str(seconds), "-l", self.link, "-e", bss_end()] + extra
        print(f"run {name}: {' '.join(os.path.relpath(c, FW) if c.startswith(FW) else c for c in cmd)}", flush=True)
        self.proc = subprocess.Popen(cmd, stdout=self.log_out, stderr=self.log_err)
        t0 = time.time()
        while not os.path.exists(self.link):
            if time.time() - t0 > 10 or self.proc.poll() is not None:
                raise SystemExit(f"harness did not start: {open(self.log_err.name).read()}")
            time.sleep(0.01)
        self.fd = os.open(self.link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.wall0 = time.time()
        self.chunk = bytearray()
        self.out = bytearray()
        self.replies = []
        self.frames = self.lost = self.crc_errors = self.framing_errors = self.tx_overflow = 0
        self.nacks = self.retries = self.cmds_sent = 0
        self.boots = 0
        self.bytes_in = 0
        self.last = None  # last data frame
        self.last_clock = None
        self.sim_ticks = 0
        self.next_seq = 0
        self.on_data = None  # optional callback per data frame
        self.versions = set()
        self.closed = False

    @property
    def sim_ms(self):
        return self.sim_ticks * 1000.0 / TICKS

    # -- receive --
    def _data(self, d):
        self.frames += 1
        self.versions.add(d.version)
        if self.last is not None:
            expect = (self.last.counter + 1) & 0xFFFF
            if d.counter != expect:
                if d.counter == 0 and d.clock < 2 * TICKS:
                    self.boots += 1  # a new start: Timer1 and the counter begin again
                else:
                    self.lost += (d.counter - expect) & 0xFFFF
        if d.status & ST_TX_OVERFLOW:
            self.tx_overflow += 1
        if self.last_clock is not None:
            step = (d.clock - self.last_clock) & 0xFFFFFFFF
            self.sim_ticks += step if step < 10 * TICKS else 0
        self.last_clock = d.clock
        self.last = d
        if self.on_data:
            self.on_data(d)

    def _frame(self, chunk):
        if not chunk:
            self.framing_errors += 1
            return
        if len(chunk) >= 40:
            p = cobs_decode(bytes(chunk[-40:]))
            if p and len(p) == 39 and p[0] in (1, 2) and crc16(p[:37]) == p[37] | p[38] << 8:
                self._data(Data(p))
                return
        if len(chunk) >= 27:
            p = cobs_decode(bytes(chunk[-27:]))
            if p and len(p) == 26 and p[0] == 0x52 and crc16(p[:24]) == p[24] | p[25] << 8:
                r = Reply(p)
                r.sim_ms = self.sim_ms
                self.replies.append(r)
                if r.result != ACK:
                    self.nacks += 1
                return
        self.crc_errors += 1

    def pump(self, timeout=0.005):
        if self.closed:
            time.sleep(timeout)
            return
        w = [self.fd] if self.out else []
        r, w, _ = select.select([self.fd], w, [], timeout)
        if w:
            try:
                n = os.write(self.fd, self.out[:4096])
                del self.out[:n]
            except BlockingIOError:
                pass
        if r:
            try:
                data = os.read(self.fd, 65536)
            except BlockingIOError:
                return
            except OSError:
                self.closed = True
                return
            self.bytes_in += len(data)
            for b in data:
                if b == 0:
                    self._frame(self.chunk)
                    self.chunk = bytearray()
                else:
                    self.chunk.append(b)

    def wait_ms(self, ms, wall_cap=None):
        target = self.sim_ms + ms
        t0 = time.time()
        cap = wall_cap if wall_cap is not None else 2.0 + ms / 100.0
        while self.sim_ms < target and time.time() - t0 < cap:
            self.pump()

    def wait_for(self, pred, wall_cap=5.0):
        """Pumps until pred(data frame) holds for a new frame; returns it or None."""
        found = []
        old = self.on_data

        def cb(d):
            if old:
                old(d)
            if not found and pred(d):
                found.append(d)
        self.on_data = cb
        t0 = time.time()
        while not found and time.time() - t0 < wall_cap:
            self.pump()
        self.on_data = old
        return found[0] if found else None

    def collect(self, n, wall_cap=10.0):
        got = []
        old = self.on_data

        def cb(d):
            if old:
                old(d)
            got.append(d)
        self.on_data = cb
        t0 = time.time()
        while len(got) < n and time.time() - t0 < wall_cap:
            self.pump()
        self.on_data = old
        return got

    # -- send --
    def take_seq(self):
        s = self.next_seq
        self.next_seq = (s + 1) & 0xFF
        return s

    def send(self, cmd, arg=0, seq=None, kind=0x43):
        if seq is None:
            seq = self.take_seq()
        wire = command_wire(seq, cmd, arg, kind)
        self.out += wire
        self.cmds_sent += 1
        return Pending(seq, cmd, arg, kind, wire, self)

    def resend(self, p):
        self.out += p.wire
        self.retries += 1
        p.attempts += 1
        p.sent_ms = self.sim_ms
        p.sent_wall = time.time()

    def reply_to(self, p):
        for r in self.replies[p.first_reply_index:]:
            if r.seq == p.seq and r.command == p.cmd:
                return r
        return None

    def wait_reply(self, p, timeout_ms=50, retries=5, wall_retry=0.5):
        """The spec's host rule: no reply after 50 ms -> the same frame again, up to 5 times."""
        while True:
            r = self.reply_to(p)
            if r:
                return r
            if self.sim_ms - p.sent_ms >= timeout_ms or time.time() - p.sent_wall > wall_retry:
                if p.attempts > retries:
                    return None
                self.resend(p)
            self.pump()

    def command(self, cmd, arg=0, what=None):
        p = self.send(cmd, arg)
        r = self.wait_reply(p, timeout_ms=LONG_TIMEOUT_MS if cmd in (SELF_TEST, GYRO_AUTONULL) else 50)
        if r is None:
            fail(f"{self.name}: no reply to {what or (cmd, arg)} after {p.attempts} attempts")
        return r

    def rate(self, frames):
        steps = [(b.clock - a.clock) & 0xFFFFFFFF for a, b in zip(frames, frames[1:])]
        return steps, (TICKS * len(steps) / sum(steps) if steps else 0.0)


    def stop(self):
        try:
            self.proc.send_signal(signal.SIGTERM)
        except ProcessLookupError:
            pass
        t0 = time.time()
        while self.proc.poll() is None and time.time() - t0 < 20:
            self.pump(0.02)
        if self.proc.poll() is None:
            self.proc.kill()
            fail(f"{self.name}: harness did not exit")
        os.close(self.fd)
        self.log_out.seek(0)
        self.report = {}
        self.report_lines = self.log_out.read().splitlines()
        for line in self.report_lines:
            k, _, v = line.partition(" ")
            self.report.setdefault(k, v)
        self.wall = time.time() - self.wall0
        return self.report

    def summary(self, extra=""):
        print(f"  summary {self.name}: {self.frames} data frames (versions {sorted(self.versions)}), "
              f"{self.lost} lost (counter gaps), {self.tx_overflow} TX_OVERFLOW, {self.crc_errors} CRC errors, "
              f"{self.framing_errors} framing errors, {len(self.replies)} replies ({self.nacks} NACKs), "
              f"{self.cmds_sent} commands sent + {self.retries} retries, {self.boots} restarts seen; "
              f"{self.sim_ms / 1000:.2f} s simulated in {self.wall:.1f} s wall{extra}", flush=True)
        check(self.lost == 0, f"{self.name}: {self.lost} data frames lost")
        check(self.crc_errors == 0 and self.framing_errors == 0, f"{self.name}: CRC/framing errors")
        check(self.versions <= {2}, f"{self.name}: data frame versions {self.versions}")


def rate_ok(steps, rate, want):
    """Within the capture's +-1 tick at each end of the window."""
    return bool(steps) and abs(rate - want) <= want * 2.0 / sum(steps) + 0.001


def git_build_id():
    """The build_id the ELF was built with (build/build_id, written by make): HEAD may
    have moved since."""
    try:
        with open(os.path.join(FW, "build", "build_id")) as f:
            return int(f.read().strip(), 16)
    except (OSError, ValueError):
        return 0


def expect_ack(r, what):
    return check(r is not None and r.result == ACK, f"{what}: expected ACK, got {r}")


# ---- the checks ---------------------------------------------------------------------------
def check_get_info(b, cause, config, flags, what):
    r = b.command(GET_INFO, what="GET_INFO")
    if not expect_ack(r, what):
        return None
    check(r.protocol == 2 and r.mcu == 2 and r.firmware == 0x0200,
          f"{what}: protocol {r.protocol} mcu {r.mcu} firmware 0x{r.firmware:04x}")
    check(r.build_id == git_build_id(), f"{what}: build_id 0x{r.build_id:08x}, built with 0x{git_build_id():08x}")
    check(r.detail == cause, f"{what}: reset cause {r.detail}, expected {cause}")
    check(r.config() == config, f"{what}: configuration {r.config()}, expected {config}")
    check(r.flags == flags, f"{what}: flags {r.flags}, expected {flags}")
    check(r.serial == SERIAL if not flags & 2 else r.serial == 0xFFFFFFFF, f"{what}: serial {r.serial}")
    d = b.wait_for(lambda d: True)
    d = b.wait_for(lambda d: True)
    check(d is not None and d.cause == 0, f"{what}: RESET_CAUSE in the data after GET_INFO: {d and d.cause}")
    print(f"  GET_INFO: {r}; RESET_CAUSE in data now {d and d.cause}", flush=True)
    return r


def check_rate(b, arg, want_rate, step):
    r = b.command(SET_RATE, arg, what=f"SET_RATE 0x{arg:04x}")
    if expect_ack(r, f"SET_RATE 0x{arg:04x}"):
        check(r.smpl_prd == arg, f"SET_RATE 0x{arg:04x}: reply smpl_prd 0x{r.smpl_prd:04x}")
    b.collect(3)  # the ADIS16350 switches at its next sample
    frames = b.collect(40)
    steps, rate = b.rate(frames)
    ok = all(abs(s - step) <= 1 for s in steps)
    # The stimulus line follows time: the temp word steps by 819.2 / rate.
    lines = [(f.temp & 0x7FF) for f in frames]
    dl = {(y - x) % 2048 for x, y in zip(lines, lines[1:])}
    check(ok and rate_ok(steps, rate, want_rate), f"SET_RATE 0x{arg:04x}: {rate:.3f} frames/s, steps {sorted(set(steps))}")
    check(dl <= {round(819.2 / want_rate) - 1, round(819.2 / want_rate), round(819.2 / want_rate) + 1},
          f"SET_RATE 0x{arg:04x}: stimulus line steps {dl}")
    print(f"  SET_RATE 0x{arg:04x}: ACK, {rate:.3f} frames/s (sample_clock steps {sorted(set(steps))} ticks, "
          f"stimulus line steps {sorted(dl)})", flush=True)
    return rate


def slow_rates(b):
    """Time base 1: 52.85 and 8.8 frames/s (SPI at F_CPU/16). At 8.8/s (113 ms period)
    commands are taken while waiting for data ready: answered with no retry (< 50 ms),
    and the data-ready deadline (2 periods + 5 ms) gives no watchdog reset."""
    boots = b.boots
    check_rate(b, 0x0080, 52.85, 34876)
    p = b.send(SET_RATE, 0x0085)
    r = b.wait_reply(p)
    expect_ack(r, "SET_RATE 0x0085")
    frames = b.collect(6, wall_cap=20)
    steps, rate = b.rate(frames[1:])
    check(all(abs(s - 209257) <= 1 for s in steps), f"SET_RATE 0x0085: steps {sorted(set(steps))}")
    waits = []
    for _ in range(5):
        b.wait_for(lambda d: True, wall_cap=2)  # just after a sample
        f0 = b.frames
        q = b.send(GET_INFO)
        t0 = time.time()
        rr = b.wait_reply(q)
        waits.append((time.time() - t0) * 1000)
        check(rr is not None and b.frames == f0, f"GET_INFO at 8.8 frames/s: {rr}, {b.frames - f0} samples later")
    print(f"  SET_RATE 0x0085: ACK, {rate:.3f} frames/s (steps {sorted(set(steps))} ticks); GET_INFO answered "
          f"before the next sample ({min(waits):.0f}-{max(waits):.0f} ms wall)", flush=True)
    check_rate(b, 0x0001, 819.2, 2250)
    check(b.boots == boots, "slow rates: the board restarted")


def gyro_expected(mul, offset=(0, 0, 0)):
    return tuple(max(-8192, min(8191, g * mul - o)) for g, o in zip(GYRO, offset))


def run_main(tmp, stimulus):
    ee = os.path.join(tmp, "eeprom.bin")
    with open(ee, "wb") as f:
        f.write(struct.pack("<I", SERIAL) + b"\xff" * 1020)  # serial set, no configuration
    b = Board("main", tmp, stimulus, 40, ["-E", ee])
    first = b.wait_for(lambda d: True, wall_cap=10)
    check(first is not None, "main: no data frame")
    check(first is not None and first.cause == 0, f"main: RESET_CAUSE at power-on {first and first.cause}")

    print(" a. GET_INFO after power-on", flush=True)
    check_get_info(b, 0, (1, 0x0402, 3), 1, "a GET_INFO")

    print(" b. SET_RATE", flush=True)
    check_rate(b, 0x000F, 102.4, 18000)
    check_rate(b, 0x0001, 819.2, 2250)
    slow_rates(b)
    r = b.command(SET_RATE, 0x0000)
    check(r is not None and r.result == BAD_ARGUMENT and r.smpl_prd == 1, f"SET_RATE 0x0000: {r}")
    steps, rate = b.rate(b.collect(40))
    check(rate_ok(steps, rate, 819.2), f"after SET_RATE 0x0000: {rate:.3f} frames/s")
    print(f"  SET_RATE 0x0000: {r and RESULT_NAMES[r.result]}, still {rate:.3f} frames/s", flush=True)

    print(" c. SET_RANGE_FILTER", flush=True)
    r = b.command(SET_RANGE_FILTER, 0x0104)
    expect_ack(r, "SET_RANGE_FILTER 0x0104")
    b.collect(3)
    got = {tuple(s14(w) for w in f.gyro) for f in b.collect(10)}
    check(got == {gyro_expected(4)}, f"+-75: gyro words {got}, expected {gyro_expected(4)}")
    print(f"  0x0104 (+-75 deg/s): ACK, gyro words {sorted(got)} = 4 x {GYRO} saturated", flush=True)
    r = b.command(SET_RANGE_FILTER, 0x0304)
    check(r is not None and r.result == BAD_ARGUMENT and r.sens_avg == 0x0104, f"SET_RANGE_FILTER 0x0304: {r}")
    print(f"  0x0304: {r and RESULT_NAMES[r.result]}, SENS_AVG in force 0x{r.sens_avg if r else 0:04x}", flush=True)
    p = b.send(SET_RANGE_FILTER, 0x0402)
    r = b.wait_reply(p)
    expect_ack(r, "SET_RANGE_FILTER 0x0402")
    # A retry (same seq, command, arg) is answered with the kept reply.
    b.resend(p)
    n0 = len(b.replies)
    t0 = time.time()
    while len(b.replies) == n0 and time.time() - t0 < 2:
        b.pump()
    check(len(b.replies) > n0 and r is not None and b.replies[n0].raw == r.raw, "retry: not the kept reply")
    got = {tuple(s14(w) for w in f.gyro) for f in b.collect(10)[3:]}
    check(got == {gyro_expected(1)}, f"+-300: gyro words {got}")
    print(f"  0x0402: ACK, gyro words {sorted(got)}; its retry got the kept reply", flush=True)

    print(" d. SELF_TEST (passes), BUSY", flush=True)
    busy_frames = []
    b.on_data = lambda d: busy_frames.append(d) if d.status & ST_BUSY else None
    st = b.send(SELF_TEST)
    b.wait_ms(3)
    r_busy = b.command(SET_RATE, 0x0001)
    check(r_busy is not None and r_busy.result == BUSY, f"SET_RATE during SELF_TEST: {r_busy}")
    r_info = b.command(GET_INFO)
    check(r_info is not None and r_info.result == ACK, f"GET_INFO during SELF_TEST: {r_info}")
    r = b.wait_reply(st, timeout_ms=LONG_TIMEOUT_MS)
    b.collect(5)
    b.on_data = None
    check(r is not None and r.result == ACK and not r.detail & 0x20, f"SELF_TEST: {r}")
    check(len(busy_frames) > 10, f"SELF_TEST: {len(busy_frames)} frames with BUSY")
    check(b.last is not None and not b.last.status & ST_BUSY, "BUSY still set after the self-test")
    print(f"  SELF_TEST: {r}; {len(busy_frames)} data frames with BUSY "
          f"({len(busy_frames) / 819.2 * 1000:.1f} ms); SET_RATE meanwhile: "
          f"{r_busy and RESULT_NAMES[r_busy.result]}; GET_INFO meanwhile: {r_info and RESULT_NAMES[r_info.result]}",
          flush=True)

    print("    GYRO_AUTONULL", flush=True)
    busy_frames.clear()
    b.on_data = lambda d: busy_frames.append(d) if d.status & ST_BUSY else None
    p = b.send(GYRO_AUTONULL)
    b.wait_ms(20)
    b.resend(p)  # a repeat while it runs is dropped: one reply, when it ends
    r = b.wait_reply(p, timeout_ms=LONG_TIMEOUT_MS)
    expect_ack(r, "GYRO_AUTONULL")
    check(r is not None and b.replies.count(r) == 1 and
          sum(1 for x in b.replies[p.first_reply_index:] if x.seq == p.seq) == 1, "GYRO_AUTONULL: repeat answered")
    busy_at_reply = len(busy_frames)
    b.wait_ms(20)
    b.on_data = None
    got = {tuple(s14(w) for w in f.gyro) for f in b.collect(10)}
    check(got == {(0, 0, 0)}, f"after auto-null: gyro words {got}")
    check(30 <= len(busy_frames) <= 50, f"GYRO_AUTONULL: {len(busy_frames)} BUSY frames")
    check(busy_at_reply >= 30, f"GYRO_AUTONULL answered after {busy_at_reply} BUSY frames, not at its end")
    print(f"  GYRO_AUTONULL: ACK when it ended, after {busy_at_reply} BUSY frames; BUSY for {len(busy_frames)} "
          f"frames ({len(busy_frames) / 819.2 * 1000:.1f} ms); a repeat sent meanwhile was dropped; gyro words then "
          f"{sorted(got)}", flush=True)

    print(" e. command storm", flush=True)
    storm(b)

    print(" h. line budget with commands at the maximum rate", flush=True)
    line_budget(b)

    print(" f. configuration in EEPROM, RESET", flush=True)
    cfg = (0x0003, 0x0203, 2)
    for cmd, arg in zip((SET_RATE, SET_RANGE_FILTER, SET_MAG_RATE), cfg):
        expect_ack(b.command(cmd, arg), f"SET {cmd} 0x{arg:04x}")
    b.wait_ms(200)  # 8 bytes x 8.5 ms of EEPROM writes, one per loop pass
    counter_before = b.last.counter if b.last else 0
    boots = b.boots
    p = b.send(RESET)
    r = b.wait_reply(p)
    expect_ack(r, "RESET")
    d = b.wait_for(lambda d: d.cause == 1, wall_cap=10)
    check(d is not None and b.boots == boots + 1, f"RESET: no new start with cause 1 ({b.boots - boots} starts)")
    if d:
        print(f"  RESET: ACK; new start, counter {counter_before} -> {d.counter}, RESET_CAUSE {d.cause}", flush=True)
    steps, rate = b.rate(b.collect(40))
    check(rate_ok(steps, rate, 409.6), f"after RESET: {rate:.3f} frames/s, expected 409.6")
    # A retried RESET (same seq) is answered with the kept reply and does not reset again.
    boots = b.boots
    n0 = len(b.replies)
    b.resend(p)
    t0 = time.time()
    while len(b.replies) == n0 and time.time() - t0 < 2:
        b.pump()
    b.wait_ms(100)
    check(len(b.replies) > n0 and b.replies[n0].command == RESET and b.replies[n0].result == ACK,
          "retried RESET: no ACK")
    check(b.boots == boots, "retried RESET: the board reset again")
    print(f"  retried RESET: {b.replies[n0] if len(b.replies) > n0 else None}, no second reset", flush=True)
    check_get_info(b, 1, cfg, 0, "f GET_INFO after RESET")
    rep = b.stop()
    b.summary(f"; stack peak {rep.get('stack_peak_bytes')} B, {rep.get('ee_writes')} EEPROM writes, "
              f"{rep.get('resets')} resets, rx {rep.get('rx_bytes')} B")
    check(rep.get("resets") == "1", f"main: harness resets {rep.get('resets')}")
    return b, ee, cfg


def storm(b, n=1000, seed=7):
    rng = random.Random(seed)
    before = b.command(GET_INFO)
    state = list(before.config()) if before else [1, 0x0402, 3]
    start_lost, start_ovf, start_frames = b.lost, b.tx_overflow, b.frames
    valid = [(GET_INFO, 0), (SET_RATE, 0x0001), (SET_RATE, 0x0003), (SET_RATE, 0x0007), (SET_RATE, 0x0000),
             (SET_RATE, 0x0101), (SET_RANGE_FILTER, 0x0402), (SET_RANGE_FILTER, 0x0203),
             (SET_RANGE_FILTER, 0x0104), (SET_RANGE_FILTER, 0x0306), (SET_MAG_RATE, 0), (SET_MAG_RATE, 1),
             (SET_MAG_RATE, 2), (SET_MAG_RATE, 3), (SET_MAG_RATE, 5), (GET_INFO, 1)]
    sent = []  # CRC-valid frames: they get a reply when they get through
    kinds = {"valid": 0, "unknown": 0, "kind": 0, "flipped": 0, "truncated": 0, "random": 0}
    n_reply0 = len(b.replies)
    stream = bytearray()
    for _ in range(n):
        x = rng.random()
        seq = b.take_seq()
        if x < 0.5:
            cmd, arg = rng.choice(valid)
            kinds["valid"] += 1
            sent.append(Pending(seq, cmd, arg, 0x43, command_wire(seq, cmd, arg), b))
            stream += sent[-1].wire
        elif x < 0.6:
            cmd = rng.choice((0x00, 0x08, 0x7F, 0xC3))
            kinds["unknown"] += 1
            sent.append(Pending(seq, cmd, 0, 0x43, command_wire(seq, cmd, 0), b))
            stream += sent[-1].wire
        elif x < 0.65:
            kinds["kind"] += 1
            sent.append(Pending(seq, GET_INFO, 0, 0x44, command_wire(seq, GET_INFO, 0, 0x44), b))
            stream += sent[-1].wire
        elif x < 0.75:
            w = bytearray(command_wire(seq, *rng.choice(valid)))
            w[rng.randrange(8)] ^= 1 << rng.randrange(8)
            kinds["flipped"] += 1
            stream += w
        elif x < 0.85:
            w = command_wire(seq, *rng.choice(valid))
            k = rng.randrange(1, 8)
            kinds["truncated"] += 1
            stream += w[:8 - k] + (b"\x00" if rng.random() < 0.5 else b"")
        else:
            kinds["random"] += 1
            stream += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 21)))
    b.out += stream
    b.cmds_sent += n
    # Retries: each CRC-valid frame without a reply 50 ms (simulated) after its last
    # sending goes out again, up to 5 times.
    t_wall = time.time()
    quiet_since = b.sim_ms
    last_count = len(b.replies)
    answered = set()
    while time.time() - t_wall < 60:
        b.pump()
        for r in b.replies[last_count:]:
            for i, p in enumerate(sent):
                if p.seq == r.seq and p.cmd == r.command:
                    answered.add(i)
        if len(b.replies) != last_count:
            last_count = len(b.replies)
            quiet_since = b.sim_ms
        for i, p in enumerate(sent):
            if i not in answered and p.attempts <= 5 and b.sim_ms - p.sent_ms >= 50:
                b.resend(p)
        if not b.out and b.sim_ms - quiet_since > 150 and all(i in answered or p.attempts > 5 for i, p in enumerate(sent)):
            break
    # Every reply: to a frame that was sent, with the right result, and the configuration
    # in force consistent with the acknowledged SET_* in reply order.
    bad = 0
    replies = b.replies[n_reply0:]
    seen_raw = {}
    dups = 0
    for r in replies:
        if r.raw in seen_raw:
            dups += 1
        seen_raw[r.raw] = 1
        cands = [p for p in sent if p.seq == r.seq and p.cmd == r.command]
        good = False
        for p in cands:
            if p.kind != 0x43 or not 1 <= p.cmd <= 7:
                want = UNKNOWN_COMMAND
            elif not arg_ok(p.cmd, p.arg):
                want = BAD_ARGUMENT
            else:
                want = ACK
            if want != r.result:
                continue
            if want == ACK and p.cmd == SET_RATE and r.smpl_prd != p.arg:
                continue
            if want == ACK and p.cmd == SET_RANGE_FILTER and r.sens_avg != p.arg:
                continue
            if want == ACK and p.cmd == SET_MAG_RATE and r.mag_rate != p.arg:
                continue
            if want == ACK and p.cmd == GET_INFO and r.detail != 0:
                continue
            good = True
            break
        if r.result == ACK and r.command in (SET_RATE, SET_RANGE_FILTER, SET_MAG_RATE):
            state[(SET_RATE, SET_RANGE_FILTER, SET_MAG_RATE).index(r.command)] = \
                (r.smpl_prd, r.sens_avg, r.mag_rate)[(SET_RATE, SET_RANGE_FILTER, SET_MAG_RATE).index(r.command)]
        if not good or list(r.config()) != state:
            bad += 1
            if bad <= 5:
                fail(f"storm: reply {r} does not answer a sent frame or breaks the configuration chain {state}")
    final = b.command(GET_INFO)
    check(final is not None and list(final.config()) == state,
          f"storm: final configuration {final and final.config()}, last acknowledged {state}")
    lost, ovf = b.lost - start_lost, b.tx_overflow - start_ovf
    check(lost == 0 and ovf == 0, f"storm: {lost} data frames lost, {ovf} TX_OVERFLOW")
    nack = {}
    for r in replies:
        nack[RESULT_NAMES[r.result]] = nack.get(RESULT_NAMES[r.result], 0) + 1
    print(f"  storm: {n} frames ({', '.join(f'{v} {k}' for k, v in kinds.items())}) = {len(stream)} B, "
          f"{sum(p.attempts - 1 for p in sent)} retries; {len(replies)} replies {nack} ({dups} repeated), "
          f"{bad} wrong; {len(answered)} of {len(sent)} CRC-valid frames answered; data frames "
          f"{b.frames - start_frames}, {lost} lost, {ovf} TX_OVERFLOW; final configuration "
          f"smpl 0x{state[0]:04x} sens 0x{state[1]:04x} mag {state[2]} = last acknowledged", flush=True)
    b.command(SET_RATE, 0x0001)  # back to 819.2 frames/s for the line budget


def line_budget(b, seconds=2.0):
    """Three GET_INFO always in flight (27 B: they fit the board's 32-byte ring): the
    board takes one per 10 ms, the most it allows."""
    inflight = [b.send(GET_INFO) for _ in range(3)]
    b.wait_ms(30)
    f0 = b.last
    bytes0 = b.bytes_in - len(b.chunk)
    r0 = len(b.replies)
    t_end = b.sim_ms + seconds * 1000
    t_wall = time.time()
    while b.sim_ms < t_end and time.time() - t_wall < 30:
        b.pump()
        for p in list(inflight):
            if b.reply_to(p):
                inflight.remove(p)
                inflight.append(b.send(GET_INFO))
            elif b.sim_ms - p.sent_ms > 100:
                b.resend(p)
    f1 = b.last
    nbytes = b.bytes_in - len(b.chunk) - bytes0
    dt = ((f1.clock - f0.clock) & 0xFFFFFFFF) / TICKS
    replies = len(b.replies) - r0
    load = nbytes * 10 / LINE_BITS_PER_S / dt
    data_load = 819.2 * 410 / LINE_BITS_PER_S
    print(f"  {nbytes} B in {dt:.3f} s simulated: {replies / dt:.1f} replies/s, UART load {load * 100:.1f} % "
          f"(data alone {data_load * 100:.1f} %), margin {100 - load * 100:.1f} % (>= 20 %); spec worst case "
          f"100 replies/s: {(data_load + 28 * 10 * 100 / LINE_BITS_PER_S) * 100:.1f} %", flush=True)
    check(1 - load >= 0.20, f"line budget: margin {100 - load * 100:.1f} % < 20 %")
    check(replies / dt > 80, f"line budget: only {replies / dt:.1f} replies/s")
    for p in inflight:
        b.wait_reply(p)
    b.line_margin = 1 - load


def run_persist_selftest_fail(tmp, cfg_ee, cfg):
    """With a 1.5 s stimulus: data ready stops at its end, and the watchdog must reset
    the board within 60 ms of the last data-ready."""
    stimulus = os.path.join(tmp, "stimulus-short.txt")
    write_stimulus(stimulus, 1.5)
    b = Board("selftest-fail", tmp, stimulus, 20, ["-E", cfg_ee, "-F"])
    check(b.wait_for(lambda d: True, wall_cap=10) is not None, "run 2: no data frame")
    print(" f. configuration across harness runs (same -E file)", flush=True)
    check_get_info(b, 0, cfg, 0, "f GET_INFO in a new run")
    print(" d. SELF_TEST with -F (fails)", flush=True)
    r = b.wait_reply(b.send(SELF_TEST), timeout_ms=LONG_TIMEOUT_MS)
    check(r is not None and r.result == ACK and r.detail & 0x20, f"SELF_TEST with -F: {r}")
    print(f"  SELF_TEST: {r} (bit 5 set: failed)", flush=True)
    print("    SET_MAG_RATE 2 (250 Hz) in force: magnetometer rate", flush=True)
    frames = b.collect(300)
    steps, _ = b.rate(frames)
    new = sum(1 for x, y in zip(frames, frames[1:]) if x.mag_counter != y.mag_counter)
    mag_hz = new * TICKS / sum(steps) if steps else 0
    check(10 < mag_hz < 15, f"magnetometer at 250 Hz: {mag_hz:.1f} Hz, spec about 13.7")
    print(f"  {mag_hz:.1f} Hz (spec: about 250 / 18.3 = 13.7 Hz)", flush=True)
    print(" watchdog: data ready stops at the end of the stimulus", flush=True)
    t0 = time.time()
    n = b.frames
    while time.time() - t0 < 10:
        b.pump(0.05)
        if b.frames == n and time.time() - t0 > 0.5:
            break
        n = b.frames
    time.sleep(1.0)  # the reset comes about 40 ms (simulated) after the last data-ready
    rep = b.stop()
    first = next((l.split() for l in b.report_lines if l.startswith("reset 1 ")), None)
    dr_last = float(rep.get("dr_last_ms", "0"))
    gap = float(first[3]) - dr_last if first else -1
    check(0 < gap < 60, f"missing data ready: reset {gap:.1f} ms after the last one")
    print(f"  last data-ready at {dr_last:.1f} ms, watchdog reset {gap:.1f} ms later", flush=True)
    b.dr_to_reset = gap
    b.summary(f"; {rep.get('self_tests')} self-tests in the model, {rep.get('resets')} resets")
    return b


def run_watchdog(tmp, stimulus, stall_ms=1000):
    b = Board("watchdog", tmp, stimulus, 20, ["-S", str(stall_ms)])
    check(b.wait_for(lambda d: True, wall_cap=10) is not None, "run 3: no data frame")
    print(f" g. watchdog: the AD7706's SPI stalls from {stall_ms} ms for 200 ms", flush=True)
    d = b.wait_for(lambda d: d.cause == 3, wall_cap=15)
    check(d is not None and b.boots == 1, f"watchdog: no new start with RESET_CAUSE 3 (starts {b.boots})")
    after = b.collect(20)
    check(all(f.cause == 3 for f in after), "watchdog: RESET_CAUSE 3 not held until GET_INFO")
    print(f"  new start: {len(after) + 1} frames with RESET_CAUSE 3", flush=True)
    r = check_get_info(b, 3, (1, 0x0402, 3), 3, "g GET_INFO after the watchdog")
    b.wait_ms(50)
    rep = b.stop()
    s2r = float(rep.get("stall_to_reset_ms", "-1"))
    b.summary(f"; stall_to_reset_ms {s2r:.1f}, hang_to_reset_ms {rep.get('stall_hang_to_reset_ms')}, "
              f"resets {rep.get('resets')}")
    check(0 < s2r < 60, f"watchdog: stall_to_reset_ms {s2r}")
    check(rep.get("resets") == "1", f"watchdog: harness resets {rep.get('resets')}")
    for line in b.report_lines:
        if line.startswith("reset "):
            print("  harness: " + line, flush=True)
    return b, s2r, r


def main():
    keep = None
    if len(sys.argv) > 2 and sys.argv[1] == "--keep":
        keep = sys.argv[2]
        os.makedirs(keep, exist_ok=True)
    for path in (HARNESS, ELF):
        if not os.path.exists(path):
            raise SystemExit(f"{path} missing: make all harness")
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = keep or tmpd
        stimulus = os.path.join(tmp, "stimulus.txt")
        write_stimulus(stimulus, 40)
        b1, ee, cfg = run_main(tmp, stimulus)
        b2 = run_persist_selftest_fail(tmp, ee, cfg)
        b3, s2r, _ = run_watchdog(tmp, stimulus)
    print(f"fil-v2: {b1.frames + b2.frames + b3.frames} data frames, "
          f"{b1.lost + b2.lost + b3.lost} lost, {b1.crc_errors + b2.crc_errors + b3.crc_errors} CRC errors, "
          f"{len(b1.replies) + len(b2.replies) + len(b3.replies)} replies "
          f"({b1.nacks + b2.nacks + b3.nacks} NACKs); stack peak {b1.report.get('stack_peak_bytes')} B; "
          f"line margin with commands {getattr(b1, 'line_margin', 0) * 100:.1f} %; "
          f"stall_to_reset_ms {s2r:.1f}; data-ready missing to reset {getattr(b2, 'dr_to_reset', -1):.1f} ms; "
          f"{time.time() - t0:.0f} s wall", flush=True)
    if failures:
        print(f"fil-v2: {len(failures)} FAILURES", flush=True)
        return 1
    print("fil-v2: all checks passed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
