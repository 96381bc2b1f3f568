"""An LCM log as MCAP, for Foxglove, Lichtblick and the `mcap` library.

Every decodable channel is written under its own name with its LCM type as a JSON Schema
(`botlab.logs.lcm_json`), one JSON message per event, at the event's logger timestamp (log and
publish time). Scans, maps, poses and paths are also written in Foxglove's well-known schemas
(`botlab.logs.foxglove`) on `/foxglove/<channel>`, and the SLAM pose (else the true pose, else
odometry) as the map -> base_link transform on `/tf`, so the 3D panel draws them as they are.
Events of unknown types and LCM's own channels are counted and left out.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field

from botlab.channels import W20, ChannelProfile, detect_profile
from botlab.errors import BotlabError
from botlab.logs import foxglove, lcm_json
from botlab.logs.reader import log_channels, read_events
from botlab.msgs import registry

FOXGLOVE_PREFIX = "/foxglove/"
TF_TOPIC = "/tf"


@dataclass
class McapExport:
    path: str
    profile: ChannelProfile
    messages: Counter = field(default_factory=Counter)      # channel -> events written
    schemas: dict[str, str] = field(default_factory=dict)   # channel -> schema name
    foxglove: Counter = field(default_factory=Counter)      # topic -> messages in a well-known schema
    skipped: Counter = field(default_factory=Counter)       # channel -> events left out
    tf_channel: str | None = None


def _transform_channel(channels: set[str], profile: ChannelProfile) -> str | None:
    for name in (profile.slam_pose, profile.true_pose, profile.odometry):
        if name in channels:
            return name
    return None


def export_mcap(log_path: str, out_path: str, profile: ChannelProfile | None = None) -> McapExport:
    """Write `log_path` as MCAP to `out_path`; LogFormatError (after writing what was read) on a broken log."""
    from mcap.writer import Writer

    channels = log_channels(log_path)
    profile = profile or detect_profile(channels)
    result = McapExport(out_path, profile, tf_channel=_transform_channel(channels, profile))
    clockwise = profile is W20
    try:
        stream = open(out_path, "wb")
    except OSError as exc:
        raise BotlabError(f"cannot write {out_path}: {exc.strerror or exc}") from None
    with stream:
        writer = Writer(stream)
        writer.start(profile="", library="botlab")
        schema_ids: dict[str, int] = {}
        channel_ids: dict[tuple[str, str], int] = {}

        def channel_id(topic: str, schema_name: str, schema: dict) -> int:
            key = (topic, schema_name)
            if key not in channel_ids:
                if schema_name not in schema_ids:
                    schema_ids[schema_name] = writer.register_schema(schema_name, "jsonschema", lcm_json.dumps(schema))
                channel_ids[key] = writer.register_channel(topic, "json", schema_ids[schema_name])
            return channel_ids[key]

        seq = 0
        try:
            for event in read_events(log_path):
                if event.channel in registry.LCM_INTERNAL_CHANNELS:
                    result.skipped[event.channel] += 1
                    continue
                try:
                    msg = registry.decode(event.data)
                except ValueError:
                    msg = None
                if msg is None:
                    result.skipped[event.channel] += 1
                    continue
                cls = type(msg)
                name = registry.type_name(cls)
                t_ns = event.timestamp * 1000
                cid = channel_ids.get((event.channel, name))
                if cid is None:
                    cid = channel_id(event.channel, name, lcm_json.json_schema(cls, name))
                    result.schemas[event.channel] = name
                seq += 1
                writer.add_message(cid, t_ns, lcm_json.dumps(lcm_json.to_plain(msg)), t_ns, seq)
                result.messages[event.channel] += 1
                for topic, schema_name, body in _well_known(event.channel, msg, clockwise, result.tf_channel):
                    seq += 1
                    fid = channel_ids.get((topic, schema_name)) or channel_id(topic, schema_name,
                                                                                foxglove.SCHEMAS[schema_name])
                    writer.add_message(fid, t_ns, lcm_json.dumps(body), t_ns, seq)
                    result.foxglove[topic] += 1
        finally:
            writer.finish()
    return result


def _well_known(channel: str, msg, clockwise: bool, tf_channel: str | None):
    kind = foxglove.kind_of(msg)
    topic = FOXGLOVE_PREFIX + channel
    if kind == "scan":
        yield topic, "foxglove.LaserScan", foxglove.laser_scan(msg, clockwise)
    elif kind == "grid":
        yield topic, "foxglove.Grid", foxglove.grid(msg)
    elif kind == "path":
        yield topic, "foxglove.PosesInFrame", foxglove.poses_in_frame(msg)
    elif kind == "pose":
        yield topic, "foxglove.PoseInFrame", foxglove.pose_in_frame(msg)
        if channel == tf_channel:
            yield TF_TOPIC, "foxglove.FrameTransform", foxglove.frame_transform(msg)


def check_writable(out_path: str) -> None:
    """A clear error before any work when the output cannot be written."""
    folder = os.path.dirname(os.path.abspath(out_path))
    if not os.path.isdir(folder):
        raise BotlabError(f"cannot write {out_path}: no folder {folder}")
    if os.path.isdir(out_path):
        raise BotlabError(f"cannot write {out_path}: it is a folder")
    if not os.access(folder, os.W_OK) or (os.path.exists(out_path) and not os.access(out_path, os.W_OK)):
        raise BotlabError(f"cannot write {out_path}: permission denied")
