#!/usr/bin/env python3
"""Independent reader check of a handover replay or live recording (the official `mcap` Python
package, with `mcap-protobuf-support` to decode Foxglove's protobuf messages).

Usage: .ci/check_mcap.py FILE [--bytes] [--live]

Prints, per topic: schema name, schema encoding, message encoding, message count (and bytes
with --bytes). Exits non-zero when the file does not read to its end, an expected topic or
schema is missing, a topic has no messages, a message does not decode with the schema the file
carries, or Foxglove's required fields are absent. --live checks a live.mcap (no per-run
metadata, no /joint_states or /log needed).
"""
import sys

try:
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover
    print("error: the Python 'mcap' package is missing (pip install mcap)", file=sys.stderr)
    sys.exit(2)
try:
    from mcap_protobuf.decoder import DecoderFactory
except ImportError:  # pragma: no cover
    print("error: the Python 'mcap-protobuf-support' package is missing "
          "(pip install mcap-protobuf-support)", file=sys.stderr)
    sys.exit(2)

# The channels of handover_viz (crates/handover_viz/src/lib.rs), all protobuf.
EXPECTED = {
    "/tf": "foxglove.FrameTransforms",
    "/robot": "foxglove.SceneUpdate",
    "/skeleton/fused": "foxglove.SceneUpdate",
    "/workspace": "foxglove.SceneUpdate",
    "/target": "foxglove.SceneUpdate",
    "/status": "handoverstatus.HandoverStatus",
    "/joint_states": "foxglove.JointStates",
    "/log": "foxglove.Log",
}
LIVE_OPTIONAL = {"/joint_states", "/log"}
SKELETON_PREFIX = "/skeleton/"
SCENE = "foxglove.SceneUpdate"
SAMPLES = 3  # decoded and checked messages per topic (all of /log and /workspace)


def check_message(topic, schema_name, msg, problems):
    """Foxglove's required fields, on a decoded protobuf message."""
    if schema_name == SCENE:
        if not msg.entities:
            problems.append(f"{topic}: scene update without entities")
        for e in msg.entities:
            if e.frame_id != "world" or not e.id or not e.HasField("timestamp"):
                problems.append(f"{topic}: entity lacks frame_id 'world', id or timestamp")
            if not (e.spheres or e.lines or e.cubes):
                problems.append(f"{topic}: entity {e.id!r} draws nothing")
    elif schema_name == "foxglove.FrameTransforms":
        if not msg.transforms:
            problems.append(f"{topic}: no transforms")
        for t in msg.transforms:
            if not (t.parent_frame_id and t.child_frame_id and t.HasField("translation")
                    and t.HasField("rotation") and t.HasField("timestamp")):
                problems.append(f"{topic}: transform lacks frames, translation, rotation or time")
    elif schema_name == "foxglove.JointStates":
        if not msg.joints or any(not j.name for j in msg.joints):
            problems.append(f"{topic}: joint states without named joints")
    elif schema_name == "handoverstatus.HandoverStatus":
        for field in ["stamp_s", "status", "phase", "latency_us"]:
            if not hasattr(msg, field):
                problems.append(f"{topic}: status lacks {field}")
        if not msg.status or not msg.phase:
            problems.append(f"{topic}: empty status or phase")
    elif schema_name == "foxglove.Log":
        if not msg.message:
            problems.append(f"{topic}: empty log message")


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    show_bytes = "--bytes" in sys.argv
    live = "--live" in sys.argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    path = args[0]
    counts, sizes, schemas, problems = {}, {}, {}, []
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                topic = channel.topic
                counts[topic] = counts.get(topic, 0) + 1
                sizes[topic] = sizes.get(topic, 0) + len(message.data)
                schemas[topic] = (schema.name if schema else "",
                                  schema.encoding if schema else "", channel.message_encoding)
                if message.log_time != message.publish_time:
                    problems.append(f"{topic}: log_time != publish_time")
                if counts[topic] <= SAMPLES or topic in ("/log", "/workspace"):
                    check_message(topic, schemas[topic][0], decoded, problems)
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            if reader.get_summary() is None:
                problems.append("the file has no summary section (not finished?)")
    except Exception as e:  # a truncated or corrupt file, an undecodable message
        print(f"error: {path}: does not read: {type(e).__name__}: {e}", file=sys.stderr)
        return 1

    width = max([len(t) for t in counts] + [5])
    for topic in sorted(counts):
        name, enc, menc = schemas[topic]
        extra = f"  {sizes[topic] / 1e6:8.2f} MB" if show_bytes else ""
        print(f"{topic:<{width}}  {name:<30} {enc:<9} {menc:<9} {counts[topic]:>8}{extra}")
    runs = metadata.get("handover.runs", {})
    print(f"total messages: {sum(counts.values())}, runs in metadata: {len(runs)}")

    for topic, schema in EXPECTED.items():
        if topic not in counts:
            if not (live and topic in LIVE_OPTIONAL):
                problems.append(f"missing topic {topic}")
        elif schemas[topic][0] != schema:
            problems.append(f"{topic}: schema {schemas[topic][0]!r}, expected {schema!r}")
    for topic, (name, enc, menc) in schemas.items():
        if enc != "protobuf" or menc != "protobuf":
            problems.append(f"{topic}: encodings {enc}/{menc}, expected protobuf/protobuf")
        if topic.startswith(SKELETON_PREFIX) and name != SCENE:
            problems.append(f"{topic}: schema {name!r}, expected {SCENE!r}")
        if topic not in EXPECTED and not topic.startswith(SKELETON_PREFIX):
            problems.append(f"unexpected topic {topic}")
    if not live:
        if not runs:
            problems.append("no handover.runs metadata")
        elif counts.get("/log", 0) != len(runs):
            problems.append("the /log run lines do not match the handover.runs metadata")
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
