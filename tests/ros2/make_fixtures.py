#!/usr/bin/env python3
"""Golden bytes for the ROS 2 codec, made by an implementation this project did not write.

Serialises one message of every type the agent exchanges with the pure-Python `rosbags`
package (its Jazzy type store) and writes each CDR payload to ros2/tests/fixtures/<name>.cdr,
the RIHS01 type hashes to ros2/tests/fixtures/hashes.txt, one big-endian payload (which the
agent must refuse by name) and an rmw_zenoh attachment serialised with eclipse-zenoh's own
zenoh-ext serializer. The Rust test ros2/tests/golden.rs builds the same messages field for
field, so the values below and there must stay the same.

Run once, and again only when a message is added:

    pip install rosbags==0.11.9 eclipse-zenoh==1.10.2
    python3 tests/ros2/make_fixtures.py [OUT_DIR]

tests/it/ros2/fixtures.rs runs it into a temporary folder and checks that the committed
fixtures are exactly what it writes.
"""

import math
import pathlib
import sys

import numpy as np
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import Int64, z_serialize

TYPES = [
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "sensor_msgs/msg/LaserScan",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/Joy",
    "tf2_msgs/msg/TFMessage",
    "nav_msgs/msg/OccupancyGrid",
]


def main():
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else (
        pathlib.Path(__file__).resolve().parents[2] / "ros2" / "tests" / "fixtures")
    out.mkdir(parents=True, exist_ok=True)
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    # the hashes are the same in every store from Humble's type definitions on
    hashes = {t: ts.hash_rihs01(t) for t in TYPES}
    for store in (Stores.ROS2_HUMBLE, Stores.ROS2_KILTED):
        other = get_typestore(store)
        for t in TYPES:
            assert other.hash_rihs01(t) == hashes[t], (store, t)
    (out / "hashes.txt").write_text("".join(f"{t} {h}\n" for t, h in hashes.items()))

    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    Vector3 = T["geometry_msgs/msg/Vector3"]
    Point = T["geometry_msgs/msg/Point"]
    Quaternion = T["geometry_msgs/msg/Quaternion"]
    Pose = T["geometry_msgs/msg/Pose"]
    Twist = T["geometry_msgs/msg/Twist"]
    Transform = T["geometry_msgs/msg/Transform"]

    def header(sec, nanosec, frame):
        return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame)

    def quaternion(z, w):  # literals, no trigonometry: both sides write the same bits
        return Quaternion(x=0.0, y=0.0, z=z, w=w)

    def twist(v, w):
        return Twist(linear=Vector3(x=v, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=w))

    f32 = lambda values: np.array(values, dtype=np.float32)
    messages = {
        "twist": (Twist(linear=Vector3(x=0.5, y=0.0, z=0.0),
                        angular=Vector3(x=0.0, y=0.0, z=0.25)), "geometry_msgs/msg/Twist"),
        "twist_stamped": (T["geometry_msgs/msg/TwistStamped"](
            header=header(1_700_000_000, 123_456_789, "base_link"), twist=twist(0.3, -0.4)),
            "geometry_msgs/msg/TwistStamped"),
        "laser_scan": (T["sensor_msgs/msg/LaserScan"](
            header=header(12, 500_000_000, "laser_frame"),
            angle_min=-math.pi, angle_max=math.pi, angle_increment=math.pi / 4,
            time_increment=0.0001, scan_time=0.1, range_min=0.05, range_max=8.0,
            ranges=f32([1.5, math.inf, math.nan, -math.inf, 0.25, 8.0, 3.0, 2.0]),
            intensities=f32([100.0, 0.0, 0.0, 0.0, 50.5, 1.0, 2.0, 3.0])),
            "sensor_msgs/msg/LaserScan"),
        "laser_scan_empty": (T["sensor_msgs/msg/LaserScan"](
            header=header(0, 0, ""), angle_min=0.0, angle_max=0.0, angle_increment=0.0,
            time_increment=0.0, scan_time=0.0, range_min=0.0, range_max=0.0,
            ranges=f32([]), intensities=f32([])), "sensor_msgs/msg/LaserScan"),
        "odometry": (T["nav_msgs/msg/Odometry"](
            header=header(5, 6, "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=Pose(position=Point(x=1.25, y=-2.5, z=0.0), orientation=quaternion(0.6, 0.8)),
                covariance=np.array([i * 0.01 for i in range(36)], dtype=np.float64)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=twist(0.4, 0.1),
                covariance=np.array([-i * 0.5 for i in range(36)], dtype=np.float64))),
            "nav_msgs/msg/Odometry"),
        "joy": (T["sensor_msgs/msg/Joy"](
            header=header(7, 8, "joy"), axes=f32([0.0, 1.0, -0.5, 0.25]),
            buttons=np.array([0, 1, 0, 0, 1], dtype=np.int32)), "sensor_msgs/msg/Joy"),
        "tf_message": (T["tf2_msgs/msg/TFMessage"](transforms=[
            T["geometry_msgs/msg/TransformStamped"](
                header=header(100, 200, "map"), child_frame_id="odom",
                transform=Transform(translation=Vector3(x=1.0, y=2.0, z=0.0), rotation=quaternion(0.28, 0.96))),
            T["geometry_msgs/msg/TransformStamped"](
                header=header(101, 201, "odom"), child_frame_id="base_link",
                transform=Transform(translation=Vector3(x=-0.5, y=0.25, z=0.1),
                                    rotation=Quaternion(x=0.1, y=0.2, z=0.3, w=0.9))),
        ]), "tf2_msgs/msg/TFMessage"),
        "occupancy_grid": (T["nav_msgs/msg/OccupancyGrid"](
            header=header(9, 10, "map"),
            info=T["nav_msgs/msg/MapMetaData"](
                map_load_time=Time(sec=1, nanosec=2), resolution=0.05, width=4, height=3,
                origin=Pose(position=Point(x=-1.0, y=-2.0, z=0.0), orientation=quaternion(0.0, 1.0))),
            data=np.array([0, 100, -1, 50, 0, 0, 100, 100, -1, -1, 0, 25], dtype=np.int8)),
            "nav_msgs/msg/OccupancyGrid"),
    }
    for name, (msg, typename) in messages.items():
        (out / f"{name}.cdr").write_bytes(bytes(ts.serialize_cdr(msg, typename)))
    scan, scan_type = messages["laser_scan"]
    (out / "laser_scan_big_endian.cdr").write_bytes(
        bytes(ts.serialize_cdr(scan, scan_type, little_endian=False)))

    # rmw_zenoh's attachment: (int64 sequence number, int64 source timestamp, 16-byte GID)
    gid = bytes(range(0xA0, 0xB0))
    attachment = z_serialize((Int64(7), Int64(1_700_000_000_123_456_789), gid))
    (out / "attachment.bin").write_bytes(attachment.to_bytes())
    print(f"wrote {len(messages) + 3} fixtures to {out}")


if __name__ == "__main__":
    main()
