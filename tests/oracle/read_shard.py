"""Reads a drape shard with the official MCAP readers and prints what it found as JSON.

Usage: read_shard.py SHARD.mcap
This is how users open drape datasets (mcap + mcap-ros2-support, as Foxglove and rosbag2 do).
"""
import json
import sys

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

path = sys.argv[1]
out = {"topics": {}, "schemas": {}, "depth": [], "mask_sum": [], "pose": [], "k": [], "metadata": {}, "attachments": []}
with open(path, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    summary = reader.get_summary()
    for ch in summary.channels.values():
        out["schemas"][ch.topic] = summary.schemas[ch.schema_id].name
        out["topics"][ch.topic] = summary.statistics.channel_message_counts[ch.id]
    for schema, channel, message, ros in reader.iter_decoded_messages():
        if channel.topic == "/camera/depth/image":
            assert ros.encoding == "32FC1", ros.encoding
            d = np.frombuffer(bytes(ros.data), dtype="<f4").reshape(ros.height, ros.width)
            out["depth"].append([float(np.nanmin(d)), float(np.nanmax(d)), int(np.isnan(d).sum()), float(np.nansum(d))])
        elif channel.topic == "/camera/depth/mask":
            assert ros.encoding == "mono8", ros.encoding
            out["mask_sum"].append(int(np.frombuffer(bytes(ros.data), dtype=np.uint8).astype(np.int64).sum()))
        elif channel.topic == "/camera/depth/camera_info":
            out["k"].append(list(ros.k))
        elif channel.topic == "/camera/pose":
            p, q = ros.pose.position, ros.pose.orientation
            out["pose"].append([p.x, p.y, p.z, q.x, q.y, q.z, q.w])
    for rec in reader.iter_metadata():
        out["metadata"][rec.name] = dict(rec.metadata)
    for att in reader.iter_attachments():
        out["attachments"].append([att.name, att.media_type, len(att.data)])
print(json.dumps(out))
