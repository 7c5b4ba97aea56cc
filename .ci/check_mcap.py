#!/usr/bin/env python3
"""Independent reader check of a handover replay (the official `mcap` Python package).

Usage: .ci/check_mcap.py FILE [--bytes]

Prints, per topic: schema name, schema encoding, message encoding, message count (and bytes
with --bytes). Exits non-zero when an expected topic or schema is missing, a topic has no
messages, a JSON message does not parse, or Foxglove's required fields are absent.
"""
import json
import sys

try:
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover
    print("error: the Python 'mcap' package is missing (pip install mcap)", file=sys.stderr)
    sys.exit(2)

EXPECTED = {
    "/tf": "foxglove.FrameTransforms",
    "/robot": "foxglove.SceneUpdate",
    "/human/fused": "foxglove.SceneUpdate",
    "/volumes": "foxglove.SceneUpdate",
    "/targets": "foxglove.SceneUpdate",
    "/joint_states": "handover.JointState",
    "/controller/status": "handover.ControllerStatus",
    "/run": "handover.RunInfo",
}
OPTIONAL = {
    "/human/sensor_a": "foxglove.SceneUpdate",
    "/human/sensor_b": "foxglove.SceneUpdate",
}
ENTITY_KEYS = ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows",
               "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"]


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    show_bytes = "--bytes" in sys.argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    path = args[0]
    counts, sizes, schemas, problems = {}, {}, {}, []
    last_time = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            sizes[topic] = sizes.get(topic, 0) + len(message.data)
            schemas[topic] = (schema.name if schema else "", schema.encoding if schema else "",
                              channel.message_encoding)
            if message.log_time != message.publish_time:
                problems.append(f"{topic}: log_time != publish_time")
            if counts[topic] <= 3 or topic == "/run":
                # Parse a sample of every topic (all /run messages).
                try:
                    msg = json.loads(message.data)
                except ValueError as e:
                    problems.append(f"{topic}: message is not JSON ({e})")
                    continue
                if schemas[topic][0] == "foxglove.SceneUpdate":
                    for e in msg.get("entities", []):
                        missing = [k for k in ENTITY_KEYS if k not in e]
                        if missing:
                            problems.append(f"{topic}: entity lacks {missing}")
                if schemas[topic][0] == "foxglove.FrameTransforms":
                    for t in msg.get("transforms", []):
                        for k in ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]:
                            if k not in t:
                                problems.append(f"{topic}: transform lacks {k}")
            last_time[topic] = message.log_time
        if summary is not None:
            for sid, schema in summary.schemas.items():
                try:
                    json.loads(schema.data)
                except ValueError as e:
                    problems.append(f"schema {schema.name}: not JSON ({e})")
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}

    width = max([len(t) for t in counts] + [5])
    for topic in sorted(counts):
        name, enc, menc = schemas[topic]
        extra = f"  {sizes[topic] / 1e6:8.2f} MB" if show_bytes else ""
        print(f"{topic:<{width}}  {name:<28} {enc:<11} {menc:<5} {counts[topic]:>8}{extra}")
    print(f"total messages: {sum(counts.values())}, runs in metadata: {len(metadata.get('handover.runs', {}))}")

    for topic, schema in EXPECTED.items():
        if topic not in counts:
            problems.append(f"missing topic {topic}")
        elif schemas[topic][0] != schema:
            problems.append(f"{topic}: schema {schemas[topic][0]!r}, expected {schema!r}")
        elif schemas[topic][1] != "jsonschema" or schemas[topic][2] != "json":
            problems.append(f"{topic}: encodings {schemas[topic][1:]}, expected jsonschema/json")
    for topic, schema in OPTIONAL.items():
        if topic in counts and schemas[topic][0] != schema:
            problems.append(f"{topic}: schema {schemas[topic][0]!r}, expected {schema!r}")
    if "/run" in counts and counts["/run"] != len(metadata.get("handover.runs", {})):
        problems.append("the /run messages do not match the handover.runs metadata")
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
