#!/usr/bin/env python3
"""A fake ROS 2 base speaking rmw_zenoh, written with libraries this project did not write:
eclipse-zenoh (the Zenoh protocol, zenoh-ext's serializer and advanced publisher) and rosbags
(ROS 2 CDR). It plays a wheelchair base the way a Jazzy robot's nodes would appear on the graph:

- declares rmw_zenoh liveliness tokens for its node, its publishers and its subscription;
- publishes /map and /tf_static (transient local: advanced publishers with a cache, published
  before the agent is there), /odom and /tf at 50 Hz, /scan at 10 Hz, /joy at 50 Hz, every
  sample on rmw_zenoh's data key with rmw_zenoh's 33-byte attachment;
- subscribes /cmd_vel and drives a simulated chair with it (acceleration-limited, a 0.5 s
  command timeout as ros2_control has), in a 10 m x 6 m room with a wall 3.0 m ahead of the
  chair's axle.

It checks that the agent's liveliness tokens are exactly the strings rmw_zenoh would declare,
that every /cmd_vel sample carries a valid attachment, then runs SPEC section 9 case 1 (full
forward for 8 s towards the wall) and, backing away, lets the joystick go stale and measures
how long /cmd_vel takes to read zero. Prints one JSON line; exits non-zero on a failure.

    python3 tests/interop/ros2_fake_base.py --connect tcp/127.0.0.1:7447 --agent-zid <zid>

Needs: pip install eclipse-zenoh==1.10.2 rosbags==0.11.9 numpy
"""

import argparse
import json
import math
import sys
import threading
import time

import numpy as np
import zenoh
import zenoh.ext as zext
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
FOOTPRINT = [(-0.24, -0.25), (0.48, -0.25), (0.48, 0.25), (-0.24, 0.25)]
ROOM = (10.0, 6.0)
WALL_X = 5.0  # the wall's face; the wall spans x in [5.0, 5.1]
START = (2.0, 3.0, 0.0)
ACCEL = (1.0, 1.5)  # m/s^2, rad/s^2
RATE_HZ = 50.0
CMD_TIMEOUT_S = 0.5

# rmw_zenoh's QoS chunks: sensor data (best effort, depth 5), default (depth 10), tf (depth 100),
# latched (transient local, depth 1), tf_static subscriptions (transient local, depth 100)
QOS_SENSOR = "2::,5:,:,:,,"
QOS_DEFAULT = "::,10:,:,:,,"
QOS_TF = "::,100:,:,:,,"
QOS_LATCHED = ":1:,1:,:,:,,"
QOS_TF_STATIC = ":1:,100:,:,:,,"


def fail(message):
    print(f"fake base failure: {message}", file=sys.stderr)
    sys.exit(1)


def dds(ros_type):
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def data_key(domain, topic, ros_type):
    return f"{domain}/{topic.strip('/')}/{dds(ros_type)}/{TS.hash_rihs01(ros_type)}"


def token(domain, zid, node_id, entity_id, kind, node, topic=None, ros_type=None, qos=None):
    key = f"@ros2_lv/{domain}/{zid}/{node_id}/{entity_id}/{kind}/%/%/{node}"
    if topic is not None:
        key += f"/{topic.replace('/', '%')}/{dds(ros_type)}/{TS.hash_rihs01(ros_type)}/{qos}"
    return key


def header(frame, t_ns):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000),
        frame_id=frame)


def quaternion(yaw):
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def vector(x, y, z=0.0):
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def transform(parent, child, x, y, yaw, t_ns):
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(parent, t_ns), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](translation=vector(x, y), rotation=quaternion(yaw)))


class Publisher:
    """An rmw_zenoh publisher: data key, token, attachment with sequence number and GID."""

    def __init__(self, session, key, ros_type, gid, latched=False):
        self.ros_type = ros_type
        self.gid = gid
        self.seq = 1
        if latched:
            self.pub = zext.declare_advanced_publisher(
                session, key, cache=zext.CacheConfig(1), publisher_detection=True,
                sample_miss_detection=zext.MissDetectionConfig(heartbeat=None, sporadic_heartbeat=0.5))
        else:
            self.pub = session.declare_publisher(key)

    def put(self, msg):
        attachment = zext.z_serialize((zext.Int64(self.seq), zext.Int64(time.time_ns()), self.gid))
        self.seq += 1
        self.pub.put(bytes(TS.serialize_cdr(msg, self.ros_type)), attachment=attachment)


