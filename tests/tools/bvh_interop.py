"""Opens a BVH that fallgen wrote with an independent reader (PyPI `bvhio`) and checks that its
joint positions match the motion fallgen exported, frame by frame.

Usage: bvh_interop.py FILE.bvh EXPECTED.json [FRAME ...]
EXPECTED.json maps a frame number to fallgen's joint positions (metres) for that frame.
"""
import json
import sys

import bvhio


def main():
    path, expected_path = sys.argv[1], sys.argv[2]
    expected = json.load(open(expected_path))
    root = bvhio.readAsHierarchy(path)
    worst = 0.0
    for frame, joints in expected.items():
        root.loadPose(int(frame))
        seen = 0
        for joint, _, _ in root.layout():
            if joint.Name not in joints:
                continue
            p = joint.PositionWorld
            want = joints[joint.Name]
            # bvhio keeps the file's unit (centimetres).
            d = max(abs(p.x / 100 - want[0]), abs(p.y / 100 - want[1]), abs(p.z / 100 - want[2]))
            worst = max(worst, d)
            seen += 1
        if seen != len(joints):
            sys.exit(f"{path}: bvhio found {seen} of the {len(joints)} joints in frame {frame}")
    print(f"{path}: bvhio agrees with fallgen within {worst * 1000:.3f} mm over {len(expected)} frames")
    if worst > 1e-3:
        sys.exit(1)


if __name__ == "__main__":
    main()
