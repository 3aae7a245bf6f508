#!/usr/bin/env python3
"""MCAP conformance of a file, with the Python `mcap` package's record parsers.

usage: check_mcap.py FILE.mcap [FILE.mcap ...]

trifuse writes its MCAP records itself (src/bag/mcap_out.rs); this checks a file as the
specification (mcap.dev/spec) lays it out, much as `mcap doctor` does:
- `mcap.stream_reader.StreamReader(validate_crcs=True)` reads every record: magic at
  both ends, the data section's CRC (Data End), each chunk's CRC after decompression;
- every record's offset is walked here: Header first, Data End once after the data
  section, a Footer pointing to the summary and to its Summary Offsets, the summary's CRC;
- each Summary Offset points to a group of records of its opcode, and the groups tile
  the summary;
- each Chunk Index points to a Chunk record of that length, times, compression and
  sizes; its Message Index offsets point to Message Index records of those channels,
  right after the chunk, whose entries point to every Message record of the chunk (each
  once) with its log time and channel;
- the Statistics agree with the messages counted (per channel), the chunks, the
  metadata records, the schemas, the channels and the first and last log times;
- each Metadata Index points to a Metadata record of its name;
- every message's channel, and every channel's schema, is declared before it.
Prints a JSON summary; exits non-zero with the first violation."""
import io
import json
import struct
import sys
import zlib

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
from mcap.stream_reader import StreamReader, get_chunk_data_stream

MAGIC = b"\x89MCAP0\r\n"
PARSERS = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk,
    Opcode.MESSAGE_INDEX: MessageIndex,
    Opcode.CHUNK_INDEX: ChunkIndex, Opcode.STATISTICS: Statistics,
    Opcode.METADATA: Metadata, Opcode.METADATA_INDEX: MetadataIndex,
    Opcode.SUMMARY_OFFSET: SummaryOffset, Opcode.DATA_END: DataEnd,
}


class Violation(Exception):
    pass


def need(cond, what):
    if not cond:
        raise Violation(what)


def walk(buf, start, end):
    """(offset, opcode, length, body) of each record in buf[start:end]."""
    i = start
    while i < end:
        need(i + 9 <= end, f"record header at {i} runs past {end}")
        opcode = buf[i]
        (length,) = struct.unpack_from("<Q", buf, i + 1)
        need(i + 9 + length <= end, f"record 0x{opcode:02x} at {i} runs past {end}")
        yield i, opcode, length, buf[i + 9:i + 9 + length]
        i += 9 + length


def parse(opcode, body):
    cls = PARSERS[opcode]
    s = ReadDataStream(io.BytesIO(body))
    return Message.read(s, len(body)) if cls is Message else cls.read(s)