def scan_ranges(x, y, yaw, beams):
    """Distances from the laser (at the axle) to the room's walls and the wall at WALL_X."""
    ranges = np.full(beams, np.inf, dtype=np.float32)
    for i in range(beams):
        a = yaw - math.pi + 2 * math.pi * i / beams
        c, s = math.cos(a), math.sin(a)
        best = math.inf
        for wall_x in (0.0, ROOM[0], WALL_X):
            if abs(c) > 1e-9:
                d = (wall_x - x) / c
                if d > 0 and 0.0 <= y + d * s <= ROOM[1]:
                    best = min(best, d)
        for wall_y in (0.0, ROOM[1]):
            if abs(s) > 1e-9:
                d = (wall_y - y) / s
                if d > 0 and 0.0 <= x + d * c <= ROOM[0]:
                    best = min(best, d)
        if best <= 8.0:
            ranges[i] = best
    return ranges


def grid_msg(t_ns):
    res = 0.05
    w, h = int(ROOM[0] / res), int(ROOM[1] / res)
    data = np.zeros((h, w), dtype=np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    data[:, int(round(WALL_X / res)):int(round((WALL_X + 0.1) / res))] = 100
    return T["nav_msgs/msg/OccupancyGrid"](
        header=header("map", t_ns),
        info=T["nav_msgs/msg/MapMetaData"](
            map_load_time=header("map", t_ns).stamp, resolution=res, width=w, height=h,
            origin=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                               orientation=quaternion(0.0))),
        data=data.reshape(-1))


