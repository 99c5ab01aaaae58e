#!/usr/bin/env python3
"""Open an EFDS recording with the independent ``mcap`` reader (``pip install mcap``) and
print what it holds as one JSON line: every channel with its schema, message count and the
recorder's missed-sample count, and whether every message decodes as JSON with exactly the
fields its JSON schema lists (checked recursively, arrays by their ``maxItems``).

    python3 python/tools/check_recording.py run.mcap

Exit status 0 when the file reads and every message matches its schema, 1 otherwise,
2 when the ``mcap`` package is missing.
"""

import json
import sys


def schema_mismatch(schema, value, path=""):
    """The first place where ``value`` does not have the shape ``schema`` describes."""
    kind = schema.get("type")
    if isinstance(kind, list):
        kind = [k for k in kind if k != "null"][0]
    if kind == "object":
        if not isinstance(value, dict):
            return f"{path or '.'}: expected an object"
        wanted = set(schema.get("properties", {}))
        if set(value) != wanted:
            return f"{path or '.'}: fields {sorted(set(value) ^ wanted)} differ from the schema"
        for key, sub in schema["properties"].items():
            bad = schema_mismatch(sub, value[key], f"{path}.{key}")
            if bad:
                return bad
        return None
    if kind == "array":
        if not isinstance(value, list):
            return f"{path}: expected an array"
        if "maxItems" in schema and len(value) != schema["maxItems"]:
            return f"{path}: {len(value)} items, the schema says {schema['maxItems']}"
        items = schema.get("items", {})
        for i, item in enumerate(value):
            bad = schema_mismatch(items, item, f"{path}[{i}]")
            if bad:
                return bad
        return None
    if kind in ("number", "integer"):
        # NaN is recorded as null.
        if value is not None and not isinstance(value, (int, float)):
            return f"{path}: expected a number"
        return None
    return None


def main(argv):
    try:
        from mcap.reader import make_reader
    except ImportError:
        print("the mcap package is missing: pip install mcap", file=sys.stderr)
        return 2
    path = argv[1]
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
        counts = summary.statistics.channel_message_counts
        schemas = {cid: json.loads(s.data) for cid, s in summary.schemas.items()}
        channels = {}
        for cid, channel in summary.channels.items():
            channels[channel.topic] = {
                "schema": summary.schemas[channel.schema_id].name,
                "schema_encoding": summary.schemas[channel.schema_id].encoding,
                "message_encoding": channel.message_encoding,
                "messages": counts.get(cid, 0),
                "missed": int(metadata.get("efds.missed_samples", {}).get(channel.topic, -1)),
            }
        mismatches = []
        decoded = 0
        for schema, channel, message in reader.iter_messages():
            value = json.loads(message.data)
            decoded += 1
            bad = schema_mismatch(schemas[schema.id], value)
            if bad and len(mismatches) < 10:
                mismatches.append(f"{channel.topic}: {bad}")
    print(
        json.dumps(
            {
                "channels": channels,
                "decoded": decoded,
                "mismatches": mismatches,
                "metadata": metadata,
                "attachments": attachments,
            }
        )
    )
    return 0 if not mismatches else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
