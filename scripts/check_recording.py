#!/usr/bin/env python3
"""Check a mimic recording (the MCAP file `mimic record` writes) with an
independent reader: the `mcap` package from PyPI (`pip install mcap`).

    python3 scripts/check_recording.py FILE.mcap [--json] [--allow-loss]

Checks:
  - the MCAP profile is "mimic" and the file reads to its end (summary,
    CRCs as the mcap reader checks them);
  - every known channel has its expected schema name, schema encoding
    "jsonschema" and message encoding "json", and every schema is valid JSON;
  - every message is valid JSON, with the keys its channel needs;
  - log time == publish time == cycle * period (ns) on the mimic channels;
  - state cycles are strictly contiguous (no gap, no repeat, no reordering);
  - marker observations: found <=> u, v are numbers; frame numbers increase;
  - camera images: format "png", data base64 of a PNG;
  - the "mimicd" metadata record (config, prefix, period_s, contract_version,
    format_version) and the final "recording" record (counts that match the
    messages; lost_* are zero unless --allow-loss).

Prints a summary (or one JSON object with --json). Exit 0 when every check
passes, 1 on any problem (each one is listed), 2 on bad usage or an
unreadable file.
"""

import argparse
import base64
import binascii
import json
import math
import sys

try:
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover - depends on the machine
    print("check_recording: the 'mcap' package is missing: pip install mcap", file=sys.stderr)
    sys.exit(2)

CHANNELS = {
    "/mimic/state": "mimic.StateSample",
    "/mimic/commands": "mimic.CommandRecord",
    "/mimic/goal_events": "mimic.GoalEvent",
    "/mimic/scene": "mimic.SceneSample",
    "/mimic/markers": "mimic.MarkerObservation",
    "/mimic/camera": "foxglove.CompressedImage",
}
REQUIRED_CHANNELS = ["/mimic/state", "/mimic/commands", "/mimic/goal_events", "/mimic/scene",
                     "/mimic/markers"]
KEYS = {
    "/mimic/state": ["cycle", "time_s", "period_s", "mode", "mode_code", "fault", "fault_code",
                     "fault_joint", "goal_id", "joints", "joint_vel", "setpoint", "setpoint_vel",
                     "setpoint_acc", "ee", "deadline_misses", "compute_ns", "backend",
                     "backend_code", "limits"],
    "/mimic/commands": ["sequence", "reply", "request"],
    "/mimic/goal_events": ["cycle", "time_s", "kind", "kind_code", "reason", "reason_code",
                           "goal_id", "request_id", "joints", "ee"],
    "/mimic/scene": ["revision", "cycle", "count", "table_z", "workspace", "marker_radius",
                     "marker_offset", "obstacles"],
    "/mimic/markers": ["frame", "cycle", "time_s", "found", "u", "v", "status", "pixels",
                       "width", "height", "scene_revision"],
    "/mimic/camera": ["timestamp", "frame_id", "data", "format"],
}
NON_FINITE = ("NaN", "Infinity", "-Infinity")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MAX_PROBLEMS_PER_KIND = 10


class Problems:
    """Collects problems, at most a few of each kind printed in full."""

    def __init__(self):
        self.items = []
        self.counts = {}

    def add(self, kind, text):
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if n <= MAX_PROBLEMS_PER_KIND:
            self.items.append(text)
        elif n == MAX_PROBLEMS_PER_KIND + 1:
            self.items.append(f"... more problems of kind '{kind}' not listed")

    def __bool__(self):
        return bool(self.counts)


def is_float(v):
    """A recording's float: a JSON number, or one of the non-finite strings."""
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, str) and (v in NON_FINITE or (v.startswith("NaN(0x") and v.endswith(")")))


def float_vector(v, n):
    return isinstance(v, list) and len(v) == n and all(is_float(x) for x in v)


def round_half_away(x):
    """Rounds like Rust's f64::round (half away from zero), for x >= 0."""
    f = math.floor(x)
    return f + 1 if x - f >= 0.5 else f


def cycle_of(topic, msg):
    if topic == "/mimic/commands":
        return msg["reply"]["cycle"]
    if topic == "/mimic/camera":
        return None
    return msg["cycle"]


