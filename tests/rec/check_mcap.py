#!/usr/bin/env python3
"""check_mcap.py FILE.mcap [FILE.csv FRAMES]: an independent structural check of a JSON MCAP
export with uncompressed chunks (https://mcap.dev/spec) with Python's zlib and json only, and of
the CSV's shape. Exit 0 when valid, 1 with one line naming the problem."""
import json
import struct
import sys
import zlib

MAGIC = b"\x89MCAP0\r\n"


def fail(why):
    print("check_mcap: " + why)
    sys.exit(1)


def u(b, p, n):
    return int.from_bytes(b[p:p + n], "little")


def string(b, p):
    n = u(b, p, 4)
    return b[p + 4:p + 4 + n], p + 4 + n


def main():
    data = open(sys.argv[1], "rb").read()
    if data[:8] != MAGIC or data[-8:] != MAGIC:
        fail("magic missing at the start or the end")
    end = len(data) - 8
    foot = end - 29
    if data[foot] != 0x02 or u(data, foot + 1, 8) != 20:
        fail("no 20-byte Footer before the trailing magic")
    summary_start, summary_offset_start, summary_crc = struct.unpack_from("<QQI", data, foot + 9)
    p, ops, schemas, topics, counts, in_summary = 8, [], {}, {}, {}, False
    channel_schema = {}
    data_end = None
    groups, offsets, stats, chunks = {}, [], None, 0

    def record(op, rec):
        if op == 0x03:
            sid = u(rec, 0, 2)
            _, q = string(rec, 2)
            enc, q = string(rec, q)
            sdata, q = string(rec, q)
            if enc != b"jsonschema":
                fail("schema %d encoding %r" % (sid, enc))
            schema = json.loads(sdata)
            if schema.get("type") != "object" or not isinstance(schema.get("properties"), dict):
                fail("schema %d is not a JSON Schema object with type/properties" % sid)
            schemas[sid] = schema
        elif op == 0x04:
            cid, sid = u(rec, 0, 2), u(rec, 2, 2)
            topic, q = string(rec, 4)
            enc, q = string(rec, q)
            if sid not in schemas or enc != b"json":
                fail("channel %r: unknown schema or encoding %r" % (topic, enc))
            topics[cid] = topic.decode()
            channel_schema[cid] = sid
        elif op == 0x05:
            cid = u(rec, 0, 2)
            if cid not in topics:
                fail("message on unknown channel %d" % cid)
            msg = json.loads(rec[22:])
            for key in schemas[channel_schema[cid]].get("required", []):
                if key not in msg:
                    fail("message on %s lacks %r" % (topics[cid], key))
            counts[cid] = counts.get(cid, 0) + 1

    while p < foot:
        op, length = data[p], u(data, p + 1, 8)
        body = p + 9
        if body + length > foot:
            fail("record at %d runs past the Footer" % p)
        ops.append(op)
        rec = data[body:body + length]
        if op == 0x0F:
            data_end, in_summary = (p, u(rec, 0, 4)), True
            if summary_start != body + length:
                fail("summary_start does not follow Data End")
        elif op == 0x06:
            t0, t1, usize, ucrc = struct.unpack_from("<QQQI", rec, 0)
            comp, q = string(rec, 28)
            if comp != b"":
                fail("chunk compression %r (this check reads uncompressed chunks)" % comp)
            n = u(rec, q, 8)
            inner = rec[q + 8:q + 8 + n]
            if len(inner) != usize or zlib.crc32(inner) != ucrc:
                fail("chunk at %d: wrong size or CRC" % p)
            chunks += 1
            i = 0
            while i < len(inner):
                iop, ilen = inner[i], u(inner, i + 1, 8)
                if iop not in (0x03, 0x04, 0x05):
                    fail("opcode %d inside a chunk" % iop)
                record(iop, inner[i + 9:i + 9 + ilen])
                i += 9 + ilen
        elif op in (0x03, 0x04, 0x05):
            record(op, rec)
        elif op == 0x0B:
            stats = struct.unpack_from("<QHIIII", rec, 0)
        elif op == 0x0E:
            offsets.append(struct.unpack_from("<BQQ", rec, 0))
        if in_summary and op not in (0x0F, 0x0E):
            g = groups.setdefault(op, [p, 0])
            g[1] = body + length - g[0]
        p = body + length
    if p != foot:
        fail("records do not end at the Footer")
    if ops[0] != 0x01:
        fail("the first record is not a Header")
    if data_end is None:
        fail("no Data End")
    if data_end[1] != zlib.crc32(data[:data_end[0]]):
        fail("Data End CRC mismatch")
    if summary_crc != zlib.crc32(data[summary_start:foot + 25]):
        fail("summary CRC mismatch")
    for op, start, length in offsets:
        if groups.get(op) != [start, length]:
            fail("Summary Offset of opcode %d does not match its group" % op)
    if stats is None or stats[0] != sum(counts.values()) or stats[2] != len(topics):
        fail("Statistics do not match the messages")
    if len(sys.argv) >= 4:
        lines = open(sys.argv[2]).read().splitlines()
        header = lines[0].split(",")
        if header[0] != "time" or "/imu/gyro/x" not in header:
            fail("CSV header: " + lines[0][:80])
        if len(lines) - 1 != int(sys.argv[3]):
            fail("CSV has %d rows, expected %s" % (len(lines) - 1, sys.argv[3]))
        if any(len(l.split(",")) != len(header) for l in lines[1:]):
            fail("CSV rows of different widths")
    if chunks == 0:
        fail("no chunks")
    print("check_mcap: ok, %d messages in %d chunks on %d channels: %s" % (
        sum(counts.values()), chunks, len(topics), ", ".join(sorted(topics.values()))))


if __name__ == "__main__":
    main()
