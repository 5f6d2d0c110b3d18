"""Writes the BVH fixtures of tests/bvh_capture.rs and, with an independent reader (PyPI `bvhio`),
where each file puts its joints.

    capture_fixtures.py excerpt SRC OUT FIRST COUNT STRIDE
        frames FIRST, FIRST+STRIDE, ... (COUNT of them) of a real file, its header byte for
        byte (line endings kept), `Frames:` and `Frame Time:` rewritten to match
    capture_fixtures.py made SRC OUTDIR
        from an SMPL-named fallgen BVH (tests/fixtures/trial_003.bvh), two rigs made with
        bvhio that keep its motion in world space: HumanIK names, an A-pose, a `Reference` root
        turning it Z up, inches, CRLF; LAFAN1 names with every bone along +X at rest
    capture_fixtures.py positions BVH OUT.json STRIDE
        bvhio's world position of every joint (file units and axes) every STRIDE-th frame
"""
import json
import sys

import bvhio
import glm

HUMANIK = {
    "pelvis": "Hips", "left_hip": "LeftUpLeg", "right_hip": "RightUpLeg", "spine1": "Spine",
    "left_knee": "LeftLeg", "right_knee": "RightLeg", "spine2": "Spine1", "left_ankle": "LeftFoot",
    "right_ankle": "RightFoot", "spine3": "Spine2", "left_foot": "LeftToeBase", "right_foot": "RightToeBase",
    "neck": "Neck", "left_collar": "LeftShoulder", "right_collar": "RightShoulder", "head": "Head",
    "left_shoulder": "LeftArm", "right_shoulder": "RightArm", "left_elbow": "LeftForeArm",
    "right_elbow": "RightForeArm", "left_wrist": "LeftHand", "right_wrist": "RightHand",
    "left_hand": "LeftHandMiddle1", "right_hand": "RightHandMiddle1",
}
LAFAN1 = dict(HUMANIK, left_foot="LeftToe", right_foot="RightToe", left_hand="LeftHandEnd", right_hand="RightHandEnd")


def excerpt(src, out, first, count, stride):
    data = open(src, "rb").read()
    at = data.index(b"MOTION")
    head, body = data[:at], data[at:]
    lines = body.split(b"\n")
    eol = b"\r\n" if lines[0].endswith(b"\r") else b"\n"
    frame_time = float(lines[2].split(b":")[1])
    frames = [l.rstrip(b"\r") for l in lines[3:] if l.strip()]
    picked = frames[first:first + count * stride:stride]
    assert len(picked) == count, f"{src} has {len(frames)} frames"
    motion = [b"MOTION", b"Frames: %d" % count, b"Frame Time: %.7f" % (frame_time * stride)] + picked
    open(out, "wb").write(head + eol.join(motion) + eol)


def world(root, frames):
    out = []
    for f in frames:
        root.loadPose(f)
        out.append({j.Name: [*glm.vec3(j.PositionWorld)] for j, _, _ in root.layout()})
    return out


def renamed(root, names):
    for j, _, _ in root.layout():
        j.Name = names.get(j.Name, j.Name)


def made(src, outdir):
    n = len(bvhio.readAsHierarchy(src).Keyframes)
    # HumanIK names, arms 45 degrees down at rest, a Reference root turning it Z up, inches.
    r = bvhio.readAsHierarchy(src)
    r.loadRestPose()
    for name, deg in [("left_shoulder", -45), ("right_shoulder", 45)]:
        j = r.filter(name, isEqual=True)[0]
        j.Rotation = glm.angleAxis(glm.radians(deg), glm.vec3(0, 0, 1)) * j.Rotation
    r.writeRestPose(recursive=True, keep=["position", "rotation", "scale"])
    renamed(r, HUMANIK)
    ref = bvhio.Joint("Reference")
    ref.RestPose.Rotation = glm.angleAxis(glm.radians(90), glm.vec3(1, 0, 0))
    ref.RestPose.Scale = glm.vec3(1 / 2.54)
    ref.attach(r, keep=[])
    path = f"{outdir}/humanik-apose-zup-inches.bvh"
    bvhio.writeHierarchy(path, ref, 1 / 30, frames=n, percision=4)
    text = open(path).read().replace("\n", "\r\n")
    open(path, "w", newline="").write(text)
    # LAFAN1 names, every bone along +X at rest (its first child's direction, as LAFAN1's rig).
    r = bvhio.readAsHierarchy(src)
    r.loadRestPose()
    turn = {}
    for j, _, _ in r.layout():
        parent = turn.get(j.Parent.Name, glm.quat()) if j.Parent else glm.quat()
        if j.Children:
            d = glm.normalize(parent * j.Children[0].Position)
            turn[j.Name] = glm.quat(d, glm.vec3(1, 0, 0)) * parent
        else:
            turn[j.Name] = parent
    for j, _, _ in r.layout():
        parent = turn.get(j.Parent.Name, glm.quat()) if j.Parent else glm.quat()
        j.Rotation = glm.inverse(parent) * turn[j.Name]
    r.writeRestPose(recursive=True, keep=["position", "rotation", "scale"])
    renamed(r, LAFAN1)
    bvhio.writeHierarchy(f"{outdir}/lafan1-bones-along-x.bvh", r, 1 / 30, frames=n, percision=4)


def positions(path, out, stride):
    root = bvhio.readAsHierarchy(path)
    n = len(root.Keyframes) or len(root.Children[0].Keyframes)
    frames = list(range(0, n, stride))
    json.dump({"frames": frames, "positions": world(root, frames)}, open(out, "w"), separators=(",", ":"))
    print(f"{path}: {len(frames)} frames of {n}")


if __name__ == "__main__":
    what, *args = sys.argv[1:]
    if what == "excerpt":
        excerpt(args[0], args[1], *map(int, args[2:5]))
    elif what == "made":
        made(*args)
    elif what == "positions":
        positions(args[0], args[1], int(args[2]))