def check(path):
    buf = open(path, "rb").read()
    # 1. The package's own reader, validating every CRC it knows of.
    n_stream = sum(isinstance(r, Message) for r in
                   StreamReader(io.BytesIO(buf), validate_crcs=True).records)
    need(buf[:8] == MAGIC and buf[-8:] == MAGIC, "magic")
    # 2. Footer and summary CRC.
    footer_at = len(buf) - 8 - 29
    need(buf[footer_at] == Opcode.FOOTER, "no Footer before the closing magic")
    footer = parse(Opcode.FOOTER, buf[footer_at + 9:footer_at + 29])
    s_start, o_start = footer.summary_start, footer.summary_offset_start
    need(s_start > 0 and s_start <= footer_at, "summary_start")
    crc = zlib.crc32(buf[s_start:footer_at + 25])
    need(footer.summary_crc in (0, crc), f"summary CRC {footer.summary_crc} != {crc}")
    # 3. The data section, record by record.
    data = list(walk(buf, 8, s_start))
    need(data and data[0][1] == Opcode.HEADER, "Header is not the first record")
    need(data[-1][1] == Opcode.DATA_END, "Data End does not end the data section")
    need(sum(r[1] == Opcode.DATA_END for r in data) == 1, "more than one Data End")
    need(parse(Opcode.HEADER, data[0][3]).profile == "ros2", "profile")
    schemas, channels, chunks, metadata = set(), {}, {}, {}
    counts, n_messages, times = {}, 0, []
    index_after = {}
    for k, (at, opcode, length, body) in enumerate(data):
        need(opcode not in (Opcode.MESSAGE,), f"a Message outside any chunk at {at}")
        if opcode == Opcode.SCHEMA:
            schemas.add(parse(opcode, body).id)
        elif opcode == Opcode.CHANNEL:
            c = parse(opcode, body)
            need(c.schema_id == 0 or c.schema_id in schemas,
                 f"channel {c.topic} before its schema {c.schema_id}")
            channels[c.id] = c
        elif opcode == Opcode.METADATA:
            metadata[at] = (9 + length, parse(opcode, body).name)
        elif opcode == Opcode.CHUNK:
            chunk = parse(opcode, body)
            stream, size = get_chunk_data_stream(chunk, validate_crc=True)
            raw = stream.read(size)
            need(size == chunk.uncompressed_size, f"chunk at {at}: uncompressed size")
            msgs = {}
            for off, op2, _, b2 in walk(raw, 0, len(raw)):
                if op2 == Opcode.MESSAGE:
                    m = parse(op2, b2)
                    need(m.channel_id in channels,
                         f"message on channel {m.channel_id} before its Channel record")
                    msgs[off] = m
                    counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
                    times.append(m.log_time)
                else:
                    need(op2 in (Opcode.SCHEMA, Opcode.CHANNEL),
                         f"record 0x{op2:02x} inside a chunk")
            if msgs:
                lt = [m.log_time for m in msgs.values()]
                need((chunk.message_start_time, chunk.message_end_time) == (min(lt), max(lt)),
                     f"chunk at {at}: message times")
            n_messages += len(msgs)
            # The Message Index records right after the chunk.
            idx, j = {}, k + 1
            while j < len(data) and data[j][1] == Opcode.MESSAGE_INDEX:
                mi = parse(Opcode.MESSAGE_INDEX, data[j][3])
                idx[mi.channel_id] = (data[j][0], mi)
                j += 1
            seen = set()
            for ch, (_, mi) in idx.items():
                for log_time, off in mi.records:
                    m = msgs.get(off)
                    need(m is not None, f"chunk at {at}: index entry {off} is no message")
                    need(m.channel_id == ch and m.log_time == log_time,
                         f"chunk at {at}: index entry {off} disagrees with its message")
                    need(off not in seen, f"chunk at {at}: message {off} indexed twice")
                    seen.add(off)
            need(seen == set(msgs), f"chunk at {at}: {len(msgs) - len(seen)} messages not indexed")
            idx_end = data[j - 1][0] + 9 + data[j - 1][2] if idx else at + 9 + length
            chunks[at] = (9 + length, chunk, {c: o for c, (o, _) in idx.items()},
                          idx_end - (at + 9 + length))
    # 4. The summary: groups as the Summary Offsets say, tiling it.
    summary = list(walk(buf, s_start, footer_at))
    offsets = [parse(op, b) for at, op, _, b in summary if at >= o_start]
    need(all(op == Opcode.SUMMARY_OFFSET for at, op, _, _ in summary if at >= o_start),
         "a record other than Summary Offset after summary_offset_start")
    pos = s_start
    for so in offsets:
        need(so.group_start == pos, f"group 0x{so.group_opcode:02x} starts at {so.group_start}, not {pos}")
        group = list(walk(buf, so.group_start, so.group_start + so.group_length))
        need(group and all(op == so.group_opcode for _, op, _, _ in group),
             f"group 0x{so.group_opcode:02x} holds other records")
        pos += so.group_length
    need(pos == o_start, "the groups do not tile the summary")
    by_op = {}
    for at, op, _, b in summary:
        if at < o_start:
            by_op.setdefault(op, []).append(parse(op, b))
    # 5. Chunk indexes.
    cis = by_op.get(Opcode.CHUNK_INDEX, [])
    need(len(cis) == len(chunks), f"{len(cis)} chunk indexes for {len(chunks)} chunks")
    for ci in cis:
        need(ci.chunk_start_offset in chunks, f"chunk index -> {ci.chunk_start_offset}: no chunk")
        length, chunk, idx, idx_len = chunks[ci.chunk_start_offset]
        need(ci.chunk_length == length, "chunk index: chunk_length")
        need((ci.message_start_time, ci.message_end_time) ==
             (chunk.message_start_time, chunk.message_end_time), "chunk index: times")
        need(ci.compression == chunk.compression, "chunk index: compression")
        need(ci.compressed_size == len(chunk.data), "chunk index: compressed_size")
        need(ci.uncompressed_size == chunk.uncompressed_size, "chunk index: uncompressed_size")
        need(dict(ci.message_index_offsets) == idx, "chunk index: message_index_offsets")
        need(ci.message_index_length == idx_len, "chunk index: message_index_length")
    # 6. Statistics.
    (st,) = by_op.get(Opcode.STATISTICS, [None]) or [None]
    need(st is not None, "no Statistics")
    need(st.message_count == n_messages == n_stream, "statistics: message_count")
    need(dict(st.channel_message_counts) == counts, "statistics: channel_message_counts")
    need(st.chunk_count == len(chunks), "statistics: chunk_count")
    need(st.metadata_count == len(metadata), "statistics: metadata_count")
    need(st.channel_count == len(channels) and st.schema_count == len(schemas),
         "statistics: schema_count / channel_count")
    if times:
        need((st.message_start_time, st.message_end_time) == (min(times), max(times)),
             "statistics: message times")
    # 7. Schemas and channels repeated in the summary; metadata indexes.
    need({s.id for s in by_op.get(Opcode.SCHEMA, [])} == schemas, "summary schemas")
    need({c.id: c.topic for c in by_op.get(Opcode.CHANNEL, [])} ==
         {i: c.topic for i, c in channels.items()}, "summary channels")
    mis = by_op.get(Opcode.METADATA_INDEX, [])
    need(len(mis) == len(metadata), "metadata index count")
    for mi in mis:
        need(metadata.get(mi.offset) == (mi.length, mi.name),
             f"metadata index {mi.name} -> {mi.offset}")
    return {"file": path, "messages": n_messages, "chunks": len(chunks),
            "channels": len(channels), "metadata": len(metadata)}


def main():
    out = []
    for path in sys.argv[1:]:
        try:
            out.append(check(path))
        except (Violation, Exception) as e:  # the reader's own errors count too
            print(f"check_mcap: FAIL: {path}: {type(e).__name__}: {e}", file=sys.stderr)
            sys.exit(1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