def corners(x, y, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in FOOTPRINT]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--agent-zid", required=True)
    parser.add_argument("--domain", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=40.0)
    args = parser.parse_args()
    deadline = time.monotonic() + args.timeout
    domain = args.domain

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(config) as session:
        zid = str(session.zid())
        node = "fake_base"
        keep = [session.liveliness().declare_token(token(domain, zid, 0, 0, "NN", node))]
        publishers = {}
        entity = 1
        for topic, ros_type, qos, latched in [
            ("/map", "nav_msgs/msg/OccupancyGrid", QOS_LATCHED, True),
            ("/tf_static", "tf2_msgs/msg/TFMessage", QOS_LATCHED, True),
            ("/tf", "tf2_msgs/msg/TFMessage", QOS_TF, False),
            ("/odom", "nav_msgs/msg/Odometry", QOS_DEFAULT, False),
            ("/scan", "sensor_msgs/msg/LaserScan", QOS_SENSOR, False),
            ("/joy", "sensor_msgs/msg/Joy", QOS_DEFAULT, False),
        ]:
            tok = token(domain, zid, 0, entity, "MP", node, topic, ros_type, qos)
            gid = bytes(range(entity, entity + 16))
            publishers[topic] = Publisher(session, data_key(domain, topic, ros_type), ros_type, gid, latched)
            keep.append(session.liveliness().declare_token(tok))
            entity += 1

        # /cmd_vel: what arrives, when, with which attachment
        commands = []
        lock = threading.Lock()

        def on_cmd(sample):
            received = time.monotonic()
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            twist = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), "geometry_msgs/msg/Twist")
            with lock:
                commands.append((received, twist.linear.x, twist.angular.z, att))

        cmd_key = data_key(domain, "/cmd_vel", "geometry_msgs/msg/Twist")
        keep.append(session.declare_subscriber(cmd_key, on_cmd))
        keep.append(session.liveliness().declare_token(
            token(domain, zid, 0, entity, "MS", node, "/cmd_vel", "geometry_msgs/msg/Twist", QOS_DEFAULT)))

        # the latched topics, before the agent is there
        now = time.time_ns()
        publishers["/map"].put(grid_msg(now))
        publishers["/tf_static"].put(T["tf2_msgs/msg/TFMessage"](
            transforms=[transform("base_link", "laser", 0.0, 0.0, 0.0, now)]))

        # the agent's tokens, exactly as rmw_zenoh would write them
        agent = "wheelchair_agent"
        a = args.agent_zid
        expected = {
            token(domain, a, 0, 0, "NN", agent),
            token(domain, a, 0, 1, "MS", agent, "/map", "nav_msgs/msg/OccupancyGrid", QOS_LATCHED),
            token(domain, a, 0, 2, "MS", agent, "/tf_static", "tf2_msgs/msg/TFMessage", QOS_TF_STATIC),
            token(domain, a, 0, 3, "MS", agent, "/tf", "tf2_msgs/msg/TFMessage", QOS_TF),
            token(domain, a, 0, 4, "MS", agent, "/odom", "nav_msgs/msg/Odometry", QOS_DEFAULT),
            token(domain, a, 0, 5, "MS", agent, "/scan", "sensor_msgs/msg/LaserScan", QOS_SENSOR),
            token(domain, a, 0, 6, "MS", agent, "/joy", "sensor_msgs/msg/Joy", QOS_DEFAULT),
            token(domain, a, 0, 7, "MP", agent, "/cmd_vel", "geometry_msgs/msg/Twist", QOS_DEFAULT),
        }
        seen = set()
        seen_lock = threading.Lock()

        def on_token(sample):
            if sample.kind == zenoh.SampleKind.PUT:
                with seen_lock:
                    seen.add(str(sample.key_expr))

        keep.append(session.liveliness().declare_subscriber(f"@ros2_lv/{domain}/**", on_token, history=True))
        while True:
            with seen_lock:
                agent_tokens = {k for k in seen if k.split("/")[2] == a}
            if expected <= agent_tokens:
                break
            if time.monotonic() > deadline:
                fail(f"the agent's tokens are not rmw_zenoh's: missing {sorted(expected - agent_tokens)}, "
                     f"the agent has {sorted(agent_tokens)}")
            time.sleep(0.02)
        if agent_tokens != expected:
            fail(f"unexpected agent tokens: {sorted(agent_tokens - expected)}")

        # the chair
        x, y, yaw = START
        v = w = 0.0
        collided = False
        period = 1.0 / RATE_HZ
        tick = 0
        next_t = time.monotonic()
        phase = "waiting"
        phase_start = None
        last_joy = None
        stick = 0.0
        report = {}

        def latest_command(now_mono):
            with lock:
                if not commands:
                    return 0.0, 0.0
                t_cmd, cv, cw, _ = commands[-1]
            return (cv, cw) if now_mono - t_cmd <= CMD_TIMEOUT_S else (0.0, 0.0)

        while True:
            now_mono = time.monotonic()
            if now_mono > deadline:
                fail(f"timed out in phase {phase}")
            t_ns = time.time_ns()
            # phases: wait for the agent's first command, 8 s forward (SPEC 9 case 1), back away,
            # then let the joystick go stale
            if phase == "waiting":
                with lock:
                    started = bool(commands)
                if started:
                    phase, phase_start = "forward", now_mono
                stick = 1.0
            elif phase == "forward" and now_mono - phase_start >= 8.0:
                gap = WALL_X - max(cx for cx, _ in corners(x, y, yaw))
                report.update(gap_m=gap, speed_at_8s_mps=v, collision=collided, x_at_8s=x)
                phase, phase_start, stick = "reverse", now_mono, -1.0
            elif phase == "reverse" and now_mono - phase_start >= 1.5:
                with lock:
                    reversing = commands[-1][1]
                report.update(reverse_cmd_mps=reversing)
                phase, phase_start = "stale", now_mono
            elif phase == "stale" and now_mono - phase_start >= 1.0:
                break

            # odometry frame: starts at START; map -> odom says so
            ox, oy = x - START[0], y - START[1]
            pubs = publishers
            pubs["/odom"].put(T["nav_msgs/msg/Odometry"](
                header=header("odom", t_ns), child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=ox, y=oy, z=0.0),
                                                     orientation=quaternion(yaw)),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=vector(v, 0.0), angular=vector(0.0, 0.0, w)),
                    covariance=np.zeros(36))))
            pubs["/tf"].put(T["tf2_msgs/msg/TFMessage"](transforms=[
                transform("map", "odom", START[0], START[1], 0.0, t_ns),
                transform("odom", "base_link", ox, oy, yaw, t_ns)]))
            if tick % 5 == 0:
                pubs["/scan"].put(T["sensor_msgs/msg/LaserScan"](
                    header=header("laser", t_ns), angle_min=-math.pi, angle_max=math.pi - 2 * math.pi / 360,
                    angle_increment=2 * math.pi / 360, time_increment=0.0, scan_time=0.1,
                    range_min=0.05, range_max=8.0, ranges=scan_ranges(x, y, yaw, 360),
                    intensities=np.zeros(0, dtype=np.float32)))
            if phase != "stale":
                pubs["/joy"].put(T["sensor_msgs/msg/Joy"](
                    header=header("joy", t_ns), axes=np.array([0.0, stick], dtype=np.float32),
                    buttons=np.zeros(0, dtype=np.int32)))
                last_joy = time.monotonic()

            # the motors: the newest command, acceleration-limited
            cv, cw = latest_command(now_mono)
            dv = max(-ACCEL[0] * period, min(ACCEL[0] * period, cv - v))
            dw = max(-ACCEL[1] * period, min(ACCEL[1] * period, cw - w))
            v, w = v + dv, w + dw
            nx = x + v * period * math.cos(yaw)
            ny = y + v * period * math.sin(yaw)
            nyaw = yaw + w * period
            if any(cx >= WALL_X or cx <= 0 or cy <= 0 or cy >= ROOM[1] for cx, cy in corners(nx, ny, nyaw)):
                collided = True
                v = w = 0.0
            else:
                x, y, yaw = nx, ny, nyaw
            tick += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

        with lock:
            log = list(commands)
        # the joystick went stale after last_joy: the first all-zero command after it
        zero_after = [t for t, cv, cw, _ in log if t > last_joy and cv == 0.0 and cw == 0.0]
        if not zero_after:
            fail("/cmd_vel never read zero after the joystick went stale")
        moving_before = [cv for t, cv, _, _ in log if t <= last_joy][-5:]
        tail = [(cv, cw) for t, cv, cw, _ in log if t > zero_after[0]]
        after_stale = [t for t, _, _, _ in log if t > last_joy]
        # attachments: 33 bytes, sequence numbers 1, 2, 3, ..., one GID, a current timestamp
        seqs, gids = [], set()
        for t, _, _, att in log:
            if att is None or len(att) != 33:
                fail(f"a /cmd_vel sample with attachment {att!r}")
            seq = int.from_bytes(att[0:8], "little", signed=True)
            stamp_ns = int.from_bytes(att[8:16], "little", signed=True)
            if att[16] != 16:
                fail(f"attachment GID length byte {att[16]}")
            if abs(stamp_ns - time.time_ns()) > 60e9:
                fail(f"attachment timestamp {stamp_ns} is not a current time")
            seqs.append(seq)
            gids.add(att[17:])
        if seqs != list(range(seqs[0], seqs[0] + len(seqs))) or seqs[0] != 1:
            fail(f"sequence numbers do not count from 1: {seqs[:5]}...")
        if len(gids) != 1:
            fail(f"{len(gids)} GIDs on one publisher")
        report.update(
            ok=True,
            stale_to_zero_s=zero_after[0] - last_joy,
            moving_before_stale_mps=moving_before,
            zero_tail=all(c == (0.0, 0.0) for c in tail),
            cmd_vel_rate_hz=len(after_stale) / (log[-1][0] - last_joy) if after_stale else 0.0,
            cmd_vel_samples=len(log),
            agent_tokens=len(agent_tokens),
        )
        print(json.dumps(report))


if __name__ == "__main__":
    main()