def check(path, allow_loss):
    problems = Problems()
    counts = {t: 0 for t in CHANNELS}
    summary = {"path": path}
    last_cycle = None
    first_cycle = None
    gaps = 0
    last_frame = None
    found = 0
    metadata = {}

    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary["profile"] = header.profile
        summary["library"] = header.library
        if header.profile != "mimic":
            problems.add("profile", f"MCAP profile is '{header.profile}', expected 'mimic'")
        file_summary = reader.get_summary()
        if file_summary is None:
            problems.add("summary", "the file has no summary section (not finalised?)")
        else:
            for ch in file_summary.channels.values():
                sc = file_summary.schemas.get(ch.schema_id)
                expected = CHANNELS.get(ch.topic)
                if expected is None:
                    continue
                if sc is None:
                    problems.add("schema", f"channel {ch.topic} has no schema")
                    continue
                if sc.name != expected:
                    problems.add("schema", f"channel {ch.topic}: schema '{sc.name}', expected '{expected}'")
                if sc.encoding != "jsonschema":
                    problems.add("schema", f"channel {ch.topic}: schema encoding '{sc.encoding}', expected 'jsonschema'")
                if ch.message_encoding != "json":
                    problems.add("schema", f"channel {ch.topic}: message encoding '{ch.message_encoding}', expected 'json'")
                try:
                    doc = json.loads(sc.data)
                    if doc.get("title") != expected:
                        problems.add("schema", f"schema of {ch.topic} has title '{doc.get('title')}'")
                except ValueError as e:
                    problems.add("schema", f"schema of {ch.topic} is not JSON: {e}")
            topics = {ch.topic for ch in file_summary.channels.values()}
            for t in REQUIRED_CHANNELS:
                if t not in topics:
                    problems.add("channel", f"channel {t} is missing")

        for rec in reader.iter_metadata():
            metadata[rec.name] = dict(rec.metadata)
        daemon = metadata.get("mimicd")
        period_s = None
        if daemon is None:
            problems.add("metadata", "no 'mimicd' metadata record")
        else:
            for key in ("config", "prefix", "period_s", "contract_version", "format_version"):
                if key not in daemon:
                    problems.add("metadata", f"'mimicd' metadata lacks '{key}'")
            try:
                period_s = float(daemon.get("period_s", "nan"))
                if not (period_s > 0 and math.isfinite(period_s)):
                    raise ValueError
            except ValueError:
                problems.add("metadata", f"'mimicd' period_s is '{daemon.get('period_s')}'")
                period_s = None
            summary["prefix"] = daemon.get("prefix")
            summary["contract_version"] = daemon.get("contract_version")

        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            if topic not in CHANNELS:
                continue
            index = counts[topic]
            counts[topic] += 1
            where = f"message {index} on {topic}"
            try:
                msg = json.loads(message.data)
            except ValueError as e:
                problems.add("json", f"{where} is not JSON: {e}")
                continue
            missing = [k for k in KEYS[topic] if k not in msg]
            if missing:
                problems.add("keys", f"{where} lacks {', '.join(missing)}")
                continue
            if message.log_time != message.publish_time:
                problems.add("time", f"{where}: log time {message.log_time} != publish time {message.publish_time}")
            cycle = cycle_of(topic, msg)
            if cycle is not None and period_s is not None:
                expected_ns = round_half_away(cycle * period_s * 1e9)
                if message.log_time != expected_ns:
                    problems.add("time", f"{where}: log time {message.log_time} ns, cycle {cycle} * period says {expected_ns}")
            if topic == "/mimic/state":
                for key in ("joints", "joint_vel", "setpoint", "setpoint_vel", "setpoint_acc"):
                    if not float_vector(msg[key], 6):
                        problems.add("state", f"{where}: {key} is not six numbers")
                if not float_vector(msg["ee"], 3):
                    problems.add("state", f"{where}: ee is not three numbers")
                c = msg["cycle"]
                if first_cycle is None:
                    first_cycle = c
                elif c != last_cycle + 1:
                    gaps += 1
                    if c > last_cycle:
                        what = f"{c - last_cycle - 1} cycles missing after cycle {last_cycle}"
                    else:
                        what = f"cycle {c} after cycle {last_cycle} (repeat or out of order)"
                    problems.add("cycles", f"state cycles are not contiguous: {what}")
                last_cycle = c
            elif topic == "/mimic/markers":
                if msg["found"]:
                    found += 1
                    if not (is_float(msg["u"]) and is_float(msg["v"])) or msg["u"] is None:
                        problems.add("marker", f"{where}: found but u, v are not numbers")
                elif msg["u"] is not None or msg["v"] is not None:
                    problems.add("marker", f"{where}: not found but u, v are set")
                if last_frame is not None and msg["frame"] <= last_frame:
                    problems.add("marker", f"{where}: frame {msg['frame']} after frame {last_frame}")
                last_frame = msg["frame"]
            elif topic == "/mimic/camera":
                if msg["format"] != "png":
                    problems.add("image", f"{where}: format '{msg['format']}', expected 'png'")
                try:
                    data = base64.b64decode(msg["data"], validate=True)
                    if not data.startswith(PNG_MAGIC):
                        problems.add("image", f"{where}: data is not a PNG")
                except (binascii.Error, ValueError, TypeError) as e:
                    problems.add("image", f"{where}: data is not base64: {e}")
                ts = msg["timestamp"]
                if ts.get("sec", 0) * 1_000_000_000 + ts.get("nsec", 0) != message.log_time:
                    problems.add("image", f"{where}: timestamp differs from the log time")

    rec = metadata.get("recording")
    if rec is None:
        problems.add("metadata", "no 'recording' metadata record: the recorder did not finalise the file")
    else:
        names = {"states": "/mimic/state", "commands": "/mimic/commands",
                 "events": "/mimic/goal_events", "scenes": "/mimic/scene",
                 "markers": "/mimic/markers", "images": "/mimic/camera"}
        for key, topic in names.items():
            if rec.get(key) != str(counts[topic]):
                problems.add("metadata", f"'recording' says {key} = {rec.get(key)}, the file holds {counts[topic]}")
        for key in ("lost_states", "lost_frames", "dropped", "dropped_images"):
            value = rec.get(key)
            if value is None:
                problems.add("metadata", f"'recording' metadata lacks '{key}'")
            elif value != "0" and not allow_loss:
                problems.add("loss", f"the recorder reported {key} = {value}")
        if rec.get("lost_states", "0") == "0" and gaps:
            problems.add("loss", "state cycles have gaps the recorder did not report")
        summary["ended_by"] = rec.get("ended_by")
        summary["lost_states"] = int(rec.get("lost_states", "0"))
        summary["lost_frames"] = int(rec.get("lost_frames", "0"))

    summary.update({
        "states": counts["/mimic/state"],
        "commands": counts["/mimic/commands"],
        "events": counts["/mimic/goal_events"],
        "scenes": counts["/mimic/scene"],
        "markers": counts["/mimic/markers"],
        "markers_found": found,
        "images": counts["/mimic/camera"],
        "first_cycle": first_cycle,
        "last_cycle": last_cycle,
        "problems": problems.items,
        "ok": not problems,
    })
    return summary


def main():
    parser = argparse.ArgumentParser(description="Check a mimic recording (MCAP).")
    parser.add_argument("file", help="the .mcap file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--allow-loss", action="store_true",
                        help="do not fail on data loss the recorder reported")
    args = parser.parse_args()
    try:
        summary = check(args.file, args.allow_loss)
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"check_recording: cannot read {args.file}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # the mcap reader raises its own types for damaged files
        print(f"check_recording: cannot read {args.file}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
    else:
        span = (f"cycles {summary['first_cycle']}..={summary['last_cycle']}"
                if summary["first_cycle"] is not None else "no state samples")
        print(f"{args.file}: {span}: {summary['states']} states, {summary['commands']} commands, "
              f"{summary['events']} goal events, {summary['scenes']} scene revisions, "
              f"{summary['markers']} marker observations ({summary['markers_found']} found), "
              f"{summary['images']} images; ended by {summary.get('ended_by')}")
        if summary["ok"]:
            print("OK: every check passed")
        else:
            print(f"FAILED: {len(summary['problems'])} problems:")
            for p in summary["problems"]:
                print(f"  - {p}")
    return 0 if summary["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
