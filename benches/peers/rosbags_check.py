"""Reads a robodraw hand-off bag with the `rosbags` library and checks every field.

Run by rosbags_check.sh (which makes the throwaway venv). Arguments: the
export folder of `robodraw export JOB --stage check --out DIR`. The bag's
own ros2msg schemas are parsed (no built-in type store), so this also
checks that the concatenated definitions are what rosbags expects.
"""

import csv
import json
import math
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

JOINTS = [f"lbr_A{j}" for j in range(1, 8)]
TRAJ_TOPIC = "/lbr/joint_trajectory_controller/joint_trajectory"
PATH_TOPIC = "/robodraw/pen_path"


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def ns(d):
    return d.sec * 1_000_000_000 + d.nanosec


def main(out):
    bag = out / "trajectory_bag"
    plan = json.loads((out / "check.json").read_text())
    rows = list(csv.reader((out / "trajectory.csv").open()))[1:]
    store = get_typestore(Stores.EMPTY)
    msgs = {}
    with Reader(bag) as reader:
        print(f"bag: {bag}  storage mcap, metadata.yaml read, "
              f"{reader.message_count} messages, {len(reader.connections)} topics")
        for c in reader.connections:
            check(c.msgdef.format.name == "MSG", f"{c.topic}: schema format {c.msgdef.format}")
            for i, part in enumerate(c.msgdef.data.split("=" * 80 + "\n")):
                if i == 0:
                    store.register(get_types_from_msg(part, c.msgtype))
                else:
                    head, _, text = part.partition("\n")
                    check(head.startswith("MSG: "), f"{c.topic}: bad delimiter line {head!r}")
                    name = head[5:]
                    if "/msg/" not in name:
                        name = name.replace("/", "/msg/", 1)
                    store.register(get_types_from_msg(text, name))
            print(f"  {c.topic}  {c.msgtype}  {c.msgcount} msg  serialization {c.ext.serialization_format}")
            check(c.ext.serialization_format == "cdr", f"{c.topic}: not cdr")
        humble = get_typestore(Stores.ROS2_HUMBLE)
        for c, t, raw in reader.messages():
            msgs[c.topic] = (c.msgtype, t, store.deserialize_cdr(raw, c.msgtype))
            # rosbags' own copy of the Humble definitions decodes the same
            # bytes to the same message, and re-encodes them byte for byte
            ref = humble.deserialize_cdr(raw, c.msgtype)
            check(humble.serialize_cdr(ref, c.msgtype) == raw,
                  f"{c.topic}: re-encoding with the Humble types differs")
            print(f"  {c.topic}: {len(raw)} bytes of CDR; decoded with the bag's schema and with "
                  f"rosbags' Humble types; re-encoded identically")
    check(set(msgs) == {TRAJ_TOPIC, PATH_TOPIC}, f"topics {sorted(msgs)}")

    typ, _, traj = msgs[TRAJ_TOPIC]
    check(typ == "trajectory_msgs/msg/JointTrajectory", typ)
    check(list(traj.joint_names) == JOINTS, f"joint names {traj.joint_names}")
    check(ns(traj.header.stamp) == 0, "header stamp not 0")
    pts = traj.points
    joints = plan["joints"]
    check(len(pts) == math.ceil(plan["duration"] / 0.01 - 1e-6) + 1, f"{len(pts)} points")
    for k, p in enumerate(pts):
        check(ns(p.time_from_start) == (k + 1) * 10_000_000, f"point {k} time {p.time_from_start}")
        for f in ("positions", "velocities", "accelerations"):
            check(len(getattr(p, f)) == 7, f"point {k} {f}")
        check(len(p.effort) == 0, f"point {k} effort")
        q = joints[min(2 * k, len(joints) - 1)]
        check(all(abs(a - b) < 1e-12 for a, b in zip(p.positions, q)), f"point {k} positions != plan")
        row = [float(x) for x in rows[k]]
        vals = [*p.positions, *p.velocities, *p.accelerations]
        check(abs(row[0] - ns(p.time_from_start) * 1e-9) < 1e-9, f"csv row {k} time")
        check(all(abs(a - b) < 1e-8 for a, b in zip(row[1:], vals)), f"csv row {k} values")
        lim = plan["peaks"]["velocity_limit"]
        check(all(abs(v) <= l for v, l in zip(p.velocities, lim)), f"point {k} over a velocity limit")
    check(len(rows) == len(pts), "csv rows")
    check(all(v == 0.0 for v in pts[-1].velocities), "last point not at rest (velocity)")
    check(all(v == 0.0 for v in pts[-1].accelerations), "last point not at rest (acceleration)")
    print(f"  JointTrajectory: {len(pts)} points, 10 ms apart, "
          f"{ns(pts[0].time_from_start) / 1e9:.2f} … {ns(pts[-1].time_from_start) / 1e9:.2f} s, "
          f"last at rest; positions equal the plan's samples; CSV equal")

    typ, _, path = msgs[PATH_TOPIC]
    check(typ == "nav_msgs/msg/Path", typ)
    check(path.header.frame_id == "lbr_link_0", path.header.frame_id)
    check(len(path.poses) == len(pts), "path length")
    for k, (ps, p) in enumerate(zip(path.poses, pts)):
        check(ps.header.frame_id == "lbr_link_0", f"pose {k} frame")
        check(ns(ps.header.stamp) == ns(p.time_from_start), f"pose {k} stamp")
        o = ps.pose.orientation
        check(abs(math.sqrt(o.x**2 + o.y**2 + o.z**2 + o.w**2) - 1) < 1e-9, f"pose {k} quaternion")
        check(all(map(math.isfinite, (ps.pose.position.x, ps.pose.position.y, ps.pose.position.z))),
              f"pose {k} position")
    xs = [ps.pose.position.x for ps in path.poses]
    print(f"  Path: {len(path.poses)} poses in lbr_link_0, x {min(xs):.3f} … {max(xs):.3f} m, unit quaternions")
    print("OK: rosbags read every field")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
