#!/usr/bin/python3
"""Summarise a ROS 1 bag as JSON with Debian's python3-rosbag (an independent
reader: rosbag's Python implementation, messages decoded from the definitions
stored in the bag by genpy). Usage: read_bag.py BAG > summary.json

Per topic: type, count, the header stamps (ns) or bag times, and per message
type the fields a consumer relies on: Image (encoding, width, height, step,
len(data)), PointCloud2 (fields, point_step, width, height, is_bigendian),
CameraInfo (K, P, distortion_model), TFMessage (frame ids, translation,
rotation), String (data)."""
import json
import sys

import rosbag


def summary(path):
    out = {}
    with rosbag.Bag(path) as bag:
        info = bag.get_type_and_topic_info().topics
        for topic, t in info.items():
            out[topic] = {"type": t.msg_type, "count": t.message_count, "stamps": [], "messages": []}
        for topic, msg, when in bag.read_messages():
            entry = out[topic]
            header = getattr(msg, "header", None)
            entry["stamps"].append((header.stamp if header else when).to_nsec())
            m = {}
            if entry["type"] == "sensor_msgs/Image":
                m = {"encoding": msg.encoding, "width": msg.width, "height": msg.height, "step": msg.step,
                     "bytes": len(msg.data), "frame_id": msg.header.frame_id}
            elif entry["type"] == "sensor_msgs/PointCloud2":
                m = {"fields": [[f.name, f.offset, f.datatype, f.count] for f in msg.fields],
                     "point_step": msg.point_step, "width": msg.width, "height": msg.height,
                     "is_bigendian": bool(msg.is_bigendian), "bytes": len(msg.data), "frame_id": msg.header.frame_id}
            elif entry["type"] == "sensor_msgs/CameraInfo":
                m = {"K": list(msg.K), "P": list(msg.P), "distortion_model": msg.distortion_model,
                     "width": msg.width, "height": msg.height}
            elif entry["type"] == "tf2_msgs/TFMessage":
                m = {"transforms": [[t.header.frame_id, t.child_frame_id,
                                     [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
                                     [t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y,
                                      t.transform.rotation.z]] for t in msg.transforms]}
            elif entry["type"] == "std_msgs/String":
                m = {"data": msg.data}
            entry["messages"].append(m)
    return out


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.stderr.write("usage: read_bag.py BAG\n")
        sys.exit(2)
    json.dump(summary(sys.argv[1]), sys.stdout)
