#!/usr/bin/env python3
"""Independent check of a station recording with the PyPI `mcap` reader.

Decodes every protocol v1 body on /raw/uplink by hand (postcard varints, little-endian f32,
zlib CRC-32) and checks that /uplink/sample holds exactly the samples those bytes carried. Validates every
JSON message against the JSON Schema its channel names (PyPI `jsonschema`).
Prints a JSON summary; exits 1 on any mismatch or schema violation.

usage: check_recording.py FILE.mcap [--indexed]   (--indexed: read through the summary/index)
"""
import json
import struct
import sys
import zlib

import jsonschema
from mcap.reader import make_reader


def varint(b, i):
    value, shift = 0, 0
    while True:
        byte = b[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, i


def decode_sample(body):
    """The Sample in a v1 body (postcard ‖ crc32_le), or None for another message."""
    payload, crc = body[:-4], body[-4:]
    if zlib.crc32(payload).to_bytes(4, "little") != crc:
        raise ValueError("bad CRC in /raw/uplink")
    tag, i = varint(payload, 0)
    if tag != 1:
        return None
    seq, i = varint(payload, i)
    t_us, i = varint(payload, i)
    floats = struct.unpack_from("<8f", payload, i)
    return {
        "seq": seq,
        "t_us": t_us,
        "speed_rad_s": list(floats[0:2]),
        "reference_rad_s": list(floats[2:4]),
        "voltage_v": list(floats[4:6]),
        "command_v": list(floats[6:8]),
    }


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main():
    path = sys.argv[1]
    indexed = "--indexed" in sys.argv
    raw, json_samples, topics = [], [], {}
    validators, schema_errors, first_error = {}, 0, None
    with open(path, "rb") as f:
        reader = make_reader(f)
        if indexed and reader.get_summary() is None:
            print(json.dumps({"error": "no summary: not an indexed file"}))
            return 1
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            topics[channel.topic] = topics.get(channel.topic, 0) + 1
            if channel.message_encoding == "json":
                if _schema is None or _schema.encoding != "jsonschema":
                    schema_errors += 1
                    first_error = first_error or f"{channel.topic}: no JSON Schema"
                    continue
                v = validators.get(_schema.id)
                if v is None:
                    spec = json.loads(_schema.data)
                    v = jsonschema.validators.validator_for(spec)(spec)
                    validators[_schema.id] = v
                for e in v.iter_errors(json.loads(message.data)):
                    schema_errors += 1
                    first_error = first_error or f"{channel.topic}: {e.message}"
            if channel.topic == "/raw/uplink":
                s = decode_sample(message.data)
                if s is not None:
                    raw.append(s)
            elif channel.topic == "/uplink/sample":
                json_samples.append(json.loads(message.data))
    mismatches = 0
    for r, j in zip(raw, json_samples):
        for key in ("seq", "t_us"):
            mismatches += r[key] != j[key]
        for key in ("speed_rad_s", "reference_rad_s", "voltage_v", "command_v"):
            mismatches += [f32(x) for x in r[key]] != [f32(x) for x in j[key]]
    seqs = [s["seq"] for s in json_samples]
    gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
    result = {
        "samples": len(json_samples),
        "raw_samples": len(raw),
        "mismatches": mismatches + abs(len(raw) - len(json_samples)),
        "seq_gaps": gaps,
        "topics": topics,
        "schemas": len(validators),
        "schema_errors": schema_errors,
        "first_schema_error": first_error,
    }
    print(json.dumps(result))
    return 0 if result["mismatches"] == 0 and schema_errors == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
